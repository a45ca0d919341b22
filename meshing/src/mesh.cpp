#include "scanmesh/meshing/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace scanmesh::meshing {

Vec2 TriangleMesh::uv_near(int n, double ref_u) const noexcept {
  const Vec2 p = uv[std::size_t(n)];
  const double period = n_angle;
  return {p.x() + std::round((ref_u - p.x()) / period) * period, p.y()};
}

void TriangleMesh::rebuild_edges() {
  std::map<std::pair<int, int>, std::pair<int, int>> on_segment;  // (a, b) -> (segment, line)
  for (std::size_t s = 0; s < segment_nodes.size(); ++s) {
    const auto& chain = segment_nodes[s];
    const int line = s < segment_line.size() ? segment_line[s] : -1;
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      on_segment[std::minmax(chain[i], chain[i + 1])] = {int(s), line};
    }
  }
  std::vector<std::pair<int, int>> all;
  all.reserve(triangles.size() * 3);
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) all.push_back(std::minmax(t[std::size_t(k)], t[std::size_t((k + 1) % 3)]));
  }
  for (const auto& [key, value] : on_segment)
    all.push_back(key);  // chains along holes have no triangle on one side
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  edges.clear();
  edges.reserve(all.size());
  for (const auto& [a, b] : all) {
    MeshEdge e{a, b, -1, -1};
    if (auto it = on_segment.find({a, b}); it != on_segment.end()) {
      e.segment = it->second.first;
      e.line = it->second.second;
    }
    edges.push_back(e);
  }
}

}  // namespace scanmesh::meshing

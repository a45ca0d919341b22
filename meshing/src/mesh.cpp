#include "scanmesh/meshing/mesh.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>

#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {

Vec2 TriangleMesh::uv_near(int n, double ref_u) const noexcept {
  const Vec2 p = uv[std::size_t(n)];
  const double period = n_angle;
  return {p.x() + std::round((ref_u - p.x()) / period) * period, p.y()};
}

void TriangleMesh::validate(std::string_view caller) const {
  if ((!uv.empty() || !triangles.empty()) && (n_angle < 1 || n_height < 2)) {
    throw ArgumentError(
        fmt::format("{}: the mesh's index space {} x {} is empty", caller, n_angle, n_height));
  }
  const std::size_t n = uv.size();
  if (xyz.size() != n || node_size_mm.size() != n || node_origin.size() != n) {
    throw ArgumentError(fmt::format(
        "{}: the mesh's per-node arrays disagree in size ({} parameters, {} positions, {} sizes, {} origins)",
        caller, n, xyz.size(), node_size_mm.size(), node_origin.size()));
  }
  if (triangle_region.size() != triangles.size()) {
    throw ArgumentError(fmt::format("{}: the mesh has {} triangles but {} triangle regions", caller,
                                    triangles.size(), triangle_region.size()));
  }
  auto check_node = [&](int node, const char* what, std::size_t index) {
    if (node < 0 || std::size_t(node) >= n) {
      throw ArgumentError(
          fmt::format("{}: {} {} uses node {}, the mesh has {} nodes", caller, what, index, node, n));
    }
  };
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (const int node : triangles[t]) check_node(node, "triangle", t);
  }
  for (std::size_t e = 0; e < edges.size(); ++e) {
    check_node(edges[e].a, "edge", e);
    check_node(edges[e].b, "edge", e);
  }
  for (std::size_t s = 0; s < segment_nodes.size(); ++s) {
    for (const int node : segment_nodes[s]) check_node(node, "segment", s);
  }
}

void TriangleMesh::rebuild_edges() {
  auto key = [](int a, int b) { return (std::uint64_t(std::uint32_t(a)) << 32U) | std::uint32_t(b); };
  std::unordered_map<std::uint64_t, std::pair<int, int>> on_segment;  // (a, b) -> (segment, line)
  std::vector<std::pair<int, int>> chain_edges;
  for (std::size_t s = 0; s < segment_nodes.size(); ++s) {
    const auto& chain = segment_nodes[s];
    const int line = s < segment_line.size() ? segment_line[s] : -1;
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      const auto [a, b] = std::minmax(chain[i], chain[i + 1]);
      on_segment[key(a, b)] = {int(s), line};
      chain_edges.emplace_back(a, b);
    }
  }
  // Every edge (a < b) once, ordered by (a, b): bucketed by a (a counting sort over the nodes), then each
  // node's few neighbours sorted, which on a large mesh is several times faster than sorting all pairs.
  std::vector<std::pair<int, int>> all;
  all.reserve(triangles.size() * 3 + chain_edges.size());
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) all.push_back(std::minmax(t[std::size_t(k)], t[std::size_t((k + 1) % 3)]));
  }
  all.insert(all.end(), chain_edges.begin(), chain_edges.end());  // a chain between two holes has no triangle
  int nodes = 0;
  for (const auto& [a, b] : all) nodes = std::max(nodes, b + 1);
  std::vector<std::size_t> start(std::size_t(nodes) + 1, 0);
  for (const auto& [a, b] : all) ++start[std::size_t(a) + 1];
  for (std::size_t n = 0; n < std::size_t(nodes); ++n) start[n + 1] += start[n];
  std::vector<int> to(all.size());
  {
    std::vector<std::size_t> at(start.begin(), start.end() - 1);
    for (const auto& [a, b] : all) to[at[std::size_t(a)]++] = b;
  }
  edges.clear();
  edges.reserve(all.size() / 2 + chain_edges.size());
  all.clear();
  for (std::size_t n = 0; n < std::size_t(nodes); ++n) {
    const auto first = to.begin() + std::ptrdiff_t(start[n]),
               last = to.begin() + std::ptrdiff_t(start[n + 1]);
    std::sort(first, last);
    for (auto it = first; it != last; ++it) {
      if (it == first || *it != *(it - 1)) all.emplace_back(int(n), *it);
    }
  }
  for (const auto& [a, b] : all) {
    MeshEdge e{a, b, -1, -1};
    if (auto it = on_segment.find(key(a, b)); it != on_segment.end()) {
      e.segment = it->second.first;
      e.line = it->second.second;
    }
    edges.push_back(e);
  }
}

}  // namespace scanmesh::meshing

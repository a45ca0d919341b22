#pragma once
// How a triangle's corners are unwrapped across the seam, shared by everything that draws or exports one.
#include <algorithm>
#include <array>
#include <vector>

#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::meshing {

/// The corners' (u, v) with u unwrapped: a triangle whose corners' u spread over more than half a turn
/// crosses the seam, and its corners more than half a turn below the highest u move one turn up. So u lies
/// in [0, 2 n_angle) and a triangle that does not cross the seam keeps its nodes' uv.
inline std::array<Vec2, 3> unwrapped_corners(const TriangleMesh& mesh, const std::array<int, 3>& tri) {
  std::array<Vec2, 3> p{mesh.uv[std::size_t(tri[0])], mesh.uv[std::size_t(tri[1])],
                        mesh.uv[std::size_t(tri[2])]};
  const double lo = std::min({p[0].x(), p[1].x(), p[2].x()});
  const double hi = std::max({p[0].x(), p[1].x(), p[2].x()});
  const double half = 0.5 * mesh.n_angle;
  if (hi - lo > half) {
    for (auto& c : p) {
      if (hi - c.x() > half) c.x() += mesh.n_angle;
    }
  }
  return p;
}

/// The (u, v) of `node` with u moved by one turn when that brings it from more than half a turn away from
/// `ref_u` to within half a turn (the other end of an edge across the seam). Unlike TriangleMesh::uv_near
/// it keeps u at exactly half a turn, as unwrapped_corners does.
inline Vec2 unwrapped_near(const TriangleMesh& mesh, int node, double ref_u) {
  Vec2 p = mesh.uv[std::size_t(node)];
  const double half = 0.5 * mesh.n_angle;
  if (p.x() - ref_u > half) p.x() -= mesh.n_angle;
  if (ref_u - p.x() > half) p.x() += mesh.n_angle;
  return p;
}

/// The extra texture vertices the seam needs: every node that is a corner below the seam of a triangle across
/// it gets one copy with u one turn up. `copy_of[node]` is that copy's vertex index (node_count() + k) or -1;
/// `copied[k]` is the node of copy k. Exporters write the nodes, then the copies.
struct SeamCopies {
  std::vector<int> copy_of;
  std::vector<int> copied;
};

inline SeamCopies seam_copies(const TriangleMesh& mesh) {
  SeamCopies s;
  s.copy_of.assign(mesh.node_count(), -1);
  for (const auto& tri : mesh.triangles) {
    const auto corners = unwrapped_corners(mesh, tri);
    for (std::size_t k = 0; k < 3; ++k) {
      const auto node = std::size_t(tri[k]);
      if (corners[k].x() > mesh.uv[node].x() && s.copy_of[node] < 0) {
        s.copy_of[node] = int(mesh.node_count() + s.copied.size());
        s.copied.push_back(tri[k]);
      }
    }
  }
  return s;
}

/// The vertex indices of a triangle's corners, with the seam copies where `unwrapped_corners` moves a corner.
inline std::array<int, 3> seam_corner_vertices(const TriangleMesh& mesh, const SeamCopies& seam,
                                               const std::array<int, 3>& tri) {
  const auto corners = unwrapped_corners(mesh, tri);
  std::array<int, 3> out = tri;
  for (std::size_t k = 0; k < 3; ++k) {
    const auto node = std::size_t(tri[k]);
    if (corners[k].x() > mesh.uv[node].x()) out[k] = seam.copy_of[node];
  }
  return out;
}

}  // namespace scanmesh::meshing

#pragma once
// Invariants of one conforming mesh (issue: "one conforming mesh from all regions"), shared by the mesher
// tests: what is wrong, or nothing.
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing::testing {

inline bool meshed_side(const RegionMap& map, int region) {
  if (region < 0) return false;
  const Region& r = map.regions[std::size_t(region)];
  return !r.is_void && r.role != RegionRole::hole;
}

/// Problems with the mesh: array sizes, degenerate or inverted triangles (in unwrapped index space and in
/// 3D against the surface normal), nodes off the surface or duplicated, edges used more than twice or
/// twice in one direction, open edges anywhere but along holes, voids and the top and bottom rows, segment
/// chains missing from the edges. `failed` lists regions allowed to be missing. `outward` also asks every
/// triangle to face out of the surface in 3D (the 2d mode's baseline does not promise that on steep areas).
inline std::vector<std::string> mesh_problems(const TriangleMesh& m, const RegionMap& map,
                                              const Surface& surface, const std::vector<int>& failed = {},
                                              bool outward = true) {
  std::vector<std::string> out;
  const std::size_t n = m.uv.size();
  if (m.xyz.size() != n || m.node_size_mm.size() != n || m.node_origin.size() != n)
    out.push_back("per-node arrays differ in size");
  if (m.triangle_region.size() != m.triangles.size()) out.push_back("per-triangle arrays differ in size");
  if (!out.empty()) return out;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(m.uv[i].x() >= 0 && m.uv[i].x() < m.n_angle))
      out.push_back(fmt::format("node {} u outside [0, P)", i));
    const auto off = surface.radial_offset(m.xyz[i]);
    if (!off || std::abs(*off) > 1e-6) out.push_back(fmt::format("node {} is off the surface", i));
  }
  {
    std::vector<std::pair<double, double>> keys;
    for (const auto& p : m.uv) keys.emplace_back(p.x(), p.y());
    std::sort(keys.begin(), keys.end());
    if (std::adjacent_find(keys.begin(), keys.end()) != keys.end())
      out.push_back("two nodes share a position");
  }
  std::map<std::pair<int, int>, int> directed;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tr = m.triangles[t];
    if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2]) {
      out.push_back(fmt::format("triangle {} repeats a node", t));
      continue;
    }
    const double ref = m.uv[std::size_t(tr[0])].x();
    const Vec2 a = m.uv_near(tr[0], ref), b = m.uv_near(tr[1], ref), c = m.uv_near(tr[2], ref);
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (!(area > 0)) out.push_back(fmt::format("triangle {} is inverted or flat in index space", t));
    const Vec3 n3 = (m.xyz[std::size_t(tr[1])] - m.xyz[std::size_t(tr[0])])
                        .cross(m.xyz[std::size_t(tr[2])] - m.xyz[std::size_t(tr[0])]);
    const Vec2 mid = (a + b + c) / 3.0;
    const auto sp = surface.evaluate(mid.x(), std::clamp(mid.y(), surface.v_min(), surface.v_max()));
    if (!(n3.norm() > 0) || (outward && sp && n3.dot(sp->normal) <= 0))
      out.push_back(fmt::format("triangle {} faces into the surface or has no area in 3D", t));
    for (int k = 0; k < 3; ++k) ++directed[{tr[std::size_t(k)], tr[std::size_t((k + 1) % 3)]}];
  }
  for (const auto& [e, count] : directed) {
    if (count > 1) out.push_back(fmt::format("edge {}-{} used twice in one direction", e.first, e.second));
  }
  std::map<std::pair<int, int>, const MeshEdge*> by_key;
  for (const auto& e : m.edges) by_key[{e.a, e.b}] = &e;
  for (const auto& [e, count] : directed) {
    if (directed.count({e.second, e.first})) continue;
    // An open edge: it must run along a segment with a side that is not meshed.
    const auto it = by_key.find(std::minmax(e.first, e.second));
    const int seg = it == by_key.end() ? -1 : it->second->segment;
    bool ok = false;
    if (seg >= 0) {
      const Segment& s = map.segments[std::size_t(seg)];
      const auto is_failed = [&](int r) {
        return std::find(failed.begin(), failed.end(), r) != failed.end();
      };
      ok = !meshed_side(map, s.left_region) || !meshed_side(map, s.right_region) ||
           is_failed(s.left_region) || is_failed(s.right_region);
    }
    if (!ok) out.push_back(fmt::format("edge {}-{} is open inside the mesh", e.first, e.second));
  }
  for (std::size_t s = 0; s < m.segment_nodes.size(); ++s) {
    const auto& chain = m.segment_nodes[s];
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      const auto it = by_key.find(std::minmax(chain[i], chain[i + 1]));
      if (it == by_key.end()) out.push_back(fmt::format("segment {} chain edge {} is not a mesh edge", s, i));
    }
  }
  return out;
}

/// Whether triangle t faces out of the surface: its 3D normal against the surface normal at its centroid.
inline bool faces_outward(const TriangleMesh& m, const Surface& surface, std::size_t t) {
  const auto& tr = m.triangles[t];
  const double ref = m.uv[std::size_t(tr[0])].x();
  const Vec2 mid = (m.uv_near(tr[0], ref) + m.uv_near(tr[1], ref) + m.uv_near(tr[2], ref)) / 3.0;
  const auto sp = surface.evaluate(mid.x(), std::clamp(mid.y(), surface.v_min(), surface.v_max()));
  const Vec3 n3 = (m.xyz[std::size_t(tr[1])] - m.xyz[std::size_t(tr[0])])
                      .cross(m.xyz[std::size_t(tr[2])] - m.xyz[std::size_t(tr[0])]);
  return !sp || n3.dot(sp->normal) > 0;
}

/// Boundary nodes + interior nodes + triangles agree with Euler's formula for a region with `holes` inner
/// boundaries: T = 2 I + B + 2 holes - 2 (a disc: T = 2 I + B - 2; a band around the cylinder: T = 2 I + B).
inline long euler_excess(long triangles, long interior, long boundary, long holes) {
  return triangles - (2 * interior + boundary + 2 * holes - 2);
}

}  // namespace scanmesh::meshing::testing

#pragma once
// Polygonization of an implicit surface by marching tetrahedra. Internal to scanmesh_sim.
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::sim::detail {

struct ImplicitMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< counter-clockwise seen from outside (f > 0)
};

/// The zero set of `f` (negative inside, roughly 1-Lipschitz) inside the box [lo, hi], sampled on cubic cells
/// of `cell` mm. `f` must be positive on the box boundary, so the result is closed: every edge is shared by
/// exactly two triangles with opposite orientations. `f` is called from `threads` threads at once.
/// Deterministic for a given input, whatever the thread count.
ImplicitMesh marching_tetrahedra(const std::function<double(const Vec3&)>& f, const Vec3& lo, const Vec3& hi,
                                 double cell, int threads);

}  // namespace scanmesh::sim::detail

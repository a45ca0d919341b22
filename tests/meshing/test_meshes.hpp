#pragma once
// Tiny meshes built in code, with known quality, shared by the quality, OBJ and picture tests.
#include <cmath>
#include <numbers>

#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::meshing::testing {

/// The unit square (mm) split along its diagonal 0-2: two right isosceles triangles, regions 0 and 1.
/// Node sizes 1.2, 1.2, 0.6, 2.0 put three of its five edges within [h / sqrt 2, sqrt 2 h]:
/// 0-1, 1-2 and 2-3 conform; 0-3 is too short for h = 1.6 and the diagonal too long for h = 0.9.
inline TriangleMesh unit_square() {
  TriangleMesh m;
  m.n_angle = 8;
  m.n_height = 8;
  m.uv = {Vec2(1, 1), Vec2(5, 1), Vec2(5, 5), Vec2(1, 5)};
  m.xyz = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
  m.node_size_mm = {1.2, 1.2, 0.6, 2.0};
  m.node_origin.assign(4, NodeOrigin{});
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.triangle_region = {0, 1};
  m.rebuild_edges();
  return m;
}

/// A closed band around a cylinder of radius 100 mm (grid 64 x 64, rows 2 mm apart): a bottom ring of 16
/// nodes at u = 4k, v = 10 (nodes 0..15) and a top ring at u = 4k + 2 (nodes 16..31) one equilateral row
/// higher, so all 32 triangles are exactly equilateral in 3D (planar, corners on the cylinder). Triangles
/// standing on the bottom ring are region 0 (ids 0..15), the others region 1 (ids 16..31); triangles 15
/// and 31 cross the seam. Segment 0 runs along the bottom ring from node 0 to node 8 and carries animation
/// line 3; segment 1 closes the ring (8 .. 15, 0) and carries no line. Node sizes equal the side.
struct CylinderBand {
  static constexpr int kRing = 16;
  static constexpr double kRadius = 100.0;
  double side = 0;  ///< every edge's 3D length, mm
  TriangleMesh mesh;
};

inline CylinderBand cylinder_band() {
  constexpr int n = CylinderBand::kRing;
  GridMetadata meta;
  meta.height_step_mm = 2.0;
  const auto cyl = AnalyticSurface::cylinder(CylinderBand::kRadius, 64, 64, meta);
  CylinderBand band;
  const double dtheta = 2 * std::numbers::pi / n;
  band.side = 2 * CylinderBand::kRadius * std::sin(dtheta / 2);
  const double half_chord = 2 * CylinderBand::kRadius * std::sin(dtheta / 4);
  const double dz = std::sqrt(band.side * band.side - half_chord * half_chord);
  TriangleMesh& m = band.mesh;
  m.n_angle = 64;
  m.n_height = 64;
  for (int ring = 0; ring < 2; ++ring) {
    for (int k = 0; k < n; ++k) {
      const Vec2 uv(4.0 * k + 2.0 * ring, 10.0 + ring * dz / meta.height_step_mm);
      m.uv.push_back(uv);
      m.xyz.push_back(*cyl.position(uv.x(), uv.y()));
      m.node_size_mm.push_back(band.side);
      m.node_origin.push_back(NodeOrigin{});
    }
  }
  for (int k = 0; k < n; ++k) {
    m.triangles.push_back({k, (k + 1) % n, n + k});
    m.triangle_region.push_back(0);
  }
  for (int k = 0; k < n; ++k) {
    m.triangles.push_back({n + k, (k + 1) % n, n + (k + 1) % n});
    m.triangle_region.push_back(1);
  }
  m.segment_nodes = {{0, 1, 2, 3, 4, 5, 6, 7, 8}, {8, 9, 10, 11, 12, 13, 14, 15, 0}};
  m.segment_line = {3, -1};
  m.rebuild_edges();
  return band;
}

}  // namespace scanmesh::meshing::testing

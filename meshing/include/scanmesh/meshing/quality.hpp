#pragma once
// Triangle and mesh quality, as DESIGN.md section 4.3 defines it: measured in 3D on the nodes' xyz.
#include <array>
#include <cstddef>
#include <vector>

#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::meshing {

/// gamma = 2 r_in / r_circ of the triangle (a, b, c): 1 for an equilateral triangle, towards 0 as it
/// degenerates; exactly 0 for zero area or a repeated corner, never NaN.
double triangle_gamma(const Vec3& a, const Vec3& b, const Vec3& c);

/// The interior angles at a, b and c in degrees. They always sum to 180; a triangle with coincident
/// corners gives finite angles (0 where an angle is undefined).
std::array<double, 3> triangle_angles_deg(const Vec3& a, const Vec3& b, const Vec3& c);

/// Quality of a selection of triangles: the triangles, the nodes they use and their edges (each once).
/// An empty selection has every count and every measure 0.
struct QualitySummary {
  std::size_t nodes = 0, triangles = 0;
  double gamma_mean = 0, gamma_min = 0;
  double share_gamma_above_0_9 = 0;  ///< share of triangles with gamma > 0.9, in [0, 1]
  double min_angle_deg = 0, max_angle_deg = 0;
  /// Share of edges whose 3D length lies within [h / sqrt 2, sqrt 2 h], h the mean of the two nodes'
  /// node_size_mm.
  double edge_conformance = 0;
  std::size_t edges = 0;
};

/// Quality of the triangles of `region` (a RegionMap region id), or of the whole mesh for -1. Edges are
/// those of the selected triangles, so chain edges along a hole with no triangle on them are not counted.
/// Throws ArgumentError when the mesh's per-node or per-triangle arrays disagree in size or a triangle
/// names a node that does not exist.
QualitySummary measure_quality(const TriangleMesh& mesh, int region = -1);

/// Quality of the triangles `triangle_ids` (indices into mesh.triangles; a repeated id counts once), e.g.
/// the triangles near the seam. Throws ArgumentError as above, and for an id out of range.
QualitySummary measure_quality(const TriangleMesh& mesh, const std::vector<int>& triangle_ids);

}  // namespace scanmesh::meshing

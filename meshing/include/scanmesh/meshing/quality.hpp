#pragma once
// Triangle and mesh quality, as DESIGN.md section 4.3 defines it: measured in 3D on the nodes' xyz.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <map>

#include "scanmesh/base/progress.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh.hpp"
#include "scanmesh/meshing/regions.hpp"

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
  /// Triangles with an angle under kSmallAngle_deg, and of those the ones whose smallest angle lies between
  /// two of their edges that are both segment edges (a line's or a boundary's corner that narrow, which no
  /// triangle filling it can widen). The others are the exceptions to "no angle under 15 degrees".
  std::size_t small_angle_triangles = 0, small_angle_at_corners = 0;
};

/// The angle under which a triangle counts in QualitySummary::small_angle_triangles, degrees.
inline constexpr double kSmallAngle_deg = 15.0;

/// Quality of the triangles of `region` (a RegionMap region id), or of the whole mesh for -1. Edges are
/// those of the selected triangles, so chain edges along a hole with no triangle on them are not counted.
/// Throws ArgumentError when the mesh's per-node or per-triangle arrays disagree in size or a triangle
/// names a node that does not exist.
QualitySummary measure_quality(const TriangleMesh& mesh, int region = -1);

/// Quality of the triangles `triangle_ids` (indices into mesh.triangles; a repeated id counts once), e.g.
/// the triangles near the seam. Throws ArgumentError as above, and for an id out of range.
QualitySummary measure_quality(const TriangleMesh& mesh, const std::vector<int>& triangle_ids);

/// Two-sided distance between a mesh and the surface it approximates (DESIGN.md 4.3), in mm.
struct ApproximationError {
  double mesh_to_surface_max_mm = 0, mesh_to_surface_rms_mm = 0;
  double surface_to_mesh_max_mm = 0, surface_to_mesh_rms_mm = 0;
  double hausdorff_mm = 0;  ///< max of the two maxima
  std::size_t samples = 0;  ///< points measured, both directions together
  std::size_t mesh_to_surface_samples = 0, surface_to_mesh_samples = 0;  ///< points measured, per direction
  double spacing_mm = 0;  ///< the sample spacing used (larger than asked when the cap applied)
};

/// Most sample points one approximation_error call measures (both directions together); with more, the
/// spacing is widened evenly until the count fits, so a report stays O(cap) on any mesh. The spacing
/// widens no further than half the longest edge, where each triangle has its fewest samples (14): a mesh
/// of more than cap / 14 triangles is measured there, with more samples than the cap.
inline constexpr std::size_t kMaxApproximationSamples = 2'000'000;

/// Hausdorff distance, max and RMS, between the triangles of `region` (-1: all) and `surface`, sampled on
/// a barycentric grid of about `spacing_mm` (> 0) on every triangle (at least corners, edge midpoints and
/// centroid). Both directions are upper bounds of the true distances, never underestimates:
///  - mesh -> surface: from each point of the 3D triangle, its radial distance to the surface
///    (|Surface::radial_offset|; on a star-shaped surface the radial distance bounds the true distance from
///    above), improved by a few Gauss-Newton steps towards the closest surface point, since on steep flanks
///    the radial distance overstates the true one many times.
///  - surface -> mesh: each point of the triangle's (u, v) triangle, mapped to the surface by
///    position(u, v), measured to the closest point of the 3D triangles around the one covering that
///    (u, v) (those sharing a node with it: the surface point may lie over a neighbour in 3D).
/// Points where the surface is undefined (void) are skipped. An empty selection gives all zeros.
/// Throws ArgumentError for spacing_mm <= 0 or a malformed mesh (as measure_quality).
ApproximationError approximation_error(const TriangleMesh& mesh, const Surface& surface, int region,
                                       double spacing_mm);

/// approximation_error of every region that has triangles, and of the whole mesh, in one pass over the
/// samples (the cap applies to the whole mesh).
struct ApproximationReport {
  std::map<int, ApproximationError> regions;
  ApproximationError total;
};
/// What the approximation error's samples on one triangle add up to, per direction: what a report keeps so
/// that, after one region changes, only the triangles whose samples can change are measured again.
struct TriangleError {
  double to_surface_max = 0, to_surface_sum2 = 0, to_mesh_max = 0, to_mesh_sum2 = 0;
  std::uint32_t to_surface_n = 0, to_mesh_n = 0;
  friend bool operator==(const TriangleError&, const TriangleError&) = default;
};

/// With a `progress`, the running stage's fraction follows the triangles, and a cancel there throws
/// Cancelled. With `per_triangle`, also each triangle's share of the samples, in triangle order.
ApproximationReport approximation_error_by_region(const TriangleMesh& mesh, const Surface& surface,
                                                  double spacing_mm, Progress* progress = nullptr,
                                                  std::vector<TriangleError>* per_triangle = nullptr);

/// The samples of the listed triangles (indices into mesh.triangles), as approximation_error takes them at
/// exactly `spacing_mm` (no cap: the caller chose the spacing), one entry per listed triangle. A triangle's
/// surface-to-mesh samples look at the triangles around it, so its entry changes when a neighbour does.
/// Throws ArgumentError as approximation_error, and for an index out of range.
std::vector<TriangleError> triangle_error_samples(const TriangleMesh& mesh, const Surface& surface,
                                                  const std::vector<std::size_t>& triangles,
                                                  double spacing_mm);
/// The error of a selection from its triangles' samples (equal to approximation_error's up to rounding).
ApproximationError aggregate(const std::vector<TriangleError>& triangles, double spacing_mm);

/// The points approximation_error would measure at `spacing_mm` (both directions, before the cap widens the
/// spacing), for `region` (-1: all). Throws as approximation_error.
std::size_t approximation_samples(const TriangleMesh& mesh, int region, double spacing_mm);

/// The error of the union of the measured selections: maxima of maxima, RMS over all their points.
ApproximationError combine(const std::vector<ApproximationError>& parts);

/// Distance from p to the triangle (a, b, c), all in mm.
double distance_to_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// Distance from p to the surface: the radial offset, improved by a few Gauss-Newton steps towards the
/// closest surface point (which matters on steep flanks and occluded steps, where the radial distance
/// overstates it many times). Every candidate is a distance to a surface point, so the result never
/// understates the true distance. nullopt where p's radial ray meets no surface (void).
std::optional<double> distance_to_surface(const Surface& surface, const Vec3& p);

/// The largest distance, either direction, sampled on each triangle as approximation_error samples it: one
/// entry per triangle of the mesh, 0 for triangles outside `region` (-1: all). What refinement to a
/// region's error bound looks at (MesherOptions::refine_to_error_bound). Throws as approximation_error.
/// On up to `threads` threads (0: as many as the machine has); the result does not depend on it.
std::vector<double> triangle_errors(const TriangleMesh& mesh, const Surface& surface, int region,
                                    double spacing_mm, unsigned threads = 0);

/// Line conformance (DESIGN.md 4.3), mm: the largest two-sided Hausdorff distance, over the segments that
/// carry an animation line (segment_line >= 0) and have a chain, between the chain of mesh nodes as a 3D
/// polyline and the sketched curve (Segment::points mapped to `surface`), both sampled at `spacing_mm`
/// (> 0). With `region` >= 0 only the segments on that region's side (left_region or right_region) count.
/// The map has no surface of its own, hence the argument. 0 when no segment has a chain.
/// Throws ArgumentError for spacing_mm <= 0, a chain node out of range or mesh and map that disagree in
/// their number of segments.
double line_conformance_mm(const TriangleMesh& mesh, const RegionMap& map, const Surface& surface,
                           double spacing_mm, int region = -1);

}  // namespace scanmesh::meshing

#pragma once
// Boundary initialization (DESIGN.md 4.1, the paper's 3.3): every segment becomes a chain of mesh nodes
// whose end nodes are the segment's endpoints, shared by all regions that meet there.
#include <vector>

#include "scanmesh/base/progress.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing {

struct BoundaryOptions {
  /// How fast the edge length may grow away from a smaller one: h(s) <= h_end + gradation * s (mm per mm).
  double gradation = 0.3;
  /// Arc length is integrated over samples this far apart along the segment (grid units).
  double sample_step = 0.25;
  /// Where a segment bends, its spacing also keeps each chord within the error bound (max_error_mm) of the
  /// regions beside it: h <= sqrt(8 max_error / curvature), graded, never below min_sag_edge_mm (or 10 %
  /// of the target).
  bool follow_error_bound = true;
  double min_sag_edge_mm = 0.3;
  /// Also keep the size within what the surface's own curvature allows an equilateral triangle at the
  /// smaller error bound E of the regions beside the segment: h <= sqrt(6 E / k), k the larger principal
  /// curvature, never below min_sag_edge_mm or a fifth of the target; curves tighter than the grid's cells
  /// resolve are steps and ask for nothing. The mesher turns it on with MesherOptions::curvature_sizing, so
  /// the boundary agrees with the size field inside.
  bool follow_surface_curvature = false;
  /// Meshed regions to place no boundary for, as if they were holes: their segments get nodes only where
  /// another meshed region borders them. The mesher lists here the regions it refuses for the triangle
  /// budget before placing anything.
  std::vector<int> unplaced_regions;
  /// Rounds of halving the chords that cross or touch another segment's chord (lines close together, a
  /// void's contour winding near itself); 0 leaves crossings to the mesher, which refuses the region.
  int max_crossing_rounds = 12;
  /// Interdependent initialization: where two segments run close (within 1.1 chords) and nearly parallel
  /// (within 30 degrees) across a meshed region, their inner nodes slide along their curves until the two
  /// sides' nodes alternate, so the strip between fills with near-equilateral triangles at the same edge
  /// length. A chord may grow to 1.25 times the local size where the target or the grading sets it, not
  /// where the error bound or a crossing's repair does.
  bool relax_neighbours = true;
};

/// The nodes of one segment, from its start endpoint to its end endpoint.
struct SegmentNodes {
  std::vector<Vec2> uv;   ///< grid index space, u unwrapped along the segment like Segment::points
  std::vector<Vec3> xyz;  ///< turntable frame, mm, on the surface
  double target_mm = 0;   ///< the segment's own edge length: the smaller target of its meshed regions
  double length_mm = 0;   ///< 3D arc length along the surface
};

struct BoundaryNodes {
  std::vector<SegmentNodes> segments;    ///< indexed like RegionMap::segments
  std::vector<double> endpoint_size_mm;  ///< edge length at each endpoint: the smallest of its segments'
};

/// Places nodes on every segment that bounds or lies inside a meshed region (role mesh or interface): the
/// count is the smallest that keeps every edge at most the local size h(s) = min(target, h_start +
/// gradation s, h_end + gradation (L - s), sag cap (BoundaryOptions::follow_error_bound)), and the nodes are
/// equidistant in the measure ds / h(s) -- so equidistant in 3D arc length where h is constant, graded with
/// no sudden jump where two targets meet. A segment between two regions gets the smaller of their targets (an
/// internal segment its region's). Segments that touch no meshed region (between two holes, or along a void)
/// get no nodes. Throws ArgumentError naming the segment when the surface is undefined along it, and
/// Cancelled (checked per segment placed and per repair round) once `progress` is cancelled.
BoundaryNodes initialize_boundary(const RegionMap& map, const Surface& surface,
                                  const BoundaryOptions& options = {}, const Progress* progress = nullptr);

}  // namespace scanmesh::meshing

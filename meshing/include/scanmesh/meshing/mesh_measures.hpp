#pragma once
// The measures a mesher's report shows (DESIGN.md 4.3): per meshed region and for the whole mesh, measured
// once and, after one region changes, again only where that change can show.
#include <map>
#include <vector>

#include "scanmesh/base/progress.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/quality.hpp"

namespace scanmesh::meshing {

struct MeshMeasures {
  std::map<int, QualitySummary> quality;            ///< by region id, meshed regions only
  std::map<int, ApproximationError> approximation;  ///< by region id
  std::map<int, double> line_conformance_mm;        ///< by region id
  QualitySummary total_quality;
  ApproximationError total_approximation;
  double total_line_conformance_mm = 0;
  /// Sample spacing asked for: measure_spacing() of the reports (the approximation error may widen it to
  /// stay under kMaxApproximationSamples; each ApproximationError says what it used).
  double spacing_mm = 0;
  /// Per meshed region, its triangles' samples in the order the mesh lists them: what update_measures
  /// builds on. Empty when the measures were read from a summary alone.
  std::map<int, std::vector<TriangleError>> triangle_errors;
};

/// The coarsest spacing the measures sample at, mm: a region of a huge target edge is still measured at
/// about the scan's own resolution, not at a quarter of its edge.
inline constexpr double kCoarsestSpacing_mm = 2.0;

/// The spacing the measures sample a mesh at whose smallest target edge is `smallest_target_mm`: a quarter
/// of it, at most kCoarsestSpacing_mm; 1 mm when it is not finite (no region meshed). Refinement confirms a
/// region's bound at the same spacing, so a bound that holds there holds in the summary.
double spacing_for_smallest_edge(double smallest_target_mm);

/// spacing_for_smallest_edge of the smallest target edge of a meshed region.
double measure_spacing(const std::vector<RegionMeshReport>& reports);

/// Measures every meshed region and the whole mesh. With a `progress`, its running stage's fraction
/// follows the work, and a cancel there throws Cancelled.
MeshMeasures measure_mesh(const RegionMesher& mesher, Progress* progress = nullptr);

/// What changed in a mesh since it was measured: regions meshed again, nodes moved.
struct MeshChange {
  std::vector<int> remeshed_regions;
  std::vector<int> moved_nodes;  ///< node ids in the mesh as it is now
};

/// `previous` updated to the mesh as it is after `change`: the samples of the triangles that changed and of
/// every triangle beside them (a triangle's surface-to-mesh samples look at the triangles around it) are
/// taken again, the regions they belong to and the totals recombined (equal to measure_mesh's up to
/// rounding). Measures everything again, as measure_mesh, when previous has no triangle samples, the
/// spacing differs from previous.spacing_mm, or the whole mesh would pass the sample cap.
MeshMeasures update_measures(const RegionMesher& mesher, MeshMeasures previous, const MeshChange& change,
                             Progress* progress = nullptr);

}  // namespace scanmesh::meshing

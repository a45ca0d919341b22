#pragma once
// Pieces of the region decomposition that need no CGAL: line clean-up and snapping, void contours, and
// the finishing pass (labels, settings, measures, diagnostics).
#include <functional>
#include <optional>
#include <vector>

#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing::detail {

struct Polyline {
  int line = -1;  ///< index into LineSet::lines, -1 for a void contour
  bool closed = false;
  bool void_edge = false;
  std::vector<Vec2> points;  ///< u unwrapped
  /// Added to the first point's u for the closing piece of a closed polyline: n_angle times the number of
  /// turns for a loop that goes around the cylinder, 0 otherwise.
  double closing_shift = 0.0;
};

/// Copies the lines without zero-length pieces or unusable lines, and snaps open line ends onto nearby line
/// ends, lines and the grid's top and bottom rows (inserting the snapped point into the line it lands on, so
/// that the junction is exact). Appends diagnostics for what it changed or dropped.
std::vector<Polyline> prepare_lines(const LineSet& set, const DecomposeOptions& opt,
                                    std::vector<Diagnostic>& out);

/// Closed, simplified contours around every 4-connected void area of at least min_cells cells.
inline constexpr double kAxisRadiusMm = 1.0;
/// Whether the cell between samples (qu, qv) and (qu + 1, qv + 1) is part of the scanned area the regions
/// cover: its four samples valid (the surface is defined there) and none on the axis, within
/// kAxisRadiusMm or one row's height of it, whichever is less. There a ring of the turn collapses to a
/// point: a mesh over it is only slivers and nodes that coincide in 3D. Such cells are traced as void.
bool covered_cell(const ScanGrid& grid, int qu, int qv);
std::vector<Polyline> void_contours(const ScanGrid& grid, std::size_t min_cells);

/// A u at which to cut the cylinder open: a multiple of `pixel` that no polyline vertex comes within a
/// pixel of (mod n_angle), so that snap rounding to multiples of the pixel keeps every vertex off the cut.
double choose_cut(const std::vector<Polyline>& lines, double n_angle, double pixel);

/// Turns one traced face boundary, with its internal segments removed, into closed boundary cycles: where
/// an internal chain joined an inner loop to the outer boundary, removing it leaves two cycles. Classifies
/// each cycle as outer, inner or wrap from its winding around the cylinder and its signed area.
std::vector<BoundaryCycle> split_cycles(const RegionMap& map, const std::vector<SegmentUse>& uses,
                                        double n_angle);

/// The surface area element sqrt(EG - F^2) (mm^2 per cell) at a valid cell, from central differences of the
/// samples; nullopt in void.
std::optional<double> area_element(const ScanGrid& grid, int iu, int iv);

/// Resolves labels and settings, marks void regions, orders boundary cycles, measures lengths and areas on
/// the surface and adds the diagnostics. `locate` gives the region containing a point (nullopt on a line).
void finish_regions(RegionMap& map, const LineSet& set, const ScanGrid* grid, const Surface* surface,
                    const DecomposeOptions& opt, const std::function<std::optional<int>(Vec2)>& locate);

}  // namespace scanmesh::meshing::detail

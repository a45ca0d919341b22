#pragma once
// Which pieces of a set of polylines on the cylinder cross or touch each other: the check that keeps
// simplified void contours and boundary chords from crossing (a crossing would make a region's boundary
// cross itself in its triangulation).
#include <cstddef>
#include <utility>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::meshing::detail {

/// Pieces (polyline, index of the piece's first point) of `polylines` (index space, u unwrapped along each
/// polyline, periodic with n_angle; n_angle 0 for a plane) that cross another piece, or touch it away from a
/// shared end point, or overlap a piece they share an end point with. Both pieces of each such pair are
/// listed, each once, sorted. Only pieces whose bounding boxes overlap are compared (CGAL's box
/// intersection), so the cost grows with the pieces and the pairs that are close, not with all pairs.
///
/// With `reference` (the same polylines in another chart, periodic with reference_period, 0 for none), two
/// pieces that share an end point and leave it to the same side are also listed when they turn the other
/// way around it there: a chart that bends straight pieces (the annulus) can swap two nearly parallel
/// chords at their common node, and the triangle between them would be inverted in the other chart.
std::vector<std::pair<std::size_t, std::size_t>> crossing_pieces(
    const std::vector<std::vector<Vec2>>& polylines, int n_angle,
    const std::vector<std::vector<Vec2>>* reference = nullptr, int reference_period = 0);

}  // namespace scanmesh::meshing::detail

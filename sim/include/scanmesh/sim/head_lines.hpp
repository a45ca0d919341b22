#pragma once
// The procedural head's default animation lines, as an operator would sketch them on its scan.
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {

/// Closed loops around the mouth and each eye, the brows, the nasolabial folds, the jaw line and a
/// midline, for the head made with `params`, in the index space of a grid with `meta`, n_angle, n_height
/// (the grid an ideal scan with the same geometry produces).
LineSet head_default_lines(const HeadParams& params, const GridMetadata& meta, int n_angle, int n_height);

}  // namespace scanmesh::sim

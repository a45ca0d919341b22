#pragma once
// The procedural head's default animation lines, as an operator would sketch them on its scan.
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {

/// The head's animation lines, for the head made with `params`, in the index space of a grid with `meta`,
/// n_angle, n_height (the grid an ideal scan with the same geometry produces), as polylines:
///  - closed loops "mouth" (on the lips, around the opening), "eye-left", "eye-right" (just outside the
///    sockets; left is the character's own left, at theta > pi);
///  - open lines "brow-left", "brow-right" (along the brow ridges, inner to outer end), "nasolabial-left",
///    "nasolabial-right" (beside the nose wings, down past the mouth corners), "jaw" (below one ear lobe,
///    along the lower edge of the jaw under the chin, to below the other);
///  - the midline at theta = pi in two pieces so that no line crosses the mouth hole: "midline" from the
///    forehead over the brow gap and the nose down to the top of the mouth loop, and "midline-chin" from
///    the bottom of the mouth loop to the jaw line. Their ends are points of those lines.
/// Regions labelled inside the mouth and eye loops have role hole. u is unwrapped along each line (it may
/// run past n_angle when the face straddles the angle seam). Throws ArgumentError for a bad grid size or
/// metadata, or a grid whose height range does not reach all of the lines.
LineSet head_default_lines(const HeadParams& params, const GridMetadata& meta, int n_angle, int n_height);

}  // namespace scanmesh::sim

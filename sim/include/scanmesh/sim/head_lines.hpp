#pragma once
// The procedural head's default animation lines, as an operator would sketch them on its scan.
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {

/// The head's animation lines and region labels, for the head made with `params`, in the index space of a
/// grid with `meta`, n_angle, n_height (the grid an ideal scan with the same geometry produces). Left and
/// right are the character's own: left is -y, at theta > pi. The face looks along theta = pi.
///
/// Lines (ids are stable; polylines):
///  - closed loops: "mouth" (on the lips, around the opening), "eye-left", "eye-right" (just outside the
///    sockets), "nose" (at the foot of the nose: over the bridge below the eyes, round the wings, under the
///    tip), "ear-left", "ear-right" (just outside each ear's outline);
///  - full turns of the cylinder, written open with u running from u0 to u0 + n_angle (both ends are one
///    point): "crown" (over the forehead at the hairline, down to the top of each ear, round the back a
///    little above ear height) and "neck" (round the neck just above the pedestal);
///  - "brow": from the front-top of the right ear across the temple, along both brow ridges and the gap
///    between them, to the left ear;
///  - "nasolabial-left", "nasolabial-right": from beside the nose wing (a point of the nose loop) past the
///    mouth corner down to the jaw line;
///  - "cheek-left", "cheek-right": from the mouth corner through the nasolabial fold and under the cheek
///    to the front-bottom of the ear;
///  - "chin": under the lower lip, from one nasolabial fold to the other;
///  - "jaw": from the bottom of the right ear down the back of the jaw, along its lower edge under the chin,
///    to the bottom of the left ear;
///  - "neck-side-left", "neck-side-right": from the back-bottom of the ear down behind the jaw to the neck
///    line;
///  - the midline at theta = pi in three pieces, so that it crosses neither the nose nor the mouth and
///    leaves the forehead and the chin whole:
///    "midline" (brow line to the top of the nose loop), "midline-lip" (bottom of the nose loop to the top
///    of the mouth loop), "midline-chin" (bottom of the mouth loop to the chin line).
/// Lines meet only at points both hold exactly (an end on another line is one of that line's points;
/// coordinates are multiples of 1/1024 grid unit, so shifts by whole turns are exact), and cross nowhere.
///
/// Regions (`LineSet::regions`, one label each, 20 regions plus the void above the crown):
///  - holes: "mouth" (3 mm), "eye-left", "eye-right" (4 mm);
///  - "nose", "upper-lip-left", "upper-lip-right", "lower-lip-left", "lower-lip-right" (3 mm, 0.2 mm);
///    "chin" (4 mm, 0.3 mm; below the chin line, between the nasolabial folds, above the jaw line);
///  - "cheek-left", "cheek-right" (5 mm, 0.4 mm; each holds its eye hole); "ear-left", "ear-right" (4 mm,
///    0.3 mm; steep and overhanging);
///  - "forehead", "jaw-left", "jaw-right" (below the cheek line), "throat" (below the jaw line, in front of
///    the neck sides): the line set's defaults;
///  - "back" (behind the ears, below the crown line), "crown", "neck" (8 mm, 1 mm).
/// Numbers are target edge length and largest approximation error.
/// u is unwrapped along each line (it may run past n_angle when the face straddles the angle seam). Throws
/// ArgumentError for a bad grid size or metadata, or a grid whose height range does not reach all of the
/// lines.
LineSet head_default_lines(const HeadParams& params, const GridMetadata& meta, int n_angle, int n_height);

}  // namespace scanmesh::sim

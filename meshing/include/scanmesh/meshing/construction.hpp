#pragma once
// The rotative construction of the advancing front (DESIGN.md 4.1, "3D extensions"): the new node R of
// an ideal triangle on a front edge, found on the surface itself rather than in the parameter plane.
#include <optional>

#include "scanmesh/grid/surface.hpp"

namespace scanmesh::meshing {

/// A node on the surface: grid index coordinates (u unwrapped near the edge it was built on) and its
/// turntable-frame position in mm.
struct SurfaceNode {
  Vec2 uv;
  Vec3 xyz;
};

struct RotativeOptions {
  /// The new edges' centres (A-R and B-R) may be at most this far from the surface (mm): along the radial
  /// ray, and where that is farther, to the closest surface point (distance_to_surface, since on a steep
  /// flank the radial ray overstates it); farther still, the side is shortened. The base A-B is already part
  /// of the front, so its own sag is not the construction's to correct: this is the reading of the paper's
  /// "triangle centre" test.
  double centre_tolerance_mm = 0.1;
  /// Each retry shortens the side by this factor...
  double shrink = 0.8;
  /// ...down to this share of the requested side, then the construction gives up.
  double min_side_share = 0.3;
  /// Where no side down to min_side_share meets the tolerance (a strongly curved or steep stretch), return
  /// the attempt nearest the surface, marked not within tolerance, instead of nothing.
  bool keep_nearest = false;
};

struct RotativeResult {
  SurfaceNode node;
  double side_mm = 0;             ///< |RA| = |RB| actually used
  double centre_distance_mm = 0;  ///< the larger distance of the new edges' centres from the surface
  int shortenings = 0;            ///< how often the side was shortened
  bool within_tolerance = true;   ///< false only for a keep_nearest answer
};

/// The apex R of the isosceles triangle with base A->B and sides `side_mm` (an equilateral one when
/// side_mm = |AB|), stood on the edge towards the left of A->B (the unmeshed side, seen from outside) and
/// rotated about the edge until R lies on the surface. Where the new edges' centres are farther than the
/// tolerance from the surface, the side is shortened and the construction repeated (adaptive edge length).
/// Returns nullopt when no rotation puts R on the surface (a void, the top or bottom of the grid) or the
/// side would have to shrink below min_side_share (unless keep_nearest). Precondition: side_mm > |AB| / 2.
std::optional<RotativeResult> rotative_apex(const Surface& surface, const SurfaceNode& a,
                                            const SurfaceNode& b, double side_mm,
                                            const RotativeOptions& options = {});

}  // namespace scanmesh::meshing

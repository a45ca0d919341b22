#pragma once
// The procedural head as a signed distance field, shared by the figure (polygonized) and its default
// animation lines (projected from the same features). Internal to scanmesh_sim.
//
// Face frame: a = forward distance (a = -x, the face looks along -x), y = world y (the character's left is
// -y), z = world z. All mm.
#include "scanmesh/grid/scan_grid.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim::detail {

struct Ellipsoid {
  Vec3 centre;  ///< world frame
  Vec3 radii;
};
struct Capsule {
  Vec3 a, b;  ///< world frame
  double radius = 0;
};

class HeadModel {
 public:
  /// Throws ArgumentError for parameters outside the ranges documented on HeadParams.
  explicit HeadModel(const HeadParams& params);

  /// Signed distance estimate in mm (negative inside); roughly 1-Lipschitz.
  double distance(const Vec3& p) const;
  /// Painted albedo at a surface point.
  Rgb8 albedo(const Vec3& p) const;

  /// Outermost surface point along the forward ray through face-frame (y, z), returned as a; NaN if none.
  double front_depth(double y, double z) const;
  /// Outermost surface radius along the radial ray at (theta, z); NaN if the ray meets nothing.
  double radial_depth(double theta, double z) const;

  /// Conservative bounds of the figure (world frame), used as the marching domain.
  Vec3 box_min, box_max;

  // Feature geometry, used by the default lines (world frame unless said otherwise).
  double z_chin = 0, z_crown = 0;
  double pedestal_top = 0;
  Vec3 eye_centre[2];  ///< [0] character's right (+y), [1] left (-y); centre of the eyeball
  double eyeball_radius = 0;
  Vec3 socket_centre[2];
  double socket_radius = 0;
  Capsule brow[2];
  Vec3 nose_tip_centre;
  double nose_tip_radius = 0;
  Capsule nose_bridge;
  Vec3 ala_centre[2];
  double ala_radius = 0;
  Ellipsoid lips;
  Ellipsoid mouth;  ///< the cavity that is cut out
  Vec3 ear_centre[2];
  Vec3 ear_radii;
  Vec3 cheek_centre[2];
  double cheek_radius = 0;

 private:
  double body(const Vec3& p) const;  ///< head without the cut-outs and eyeballs
  Ellipsoid cranium_, jaw_, chin_, ear_dish_[2];
  Capsule neck_;
  double pedestal_radius_ = 0;
};

}  // namespace scanmesh::sim::detail

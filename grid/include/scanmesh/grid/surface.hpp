#pragma once
// Continuous surfaces parameterized over grid index space (u, v), as the mesher sees them.
//
// A Surface answers, for any (u, v): the turntable-frame position in mm, the tangents dP/du and dP/dv,
// the unit outward normal, the first fundamental form (E, F, G) and the principal curvatures. The mesher
// takes a Surface, so it can run on an interpolated scan (GridSurface) or on an exact analytic shape.
#include <array>
#include <functional>
#include <optional>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

/// Differential geometry at one parameter point. Units: position in mm, tangents in mm per index unit,
/// E, F, G in mm^2 per index unit^2, curvatures in 1/mm (positive where the surface bends away from the
/// normal, i.e. convex seen from outside).
struct SurfacePoint {
  Vec3 position;
  Vec3 du;                     ///< dP/du
  Vec3 dv;                     ///< dP/dv
  Vec3 normal;                 ///< unit, outward (away from the axis for a star-shaped surface)
  double E = 0, F = 0, G = 0;  ///< first fundamental form: ds^2 = E du^2 + 2F du dv + G dv^2
  double L = 0, M = 0, N = 0;  ///< second fundamental form, against -normal (convex positive)
  double k1 = 0, k2 = 0;       ///< principal curvatures, k1 >= k2
  double mean_curvature() const noexcept { return 0.5 * (k1 + k2); }
  double gaussian_curvature() const noexcept { return k1 * k2; }
};

/// Position and tangents at one parameter point: the first-order part of a SurfacePoint, which is what a
/// closest-point search needs.
struct SurfaceTangents {
  Vec3 position;
  Vec3 du;  ///< dP/du
  Vec3 dv;  ///< dP/dv
};

/// A periodic-in-u surface over index space. u is wrapped by the implementation; v outside the domain or
/// in a void area gives std::nullopt.
class Surface {
 public:
  virtual ~Surface() = default;
  virtual std::optional<SurfacePoint> evaluate(double u, double v) const = 0;
  /// Position only; cheaper where an implementation can skip derivatives.
  virtual std::optional<Vec3> position(double u, double v) const;
  /// Position and tangents only; cheaper where an implementation can skip second derivatives.
  virtual std::optional<SurfaceTangents> tangents(double u, double v) const;
  /// How index space maps to the cylinder: angle and height origins and steps (the surface is the
  /// cylindrical map P(u, v) = (r cos theta, r sin theta, z) of its radius function).
  virtual const GridMetadata& layout() const = 0;
  /// The (u, v) whose surface point lies on the radial ray through p (u in [0, period), v not clamped).
  Vec2 parameter_of(const Vec3& p) const;
  /// How far p lies outside the surface along its radial ray (negative inside), mm; nullopt where the
  /// surface is undefined there.
  std::optional<double> radial_offset(const Vec3& p) const;
  /// The parameter domain: u in [0, period_u()), v in [v_min(), v_max()].
  virtual double period_u() const = 0;
  virtual double v_min() const = 0;
  virtual double v_max() const = 0;
};

/// Builds the full SurfacePoint of the cylindrical map P(u, v) = (r cos t, r sin t, z) with
/// t = t0 + u * dt and z = z0 + v * dz, from r and its first and second partial derivatives in u and v.
SurfacePoint cylindrical_surface_point(double theta, double dtheta_du, double z, double dz_dv, double r,
                                       double r_u, double r_v, double r_uu, double r_uv, double r_vv);

/// The interpolated scan: bicubic Catmull-Rom interpolation of the radius grid, periodic in u.
/// It passes through every valid sample and is C1 across cells (C2 inside a cell).
/// A query is answered where the four samples around (u, v) are valid, or on the edge or corner of a cell
/// whose four samples are (a valid area's closed outline is on the surface); missing neighbours of the 4x4
/// stencil (void or beyond the top and bottom rows) are extrapolated linearly from the valid ones, so the
/// surface reaches up to the edge of every valid area.
/// Accuracy on smooth shapes (tests/grid/surface_test.cpp asserts these): position error O(h^3),
/// normal error O(h^2), curvature error O(h), with h the sample spacing.
/// The grid is borrowed: it must outlive the surface and not change while the surface is used (the
/// surface keeps a table of the cells whose whole stencil is valid, built when it is constructed).
class GridSurface final : public Surface {
 public:
  explicit GridSurface(const ScanGrid& grid);
  std::optional<SurfacePoint> evaluate(double u, double v) const override;
  std::optional<Vec3> position(double u, double v) const override;
  std::optional<SurfaceTangents> tangents(double u, double v) const override;
  /// Interpolated radius in mm, or nullopt in void.
  std::optional<double> radius(double u, double v) const;
  const GridMetadata& layout() const override { return grid_.metadata(); }
  double period_u() const override { return grid_.n_angle(); }
  double v_min() const override { return 0.0; }
  double v_max() const override { return grid_.n_height() - 1; }
  const ScanGrid& grid() const noexcept { return grid_; }

 private:
  struct Patch;  // the 4x4 radii around a cell, with extrapolated gaps
  bool gather(double u, double v, Patch& patch) const;
  // The interpolated radius at the patch's (u, v).
  static double patch_radius(const Patch& patch);
  // (cos t, sin t) of the angle at the patch's (u, v).
  std::pair<double, double> direction(const Patch& patch) const;
  const ScanGrid& grid_;
  std::vector<std::uint8_t> full_stencil_;       // per cell: its 4x4 stencil is valid and inside the rows
  std::vector<double> column_cos_, column_sin_;  // of each column's angle
};

/// An exact star-shaped surface r = f(theta, z), given with its partial derivatives, laid over the same
/// index space as a grid's metadata. For tests and analytic benchmarks.
struct RadialFunction {
  /// Returns {r, r_theta, r_z, r_thetatheta, r_thetaz, r_zz} at (theta, z), or nullopt where undefined.
  std::function<std::optional<std::array<double, 6>>(double theta, double z)> eval;
};

class AnalyticSurface final : public Surface {
 public:
  AnalyticSurface(RadialFunction f, int n_angle, int n_height, GridMetadata meta);
  std::optional<SurfacePoint> evaluate(double u, double v) const override;
  const GridMetadata& layout() const override { return meta_; }
  double period_u() const override { return n_angle_; }
  double v_min() const override { return 0.0; }
  double v_max() const override { return n_height_ - 1; }

  /// Samples the function at every cell centre into a grid with the same metadata (void where undefined).
  ScanGrid sample() const;

  static AnalyticSurface cylinder(double radius_mm, int n_angle, int n_height, GridMetadata meta);
  static AnalyticSurface sphere(double radius_mm, int n_angle, int n_height, GridMetadata meta);
  /// Surface of revolution r(z) = base + amplitude * sin(2 pi z / wavelength), with an angular ripple
  /// ripple * cos(lobes * theta) added (0 keeps it a surface of revolution).
  static AnalyticSurface bumpy(double base_mm, double amplitude_mm, double wavelength_mm, double ripple_mm,
                               int lobes, int n_angle, int n_height, GridMetadata meta);

 private:
  RadialFunction f_;
  int n_angle_, n_height_;
  GridMetadata meta_;
};

}  // namespace scanmesh

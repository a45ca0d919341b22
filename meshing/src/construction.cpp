#include "scanmesh/meshing/construction.hpp"
#include "scanmesh/meshing/quality.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace scanmesh::meshing {
namespace {

// The apex at rotation phi about the edge: phi = 0 in the tangent plane on the left, phi > 0 towards the
// outside (along the normal), phi < 0 into the surface.
Vec3 apex_at(const Vec3& mid, const Vec3& left, const Vec3& normal, double height, double phi) {
  return mid + height * (std::cos(phi) * left + std::sin(phi) * normal);
}

// Unwraps u next to a reference u (whole turns).
Vec2 near(const Vec2& uv, double ref_u, double period) {
  return {uv.x() + std::round((ref_u - uv.x()) / period) * period, uv.y()};
}

}  // namespace

std::optional<RotativeResult> rotative_apex(const Surface& surface, const SurfaceNode& a,
                                            const SurfaceNode& b, double side_mm,
                                            const RotativeOptions& opt) {
  const Vec3 ab = b.xyz - a.xyz;
  const double base = ab.norm();
  if (!(base > 0.0) || !(side_mm > 0.5 * base)) return std::nullopt;
  const Vec3 t = ab / base;
  const Vec3 mid = 0.5 * (a.xyz + b.xyz);
  const Vec2 mid_uv = 0.5 * (a.uv + b.uv);
  const auto m = surface.evaluate(mid_uv.x(), std::clamp(mid_uv.y(), surface.v_min(), surface.v_max()));
  if (!m) return std::nullopt;
  // The normal, made exactly perpendicular to the edge; the left direction completes the frame.
  Vec3 n = m->normal - m->normal.dot(t) * t;
  if (!(n.norm() > 1e-12)) return std::nullopt;
  n.normalize();
  const Vec3 left = n.cross(t);
  const double period = surface.period_u();

  RotativeResult result;
  std::optional<RotativeResult> best;  // the attempt nearest the surface, should none meet the tolerance
  for (double side = side_mm; side >= opt.min_side_share * side_mm && side > 0.5 * base; side *= opt.shrink) {
    const double height = std::sqrt(side * side - 0.25 * base * base);
    auto offset = [&](double phi) { return surface.radial_offset(apex_at(mid, left, n, height, phi)); };
    // Bracket a sign change of the offset, searching outwards from the tangent plane on both sides.
    std::optional<double> lo, hi;
    const auto f0 = offset(0.0);
    if (f0 && *f0 == 0.0) {
      lo = hi = 0.0;
    } else if (f0) {
      const double step = std::numbers::pi / 36;  // 5 degrees
      const double dir = *f0 > 0 ? -1.0 : 1.0;    // outside: turn into the surface; inside: turn out
      double prev = 0.0, fprev = *f0;
      for (int k = 1; k <= 17; ++k) {
        const double phi = dir * step * k;
        const auto f = offset(phi);
        if (!f) break;
        if ((*f <= 0.0) != (fprev <= 0.0)) {
          lo = prev;
          hi = phi;
          break;
        }
        prev = phi;
        fprev = *f;
      }
    }
    if (!lo || !hi) {  // no rotation reaches the surface with this side: try a shorter one
      ++result.shortenings;
      continue;
    }
    // Regula falsi with the Illinois modification on phi: the offset changes sign between lo and hi, and
    // a smooth surface makes it nearly linear there, so a few steps reach the surface (bisection needs ~40).
    double p0 = *lo, p1 = *hi;
    auto f_lo = offset(p0), f_hi = offset(p1);
    double pm = 0.5 * (p0 + p1);
    int kept = 0;  // which end stayed last time: -1 low, +1 high
    for (int it = 0; it < 40 && f_lo && f_hi; ++it) {
      const double denom = *f_hi - *f_lo;
      pm = denom != 0.0 ? p1 - *f_hi * (p1 - p0) / denom : 0.5 * (p0 + p1);
      if (!(pm > std::min(p0, p1) && pm < std::max(p0, p1))) pm = 0.5 * (p0 + p1);
      const auto fm = offset(pm);
      if (!fm) break;
      if (std::abs(*fm) < 1e-5 * height || std::abs(p1 - p0) < 1e-9) break;
      if ((*fm <= 0.0) == (*f_lo <= 0.0)) {
        p0 = pm;
        f_lo = fm;
        if (kept == 1) *f_hi *= 0.5;
        kept = 1;
      } else {
        p1 = pm;
        f_hi = fm;
        if (kept == -1) *f_lo *= 0.5;
        kept = -1;
      }
    }
    // The apex itself, projected radially onto the surface (the root finder left it within 1e-7 of its height
    // from it).
    const Vec3 guess = apex_at(mid, left, n, height, pm);
    const Vec2 uv = near(surface.parameter_of(guess), mid_uv.x(), period);
    const auto on = surface.position(uv.x(), uv.y());
    const auto off_a = on ? surface.radial_offset(0.5 * (a.xyz + *on)) : std::nullopt;
    const auto off_b = on ? surface.radial_offset(0.5 * (b.xyz + *on)) : std::nullopt;
    if (!off_a || !off_b) {
      ++result.shortenings;
      continue;
    }
    result.node = {uv, *on};
    result.side_mm = side;
    result.centre_distance_mm = std::max(std::abs(*off_a), std::abs(*off_b));
    if (result.centre_distance_mm > opt.centre_tolerance_mm) {
      // The radial offset overstates the distance many times on a steep flank or an occluded step, where the
      // radial ray runs along the surface: measured there to the closest surface point instead, so a
      // triangle that lies on a wall is not shortened for a sag it does not have.
      const auto da = distance_to_surface(surface, 0.5 * (a.xyz + *on));
      const auto db = distance_to_surface(surface, 0.5 * (b.xyz + *on));
      if (da && db) result.centre_distance_mm = std::max(*da, *db);
    }
    if (result.centre_distance_mm <= opt.centre_tolerance_mm) return result;
    if (!best || result.centre_distance_mm < best->centre_distance_mm) best = result;
    ++result.shortenings;
  }
  if (best && opt.keep_nearest) {
    best->within_tolerance = false;
    best->shortenings = result.shortenings;
    return best;
  }
  return std::nullopt;
}

}  // namespace scanmesh::meshing

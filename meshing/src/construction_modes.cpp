#include "mesher_state.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <optional>

#include "scanmesh/meshing/construction.hpp"

// How each construction mode builds the ideal triangle's apex R and where it measures (docs/meshing.md,
// "Candidates", "The Figure 5 rule"): 2d in index space, rotative on the surface.
namespace scanmesh::meshing {

// The apex of the ideal triangle on A->B in the construction mode's own space. Returns false when there is
// none on the surface.
bool ideal_node(const Surface& surface, ConstructionMode mode, const RotativeOptions& rot, const LocalNode& a,
                const LocalNode& b_in, double side_mm, LocalNode& out) {
  const double period = surface.period_u();
  LocalNode b = b_in;
  b.uv.x() += std::round((a.uv.x() - b.uv.x()) / period) * period;
  if (mode == ConstructionMode::rotative) {
    const auto r = rotative_apex(surface, {a.uv, a.xyz}, {b.uv, b.xyz}, side_mm, rot);
    if (!r) return false;
    out.uv = {wrap_u(r->node.uv.x(), period), r->node.uv.y()};
    out.xyz = r->node.xyz;
    out.size = r->side_mm;
    out.over_tolerance = !r->within_tolerance;
    return true;
  }
  // 2d: the equilateral triangle in index space, its side scaled by the edge's own mm per index unit.
  const Vec2 ab = b.uv - a.uv;
  const double len_uv = ab.norm();
  const double len_mm = (b.xyz - a.xyz).norm();
  if (!(len_uv > 0) || !(len_mm > 0)) return false;
  const double side_uv = side_mm * len_uv / len_mm;
  const double height = std::sqrt(std::max(0.0, side_uv * side_uv - 0.25 * len_uv * len_uv));
  const Vec2 r = 0.5 * (a.uv + b.uv) + height * Vec2(-ab.y(), ab.x()) / len_uv;
  if (r.y() < surface.v_min() || r.y() > surface.v_max()) return false;
  const auto p = surface.position(r.x(), r.y());
  if (!p) return false;
  out.uv = {wrap_u(r.x(), period), r.y()};
  out.xyz = *p;
  out.size = side_mm;
  return true;
}

// The node on the surface at a point of the mode's space (in_space): rotative, where the radial ray through
// it meets the surface; 2d, at that point of index space. Its size is its mean 3D distance to A and B.
bool node_at(const Surface& surface, ConstructionMode mode, const Vec3& p, const LocalNode& a,
             const LocalNode& b, LocalNode& out) {
  const double period = surface.period_u();
  const Vec2 uv = mode == ConstructionMode::rotative ? surface.parameter_of(p) : Vec2(p.x(), p.y());
  if (!(uv.y() >= surface.v_min() && uv.y() <= surface.v_max())) return false;
  const auto q = surface.position(uv.x(), uv.y());
  if (!q) return false;
  out.uv = {wrap_u(uv.x(), period), uv.y()};
  out.xyz = *q;
  out.size = 0.5 * ((*q - a.xyz).norm() + (*q - b.xyz).norm());
  return out.size > 0;
}

Vec3 in_space(const LocalNode& p, const LocalNode& ref, ConstructionMode mode, double period) {
  if (mode == ConstructionMode::rotative) return p.xyz;
  const double u = p.uv.x() + std::round((ref.uv.x() - p.uv.x()) / period) * period;
  return {u, p.uv.y(), 0.0};
}

bool figure5_prefers_s(const Vec3& a, const Vec3& b, const Vec3& r, const Vec3& s, double l1, double l2) {
  const Vec3 m = 0.5 * (a + b);
  const double base = (b - a).norm();
  const Vec3 t = (b - a) / base;
  Vec3 n = (r - m) - (r - m).dot(t) * t;
  const double h_r = n.norm();
  if (!(h_r > 0)) return false;
  n /= h_r;
  const double h_s = (s - m).dot(n);
  const double off = ((s - m) - h_s * n).norm();
  return h_s >= l1 * h_r && h_s <= h_r / l1 && off <= l2 * base;
}

std::optional<Vec3> figure5_circumcentre(const Vec3& a, const Vec3& b, const Vec3& r, const Vec3& s,
                                         double l1) {
  const Vec3 m = 0.5 * (a + b);
  const Vec3 ab = b - a, as = s - a;
  const Vec3 nrm = ab.cross(as);
  const double n2 = nrm.squaredNorm();
  const double base = ab.norm();
  if (!(n2 > 1e-18 * ab.squaredNorm() * as.squaredNorm()) || !(base > 0)) return std::nullopt;
  const Vec3 t = ab / base;
  Vec3 up = (r - m) - (r - m).dot(t) * t;
  const double h_r = up.norm();
  if (!(h_r > 0)) return std::nullopt;
  up /= h_r;
  const Vec3 c = a + (as.squaredNorm() * nrm.cross(ab) + ab.squaredNorm() * as.cross(nrm)) / (2.0 * n2);
  const double rho = (c - a).norm(), side = (r - a).norm();
  const double h_c = (c - m).dot(up);
  if (h_c >= l1 * h_r && rho >= l1 * side && rho <= side / l1) return c;
  return std::nullopt;
}

}  // namespace scanmesh::meshing

#include "construction_modes.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <utility>

#include "scanmesh/meshing/construction.hpp"
#include "scanmesh/meshing/quality.hpp"

// The construction modes (docs/meshing.md, "Construction modes") and the Figure 5 rule they share
// ("The Figure 5 rule"): 2d in index space, rotative on the surface, and the metric mode, the rotative one
// in a chart scaled to the region's cells.
namespace scanmesh::meshing {

double Construction::chart_stretch(const RegionMap& /*map*/, const Region& /*reg*/,
                                   const std::vector<LocalNode>& /*boundary*/) const {
  return 1.0;
}

namespace {

// 2d, the paper's method: the equilateral triangle in index space, its side scaled by the edge's own mm per
// index unit, measured and accepted in index space.
class PlanarConstruction final : public Construction {
 public:
  explicit PlanarConstruction(const Surface& surface) : Construction(surface) {}
  ConstructionMode mode() const noexcept override { return ConstructionMode::planar; }

  bool ideal(const LocalNode& a, const LocalNode& b_in, double side_mm, LocalNode& out) const override {
    const Vec2 b = unwrapped_near(b_in.uv, a.uv, period());
    const Vec2 ab = b - a.uv;
    const double len_uv = ab.norm();
    const double len_mm = (b_in.xyz - a.xyz).norm();
    if (!(len_uv > 0) || !(len_mm > 0)) return false;
    const double side_uv = side_mm * len_uv / len_mm;
    const double height = std::sqrt(std::max(0.0, side_uv * side_uv - 0.25 * len_uv * len_uv));
    const Vec2 r = 0.5 * (a.uv + b) + height * Vec2(-ab.y(), ab.x()) / len_uv;
    if (r.y() < surface().v_min() || r.y() > surface().v_max()) return false;
    const auto p = surface().position(r.x(), r.y());
    if (!p) return false;
    out.uv = {wrap_u(r.x(), period()), r.y()};
    out.xyz = *p;
    out.size = side_mm;
    out.over_tolerance = false;
    return true;
  }

  bool node_at(const Vec3& p, const LocalNode& a, const LocalNode& b, LocalNode& out) const override {
    return put_on_surface(Vec2(p.x(), p.y()), a, b, out);
  }

  Vec3 space(const LocalNode& p, const LocalNode& ref) const override {
    const Vec2 uv = unwrapped_near(p.uv, ref.uv, period());
    return {uv.x(), uv.y(), 0.0};
  }

  bool shaped(const LocalNode& a, const LocalNode& b, const LocalNode& x, double min_gamma) const override {
    return triangle_gamma(space(a, a), space(b, a), space(x, a)) >= min_gamma;
  }

  bool survival_on_surface() const noexcept override { return false; }

  // The node at (u, v) of index space, shared with the surface modes' radial projection.
  bool put_on_surface(const Vec2& uv, const LocalNode& a, const LocalNode& b, LocalNode& out) const {
    if (!(uv.y() >= surface().v_min() && uv.y() <= surface().v_max())) return false;
    const auto q = surface().position(uv.x(), uv.y());
    if (!q) return false;
    out.uv = {wrap_u(uv.x(), period()), uv.y()};
    out.xyz = *q;
    out.size = 0.5 * ((*q - a.xyz).norm() + (*q - b.xyz).norm());
    out.over_tolerance = false;
    return out.size > 0;
  }
};

// Rotative: R from the rotative construction (meshing/construction.hpp) on the surface, everything measured
// in 3D, R's survival the surface's Delaunay test; the planar R where the surface defeats it.
class RotativeConstruction : public Construction {
 public:
  RotativeConstruction(const Surface& surface, const RotativeOptions& options)
      : Construction(surface), options_(options), planar_(surface) {}
  ConstructionMode mode() const noexcept override { return ConstructionMode::rotative; }

  bool ideal(const LocalNode& a, const LocalNode& b_in, double side_mm, LocalNode& out) const override {
    const Vec2 b = unwrapped_near(b_in.uv, a.uv, period());
    const auto r = rotative_apex(surface(), {a.uv, a.xyz}, {b, b_in.xyz}, side_mm, options_);
    if (!r) return false;
    out.uv = {wrap_u(r->node.uv.x(), period()), r->node.uv.y()};
    out.xyz = r->node.xyz;
    out.size = r->side_mm;
    out.over_tolerance = !r->within_tolerance;
    return true;
  }

  // Where the radial ray through p meets the surface.
  bool node_at(const Vec3& p, const LocalNode& a, const LocalNode& b, LocalNode& out) const override {
    return planar_.put_on_surface(surface().parameter_of(p), a, b, out);
  }

  Vec3 space(const LocalNode& p, const LocalNode& /*ref*/) const override { return p.xyz; }

  bool shaped(const LocalNode& a, const LocalNode& b, const LocalNode& x, double min_gamma) const override {
    if (triangle_gamma(a.xyz, b.xyz, x.xyz) < min_gamma) return false;
    const Vec2 c = (a.uv + unwrapped_near(b.uv, a.uv, period()) + unwrapped_near(x.uv, a.uv, period())) / 3.0;
    const auto sp = surface().evaluate(c.x(), std::clamp(c.y(), surface().v_min(), surface().v_max()));
    return !sp || (b.xyz - a.xyz).cross(x.xyz - a.xyz).dot(sp->normal) > 0;
  }

  bool survival_on_surface() const noexcept override { return true; }
  const Construction* fallback() const noexcept override { return &planar_; }

 private:
  RotativeOptions options_;
  PlanarConstruction planar_;
};

// The metric mode: the rotative construction in a chart whose v is scaled to the region's cells, so the
// CDT's empty-circle test, and with it S, is the surface's rather than index space's (docs/meshing.md,
// "The chart's metric").
class MetricConstruction final : public RotativeConstruction {
 public:
  using RotativeConstruction::RotativeConstruction;

  bool arc_chart() const override { return true; }

  // How much longer a v step is than a u step on the region's surface, from the first fundamental form
  // over the region: the area-weighted median of sqrt(G / E), clamped to [1/4, 4]; 1 where it varies more
  // than 2 : 1 between the quartiles. The median keeps steep flanks, where G grows without bound, from
  // setting it; the area weights keep the rows near a pole, where E vanishes, from setting it.
  double chart_stretch(const RegionMap& map, const Region& reg,
                       const std::vector<LocalNode>& boundary) const override {
    // (ratio, weight) pairs: at a spread of the region's own sample points, weighted by the surface area
    // a cell holds there; the boundary nodes, equally weighted, where the map has no cells for the region.
    std::vector<std::pair<double, double>> samples;
    auto add = [&](double u, double v, bool by_area) {
      const auto t = surface().tangents(u, std::clamp(v, surface().v_min(), surface().v_max()));
      if (!t) return;
      const double su = t->du.norm(), sv = t->dv.norm();
      const double w = by_area ? t->du.cross(t->dv).norm() : 1.0;
      if (su > 0 && sv > 0 && std::isfinite(sv / su) && w > 0) samples.emplace_back(sv / su, w);
    };
    for (const auto& [column, row] : region_cell_spread(map, reg)) add(double(column), double(row), true);
    if (samples.empty()) {
      for (const auto& n : boundary) add(n.uv.x(), n.uv.y(), false);
    }
    if (samples.empty()) return 1.0;
    std::sort(samples.begin(), samples.end());
    double total = 0;
    for (const auto& [ratio, w] : samples) total += w;
    // The weighted quartiles and median.
    std::array<double, 3> q{samples.back().first, samples.back().first, samples.back().first};
    double below = 0;
    std::size_t k = 0;
    for (const auto& [ratio, w] : samples) {
      below += w;
      while (k < 3 && below >= 0.25 * double(k + 1) * total) q[k++] = ratio;
    }
    // One scale stands for the region's metric only where the ratio is nearly the same over it: a region
    // around a body far from round, over a nose's flanks or reaching a pole keeps index space, where one
    // scale would make the chart's circles wrong by more than they were (on a thin ellipsoid its S joined
    // the two sides of the body).
    constexpr double kMaxSpread = 2;
    if (!(q[2] <= kMaxSpread * q[0])) return 1.0;
    constexpr double kMaxStretch = 4;
    return std::clamp(q[1], 1 / kMaxStretch, kMaxStretch);
  }
};

}  // namespace

std::unique_ptr<Construction> make_construction(ConstructionMode mode, bool metric_chart,
                                                const Surface& surface, const RotativeOptions& rotative) {
  if (mode == ConstructionMode::planar) return std::make_unique<PlanarConstruction>(surface);
  if (metric_chart) return std::make_unique<MetricConstruction>(surface, rotative);
  return std::make_unique<RotativeConstruction>(surface, rotative);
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

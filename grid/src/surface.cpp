#include "scanmesh/grid/surface.hpp"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>

#include "scanmesh/base/error.hpp"

namespace scanmesh {

std::optional<Vec3> Surface::position(double u, double v) const {
  auto p = evaluate(u, v);
  if (!p) return std::nullopt;
  return p->position;
}

std::optional<SurfaceTangents> Surface::tangents(double u, double v) const {
  auto p = evaluate(u, v);
  if (!p) return std::nullopt;
  return SurfaceTangents{p->position, p->du, p->dv};
}

Vec2 Surface::parameter_of(const Vec3& p) const {
  const GridMetadata& m = layout();
  double u = (std::atan2(p.y(), p.x()) - m.angle_origin_rad) / m.angle_step_rad;
  u = std::fmod(u, period_u());
  if (u < 0) u += period_u();
  return {u, (p.z() - m.height_origin_mm) / m.height_step_mm};
}

std::optional<double> Surface::radial_offset(const Vec3& p) const {
  const Vec2 uv = parameter_of(p);
  const auto on = position(uv.x(), uv.y());
  if (!on) return std::nullopt;
  return std::hypot(p.x(), p.y()) - std::hypot(on->x(), on->y());
}

namespace {

SurfacePoint surface_point_along(const Vec3& er, double a, double z, double b, double r, double r_u,
                                 double r_v, double r_uu, double r_uv, double r_vv) {
  const Vec3 et(-er.y(), er.x(), 0.0);
  const Vec3 ez(0.0, 0.0, 1.0);
  SurfacePoint s;
  s.position = r * er + z * ez;
  s.du = r_u * er + r * a * et;
  s.dv = r_v * er + b * ez;
  const Vec3 uu = (r_uu - r * a * a) * er + 2.0 * r_u * a * et;
  const Vec3 uv = r_uv * er + r_v * a * et;
  const Vec3 vv = r_vv * er;
  const Vec3 cross = s.du.cross(s.dv);
  const double len = cross.norm();
  s.normal = len > 0.0 ? Vec3(cross / len) : er;
  s.E = s.du.dot(s.du);
  s.F = s.du.dot(s.dv);
  s.G = s.dv.dot(s.dv);
  s.L = -uu.dot(s.normal);
  s.M = -uv.dot(s.normal);
  s.N = -vv.dot(s.normal);
  const double det = s.E * s.G - s.F * s.F;
  if (det > 0.0) {
    const double H = (s.E * s.N - 2.0 * s.F * s.M + s.G * s.L) / (2.0 * det);
    const double K = (s.L * s.N - s.M * s.M) / det;
    const double d = std::sqrt(std::max(0.0, H * H - K));
    s.k1 = H + d;
    s.k2 = H - d;
  }
  return s;
}

}  // namespace

SurfacePoint cylindrical_surface_point(double theta, double a, double z, double b, double r, double r_u,
                                       double r_v, double r_uu, double r_uv, double r_vv) {
  return surface_point_along(Vec3(std::cos(theta), std::sin(theta), 0.0), a, z, b, r, r_u, r_v, r_uu, r_uv,
                             r_vv);
}

// ---------------------------------------------------------------------------------------------------
// GridSurface

namespace {

// Catmull-Rom weights and their first and second derivatives at t in [0, 1].
struct CubicWeights {
  double w[4], d1[4], d2[4];
  explicit CubicWeights(double t) {
    const double t2 = t * t, t3 = t2 * t;
    w[0] = 0.5 * (-t + 2 * t2 - t3);
    w[1] = 0.5 * (2 - 5 * t2 + 3 * t3);
    w[2] = 0.5 * (t + 4 * t2 - 3 * t3);
    w[3] = 0.5 * (-t2 + t3);
    d1[0] = 0.5 * (-1 + 4 * t - 3 * t2);
    d1[1] = 0.5 * (-10 * t + 9 * t2);
    d1[2] = 0.5 * (1 + 8 * t - 9 * t2);
    d1[3] = 0.5 * (-2 * t + 3 * t2);
    d2[0] = 0.5 * (4 - 6 * t);
    d2[1] = 0.5 * (-10 + 18 * t);
    d2[2] = 0.5 * (8 - 18 * t);
    d2[3] = 0.5 * (-2 + 6 * t);
  }
};

}  // namespace

struct GridSurface::Patch {
  double r[4][4];  // r[j][i]: row v0 - 1 + j, column u0 - 1 + i
  int u0 = 0, v0 = 0;
  double tu = 0, tv = 0;
  int column = 0;       // the column of the cell holding u, before an edge moves the patch to its neighbour
  double fraction = 0;  // u's place in that column's cell, in [0, 1)
};

GridSurface::GridSurface(const ScanGrid& grid) : grid_(grid) {
  column_cos_.resize(std::size_t(grid.n_angle()));
  column_sin_.resize(std::size_t(grid.n_angle()));
  for (int iu = 0; iu < grid.n_angle(); ++iu) {
    column_cos_[std::size_t(iu)] = std::cos(grid.angle_at(iu));
    column_sin_[std::size_t(iu)] = std::sin(grid.angle_at(iu));
  }
  // Which cells have a whole 4x4 stencil of valid samples, so that most queries read their patch with no
  // validity checks, extrapolation or index wrapping: 4 valid columns in a row, then 4 such rows.
  const int na = grid.n_angle(), nh = grid.n_height();
  std::vector<std::uint8_t> across(grid.cell_count(), 0);
  for (int iv = 0; iv < nh; ++iv) {
    for (int iu = 0; iu < na; ++iu) {
      across[grid.index(iu, iv)] = std::uint8_t(grid.valid(iu - 1, iv) && grid.valid(iu, iv) &&
                                                grid.valid(iu + 1, iv) && grid.valid(iu + 2, iv));
    }
  }
  full_stencil_.assign(grid.cell_count(), 0);
  for (int iv = 1; iv + 2 < nh; ++iv) {
    for (int iu = 0; iu < na; ++iu) {
      full_stencil_[grid.index(iu, iv)] =
          std::uint8_t(across[grid.index(iu, iv - 1)] && across[grid.index(iu, iv)] &&
                       across[grid.index(iu, iv + 1)] && across[grid.index(iu, iv + 2)]);
    }
  }
}

bool GridSurface::gather(double u, double v, Patch& p) const {
  const int nh = grid_.n_height(), na = grid_.n_angle();
  if (!std::isfinite(u) || !std::isfinite(v) || v < 0.0 || v > nh - 1) return false;
  const double fu = std::floor(u);
  // Most queries are already in [0, n_angle): those skip the floating-point and integer remainders.
  const int u0 = fu >= 0.0 && fu < double(na) ? int(fu) : grid_.wrap_u(int(std::fmod(fu, double(na))));
  const double tu = u - fu;
  const int v0 = std::min(int(std::floor(v)), nh - 2);
  const double tv = v - v0;
  // The cell holding (u, v); a point on a cell's edge or corner also belongs to the cells beside it, so
  // a void edge traced along samples stays on the surface from whichever side is valid.
  auto core = [&](int cu, int cv) {
    return cv >= 0 && cv + 1 < nh && grid_.valid(cu, cv) && grid_.valid(cu + 1, cv) &&
           grid_.valid(cu, cv + 1) && grid_.valid(cu + 1, cv + 1);
  };
  p.u0 = u0, p.tu = tu, p.v0 = v0, p.tv = tv;
  p.column = u0, p.fraction = tu;
  if (full_stencil_[std::size_t(v0) * std::size_t(na) + std::size_t(u0)] != 0) {
    const std::span<const float> radii = grid_.radii();
    const std::array<int, 4> column{u0 == 0 ? na - 1 : u0 - 1, u0, u0 + 1 < na ? u0 + 1 : u0 + 1 - na,
                                    u0 + 2 < na ? u0 + 2 : u0 + 2 - na};
    for (int j = 0; j < 4; ++j) {
      const std::size_t row = std::size_t(v0 - 1 + j) * std::size_t(na);
      for (int i = 0; i < 4; ++i) p.r[j][i] = radii[row + std::size_t(column[std::size_t(i)])];
    }
    return true;
  }
  if (!core(u0, v0)) {
    // Within a rounding of a cell's edge (a point mapped back from 3D) counts as on it.
    constexpr double kEdge = 1e-7;
    const int du = tu <= kEdge ? -1 : tu >= 1.0 - kEdge ? 1 : 0;
    const int dv = tv <= kEdge && v0 > 0 ? -1 : tv >= 1.0 - kEdge && v0 + 2 < nh ? 1 : 0;
    bool found = false;
    for (const auto& [su, sv] : {std::pair{du, 0}, std::pair{0, dv}, std::pair{du, dv}}) {
      if ((su == 0 && sv == 0) || !core(u0 + su, v0 + sv)) continue;
      p.u0 = grid_.wrap_u(u0 + su), p.tu = su < 0 ? 1.0 : su > 0 ? 0.0 : tu;
      p.v0 = v0 + sv, p.tv = sv < 0 ? 1.0 : sv > 0 ? 0.0 : tv;
      found = true;
      break;
    }
    if (!found) return false;
  }
  bool have[4][4];
  for (int j = 0; j < 4; ++j) {
    const int iv = p.v0 - 1 + j;
    for (int i = 0; i < 4; ++i) {
      const int iu = p.u0 - 1 + i;
      have[j][i] = iv >= 0 && iv < nh && grid_.valid(iu, iv);
      if (have[j][i]) p.r[j][i] = grid_.radius(iu, iv);
    }
  }
  // Gaps in the stencil: linear extrapolation, first along u in the two core rows, then along v.
  for (int j = 1; j <= 2; ++j) {
    if (!have[j][0]) p.r[j][0] = 2 * p.r[j][1] - p.r[j][2];
    if (!have[j][3]) p.r[j][3] = 2 * p.r[j][2] - p.r[j][1];
  }
  for (int i = 0; i < 4; ++i) {
    if (!have[0][i]) p.r[0][i] = 2 * p.r[1][i] - p.r[2][i];
    if (!have[3][i]) p.r[3][i] = 2 * p.r[2][i] - p.r[1][i];
  }
  return true;
}

// The angle is the column's plus the fraction's share of a step: from the column's table entry by the
// angle-sum identities, with the short rotation's sine and cosine as Taylor polynomials. Those are exact to
// rounding for a step up to 0.05 rad (a grid of 126 columns or more; the first term left out is below
// 1e-17 of the result), and took less than half the time of the library's sincos, which was a tenth of the
// head's default mesh.
std::pair<double, double> GridSurface::direction(const Patch& p) const {
  const double step = grid_.metadata().angle_step_rad;
  const double c0 = column_cos_[std::size_t(p.column)], s0 = column_sin_[std::size_t(p.column)];
  constexpr double kSeriesStep = 0.05;
  if (!(std::abs(step) <= kSeriesStep)) {
    const double t = grid_.angle_at(p.column + p.fraction);
    return {std::cos(t), std::sin(t)};
  }
  constexpr double s3 = -1.0 / 6, s5 = 1.0 / 120, s7 = -1.0 / 5040, s9 = 1.0 / 362880;
  constexpr double c2 = -1.0 / 2, c4 = 1.0 / 24, c6 = -1.0 / 720, c8 = 1.0 / 40320, c10 = -1.0 / 3628800;
  const double d = p.fraction * step, d2 = d * d;
  const double sd = d + d * d2 * (s3 + d2 * (s5 + d2 * (s7 + d2 * s9)));
  const double cd = 1 + d2 * (c2 + d2 * (c4 + d2 * (c6 + d2 * (c8 + d2 * c10))));
  return {c0 * cd - s0 * sd, s0 * cd + c0 * sd};
}

double GridSurface::patch_radius(const Patch& p) {
  const CubicWeights wu(p.tu), wv(p.tv);
  double r = 0;
  for (int j = 0; j < 4; ++j) {
    double row = 0;
    for (int i = 0; i < 4; ++i) row += wu.w[i] * p.r[j][i];
    r += wv.w[j] * row;
  }
  return r;
}

std::optional<double> GridSurface::radius(double u, double v) const {
  Patch p;
  if (!gather(u, v, p)) return std::nullopt;
  return patch_radius(p);
}

std::optional<Vec3> GridSurface::position(double u, double v) const {
  Patch p;
  if (!gather(u, v, p)) return std::nullopt;
  const double r = patch_radius(p);
  const auto [c, s] = direction(p);
  return Vec3(r * c, r * s, grid_.height_at(v));
}

std::optional<SurfaceTangents> GridSurface::tangents(double u, double v) const {
  Patch p;
  if (!gather(u, v, p)) return std::nullopt;
  const CubicWeights wu(p.tu), wv(p.tv);
  double r = 0, r_u = 0, r_v = 0;
  for (int j = 0; j < 4; ++j) {
    double row = 0, row_u = 0;
    for (int i = 0; i < 4; ++i) {
      row += wu.w[i] * p.r[j][i];
      row_u += wu.d1[i] * p.r[j][i];
    }
    r += wv.w[j] * row;
    r_v += wv.d1[j] * row;
    r_u += wv.w[j] * row_u;
  }
  // As in surface_point_along, so the two agree to the bit.
  const auto& m = grid_.metadata();
  const auto [c, s] = direction(p);
  const Vec3 er(c, s, 0.0);
  const Vec3 et(-er.y(), er.x(), 0.0);
  const Vec3 ez(0.0, 0.0, 1.0);
  return SurfaceTangents{r * er + grid_.height_at(v) * ez, r_u * er + r * m.angle_step_rad * et,
                         r_v * er + m.height_step_mm * ez};
}

std::optional<SurfacePoint> GridSurface::evaluate(double u, double v) const {
  Patch p;
  if (!gather(u, v, p)) return std::nullopt;
  const CubicWeights wu(p.tu), wv(p.tv);
  double r = 0, r_u = 0, r_v = 0, r_uu = 0, r_uv = 0, r_vv = 0;
  for (int j = 0; j < 4; ++j) {
    double row = 0, row_u = 0, row_uu = 0;
    for (int i = 0; i < 4; ++i) {
      row += wu.w[i] * p.r[j][i];
      row_u += wu.d1[i] * p.r[j][i];
      row_uu += wu.d2[i] * p.r[j][i];
    }
    r += wv.w[j] * row;
    r_v += wv.d1[j] * row;
    r_vv += wv.d2[j] * row;
    r_u += wv.w[j] * row_u;
    r_uv += wv.d1[j] * row_u;
    r_uu += wv.w[j] * row_uu;
  }
  const auto& m = grid_.metadata();
  const auto [c, s] = direction(p);
  return surface_point_along(Vec3(c, s, 0.0), m.angle_step_rad, grid_.height_at(v), m.height_step_mm, r, r_u,
                             r_v, r_uu, r_uv, r_vv);
}

// ---------------------------------------------------------------------------------------------------
// AnalyticSurface

AnalyticSurface::AnalyticSurface(RadialFunction f, int n_angle, int n_height, GridMetadata meta)
    : f_(std::move(f)), n_angle_(n_angle), n_height_(n_height), meta_(std::move(meta)) {
  // Validates the layout and fills a default angle step exactly as a grid would.
  meta_ = ScanGrid(n_angle, 2, meta_).metadata();
  if (n_height < 2 || n_height > ScanGrid::kMaxSize)
    throw ArgumentError("analytic surface height count out of range");
}

std::optional<SurfacePoint> AnalyticSurface::evaluate(double u, double v) const {
  if (!std::isfinite(u) || !std::isfinite(v) || v < 0.0 || v > n_height_ - 1) return std::nullopt;
  const double a = meta_.angle_step_rad, b = meta_.height_step_mm;
  const double theta = meta_.angle_origin_rad + u * a;
  const double z = meta_.height_origin_mm + v * b;
  const auto d = f_.eval(theta, z);
  if (!d) return std::nullopt;
  const auto& [r, rt, rz, rtt, rtz, rzz] = *d;
  return cylindrical_surface_point(theta, a, z, b, r, rt * a, rz * b, rtt * a * a, rtz * a * b, rzz * b * b);
}

ScanGrid AnalyticSurface::sample() const {
  ScanGrid g(n_angle_, n_height_, meta_);
  for (int iv = 0; iv < n_height_; ++iv) {
    for (int iu = 0; iu < n_angle_; ++iu) {
      const auto d = f_.eval(g.angle_at(iu), g.height_at(iv));
      if (d && (*d)[0] >= 0.0) g.set_radius(iu, iv, float((*d)[0]));
    }
  }
  return g;
}

AnalyticSurface AnalyticSurface::cylinder(double radius_mm, int n_angle, int n_height, GridMetadata meta) {
  RadialFunction f{[radius_mm](double, double) -> std::optional<std::array<double, 6>> {
    return std::array<double, 6>{radius_mm, 0, 0, 0, 0, 0};
  }};
  return AnalyticSurface(std::move(f), n_angle, n_height, std::move(meta));
}

AnalyticSurface AnalyticSurface::sphere(double radius_mm, int n_angle, int n_height, GridMetadata meta) {
  const double zc = meta.height_origin_mm + 0.5 * (n_height - 1) * meta.height_step_mm;
  RadialFunction f{[radius_mm, zc](double, double z) -> std::optional<std::array<double, 6>> {
    const double dz = z - zc;
    const double r2 = radius_mm * radius_mm - dz * dz;
    if (r2 <= 0.0) return std::nullopt;
    const double r = std::sqrt(r2);
    return std::array<double, 6>{r, 0, -dz / r, 0, 0, -radius_mm * radius_mm / (r2 * r)};
  }};
  return AnalyticSurface(std::move(f), n_angle, n_height, std::move(meta));
}

AnalyticSurface AnalyticSurface::bumpy(double base_mm, double amplitude_mm, double wavelength_mm,
                                       double ripple_mm, int lobes, int n_angle, int n_height,
                                       GridMetadata meta) {
  const double w = 2.0 * std::numbers::pi / wavelength_mm;
  const double k = lobes;
  RadialFunction f{[=](double theta, double z) -> std::optional<std::array<double, 6>> {
    const double s = std::sin(w * z), c = std::cos(w * z);
    const double sk = std::sin(k * theta), ck = std::cos(k * theta);
    return std::array<double, 6>{base_mm + amplitude_mm * s + ripple_mm * ck,
                                 -ripple_mm * k * sk,
                                 amplitude_mm * w * c,
                                 -ripple_mm * k * k * ck,
                                 0.0,
                                 -amplitude_mm * w * w * s};
  }};
  return AnalyticSurface(std::move(f), n_angle, n_height, std::move(meta));
}

}  // namespace scanmesh

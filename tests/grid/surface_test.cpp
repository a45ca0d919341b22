#include "scanmesh/grid/surface.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace scanmesh {
namespace {

GridMetadata layout(int n_height, double height_mm) {
  GridMetadata m;
  m.height_origin_mm = 0.0;
  m.height_step_mm = height_mm / (n_height - 1);
  return m;
}

struct Errors {
  double position = 0, normal_deg = 0, k1 = 0, k2 = 0;
};

// Largest differences between the interpolated grid and the exact surface over random interior points
// whose v lies in [v_lo, v_hi] (as fractions of the height range).
Errors compare(const AnalyticSurface& exact, double v_lo, double v_hi, int samples = 4000) {
  const ScanGrid grid = exact.sample();
  const GridSurface surf(grid);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> du(0.0, exact.period_u());
  std::uniform_real_distribution<double> dv(v_lo * exact.v_max(), v_hi * exact.v_max());
  Errors e;
  for (int i = 0; i < samples; ++i) {
    const double u = du(rng), v = dv(rng);
    const auto a = exact.evaluate(u, v);
    const auto b = surf.evaluate(u, v);
    EXPECT_TRUE(a.has_value() && b.has_value()) << u << ", " << v;
    if (!a || !b) continue;
    e.position = std::max(e.position, (a->position - b->position).norm());
    e.normal_deg = std::max(
        e.normal_deg, std::acos(std::clamp(a->normal.dot(b->normal), -1.0, 1.0)) * 180 / std::numbers::pi);
    e.k1 = std::max(e.k1, std::abs(a->k1 - b->k1));
    e.k2 = std::max(e.k2, std::abs(a->k2 - b->k2));
  }
  return e;
}

TEST(GridSurface, CylinderIsExact) {
  const auto cyl = AnalyticSurface::cylinder(80.0, 512, 512, layout(512, 255.5));
  const Errors e = compare(cyl, 0.0, 1.0);
  EXPECT_LT(e.position, 1e-9);
  EXPECT_LT(e.normal_deg, 1e-5);
  const ScanGrid g = cyl.sample();
  const GridSurface s(g);
  const auto p = s.evaluate(100.3, 200.7);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->k1, 1.0 / 80.0, 1e-9);
  EXPECT_NEAR(p->k2, 0.0, 1e-9);
  // First fundamental form of the cylinder: E = (r dtheta)^2, F = 0, G = dz^2.
  EXPECT_NEAR(p->E, std::pow(80.0 * 2 * std::numbers::pi / 512, 2), 1e-9);
  EXPECT_NEAR(p->F, 0.0, 1e-9);
  EXPECT_NEAR(p->G, 0.25, 1e-9);
  EXPECT_NEAR(p->normal.dot(Vec3(p->position.x(), p->position.y(), 0).normalized()), 1.0, 1e-12);
}

// The angle of a point inside a cell is taken from its column's table entry and a short rotation: it agrees
// with the angle's own cosine and sine to rounding, on the default 512 columns (the series), on 64 (whose
// step is past the series' range, so the library's) and across the seam, where u is given unwrapped.
TEST(GridSurface, AnglesInsideACellAreExactToRounding) {
  for (const int n : {512, 64}) {
    const auto cyl = AnalyticSurface::cylinder(80.0, n, 64, layout(64, 63.0));
    const ScanGrid g = cyl.sample();
    const GridSurface s(g);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> du(-1.0, n + 1.0), dv(1.0, 62.0);
    double worst = 0;
    for (int i = 0; i < 2000; ++i) {
      const double u = du(rng), v = dv(rng);
      const auto p = s.position(u, v);
      ASSERT_TRUE(p) << u << ", " << v;
      const double t = g.angle_at(u);
      worst = std::max(worst, (*p - Vec3(80.0 * std::cos(t), 80.0 * std::sin(t), g.height_at(v))).norm());
      const auto full = s.evaluate(u, v);
      ASSERT_TRUE(full);
      EXPECT_EQ(full->position, *p);
    }
    EXPECT_LT(worst, 1e-12 * 80.0) << n << " columns";
  }
}

// Documented accuracy at the default layout (512 x 512, 0.5 mm rows): sphere of radius 100 mm away from
// the poles and the bumpy surface of revolution.
TEST(GridSurface, SphereWithinDocumentedBounds) {
  const auto sph = AnalyticSurface::sphere(100.0, 512, 512, layout(512, 255.5));
  // Rows covering |z - zc| <= 70 mm.
  const double half = 70.0 / 255.5;
  const Errors e = compare(sph, 0.5 - half, 0.5 + half);
  EXPECT_LT(e.position, 2e-3);   // mm
  EXPECT_LT(e.normal_deg, 0.1);  // degrees
  EXPECT_LT(e.k1, 0.1 / 100.0);  // 10 % of 1/R
  EXPECT_LT(e.k2, 0.1 / 100.0);
}

TEST(GridSurface, BumpyWithinDocumentedBounds) {
  const auto bumpy = AnalyticSurface::bumpy(70.0, 6.0, 60.0, 4.0, 5, 512, 512, layout(512, 255.5));
  const Errors e = compare(bumpy, 0.02, 0.98);
  EXPECT_LT(e.position, 1e-3);
  EXPECT_LT(e.normal_deg, 0.05);
  // Its largest curvature is about 0.066 / mm (the vertical waves); curvature is good to 8 % of that.
  EXPECT_LT(e.k1, 5e-3);
  EXPECT_LT(e.k2, 5e-3);
}

// Halving the sample spacing must shrink the errors at the documented orders: position h^3, normal h^2,
// curvature h (ratios allow for noise: 8x -> > 5, 4x -> > 3, 2x -> > 1.6).
TEST(GridSurface, ConvergesAtDocumentedOrders) {
  auto make = [](int n) { return AnalyticSurface::bumpy(70.0, 6.0, 60.0, 4.0, 5, n, n, layout(n, 255.5)); };
  const Errors coarse = compare(make(128), 0.05, 0.95);
  const Errors fine = compare(make(256), 0.05, 0.95);
  EXPECT_GT(coarse.position / fine.position, 5.0);
  EXPECT_GT(coarse.normal_deg / fine.normal_deg, 3.0);
  EXPECT_GT(coarse.k1 / fine.k1, 1.6);
}

TEST(GridSurface, InterpolatesSamplesExactly) {
  const auto bumpy = AnalyticSurface::bumpy(70.0, 6.0, 60.0, 4.0, 5, 64, 64, layout(64, 100.0));
  const ScanGrid g = bumpy.sample();
  const GridSurface s(g);
  for (int iu = 0; iu < 64; iu += 7) {
    for (int iv = 0; iv < 64; iv += 9) {
      EXPECT_NEAR(*s.radius(iu, iv), g.radius(iu, iv), 1e-5);
    }
  }
}

TEST(GridSurface, PeriodicAndC1AcrossTheSeam) {
  const auto bumpy = AnalyticSurface::bumpy(70.0, 6.0, 60.0, 4.0, 3, 128, 64, layout(64, 100.0));
  const ScanGrid g = bumpy.sample();
  const GridSurface s(g);
  for (double v : {3.3, 30.0, 60.9}) {
    const auto a = s.evaluate(-0.25, v), b = s.evaluate(127.75, v);
    ASSERT_TRUE(a && b);
    EXPECT_NEAR((a->position - b->position).norm(), 0.0, 1e-9);
    const auto left = s.evaluate(-1e-7, v), right = s.evaluate(1e-7, v);
    ASSERT_TRUE(left && right);
    EXPECT_NEAR((left->du - right->du).norm(), 0.0, 1e-4);
    EXPECT_NEAR((left->dv - right->dv).norm(), 0.0, 1e-4);
  }
  // The same on an interior cell boundary, for comparison: C1 there too.
  const auto l = s.evaluate(40.0 - 1e-7, 20.5), r = s.evaluate(40.0 + 1e-7, 20.5);
  EXPECT_NEAR((l->du - r->du).norm(), 0.0, 1e-4);
}

TEST(GridSurface, SaysSoInVoidAndOutsideTheHeightRange) {
  const auto cyl = AnalyticSurface::cylinder(50.0, 32, 32, layout(32, 31.0));
  ScanGrid g = cyl.sample();
  g.set_void(10, 10);
  const GridSurface s(g);
  EXPECT_FALSE(s.evaluate(10.5, 10.5));  // the void sample is a corner of this cell
  EXPECT_FALSE(s.evaluate(9.5, 9.5));
  EXPECT_TRUE(s.evaluate(11.5, 11.5));  // stencil touches the void; extrapolated, still answered
  EXPECT_NEAR(*s.radius(11.5, 11.5), 50.0, 1e-9);
  EXPECT_FALSE(s.evaluate(3.0, -0.01));
  EXPECT_FALSE(s.evaluate(3.0, 31.01));
  EXPECT_TRUE(s.evaluate(3.0, 31.0));  // the top row itself is inside
  EXPECT_FALSE(s.evaluate(NAN, 3.0));
}

TEST(AnalyticSurface, SphereCurvatureAndNormal) {
  const auto sph = AnalyticSurface::sphere(100.0, 512, 512, layout(512, 255.5));
  const double v_centre = 255.5;
  const auto p = sph.evaluate(17.0, v_centre + 40.0);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->k1, 0.01, 1e-12);
  EXPECT_NEAR(p->k2, 0.01, 1e-12);
  const Vec3 centre(0, 0, 0.5 * 255.5);
  EXPECT_NEAR(((p->position - centre).normalized() - p->normal).norm(), 0.0, 1e-12);
  EXPECT_NEAR((p->position - centre).norm(), 100.0, 1e-9);
}

}  // namespace
}  // namespace scanmesh

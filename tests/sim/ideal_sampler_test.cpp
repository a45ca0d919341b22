// The ideal sampler against shapes whose cylindrical scan is known exactly.
#include "scanmesh/sim/ideal_sampler.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <numbers>
#include <string>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// "YYYY-MM-DDTHH:MM:SSZ"
bool is_iso8601_utc(const std::string& s) {
  const std::string shape = "dddd-dd-ddTdd:dd:ddZ";
  if (s.size() != shape.size()) return false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (shape[i] == 'd' ? !std::isdigit(static_cast<unsigned char>(s[i])) : s[i] != shape[i]) return false;
  }
  return true;
}

TEST(IdealScan, CylinderHasItsRadiusEverywhereInItsHeightRangeAndVoidOutside) {
  IdealScanOptions o;
  o.height_origin_mm = -20.0;  // rows from z = -20 to 235.5
  const ScanGrid g = ideal_scan(make_figure("calibration-cylinder"), o);
  int checked = 0;
  for (int v = 0; v < g.n_height(); ++v) {
    const double z = g.height_at(v);
    for (int u = 0; u < g.n_angle(); ++u) {
      if (z > 0.25 && z < 199.75) {
        ASSERT_TRUE(g.valid(u, v)) << u << " " << v;
        ASSERT_NEAR(g.radius(u, v), 60.0, 0.01) << u << " " << v;
        ASSERT_EQ(g.texture(u, v), (Rgb8{150, 150, 150}));
        ++checked;
      } else if (z < -0.25 || z > 200.25) {
        ASSERT_FALSE(g.valid(u, v)) << u << " " << v;
        ASSERT_TRUE(std::isnan(g.radius(u, v)));
        ASSERT_EQ(g.texture(u, v), (Rgb8{0, 0, 0}));
      }
    }
  }
  EXPECT_EQ(checked, 399 * 512);
}

TEST(IdealScan, SphereRadiusFollowsTheCircleOfItsSection) {
  const double R = 50.0, c = 120.0;
  const ScanGrid g = ideal_scan(make_figure("calibration-sphere"));
  for (int v = 0; v < g.n_height(); ++v) {
    const double dz = g.height_at(v) - c;
    for (int u = 0; u < g.n_angle(); ++u) {
      if (std::abs(dz) < R - 3.0) {
        ASSERT_TRUE(g.valid(u, v));
        ASSERT_NEAR(g.radius(u, v), std::sqrt(R * R - dz * dz), 0.05) << u << " " << v;
      } else if (std::abs(dz) > R + 0.25) {
        ASSERT_FALSE(g.valid(u, v));
      }
    }
  }
}

// r(theta) of a sphere section of radius rho whose centre is at distance d on the x axis: the outer root of
// r^2 - 2 r d cos(theta) + d^2 - rho^2 = 0.
double off_axis_radius(double theta, double d, double rho) {
  return d * std::cos(theta) + std::sqrt(rho * rho - d * d * std::sin(theta) * std::sin(theta));
}

TEST(IdealScan, OffsetSphereGivesTheAnalyticRadiusOfAnOffAxisCircle) {
  const double R = 50.0, c = 120.0, d = 20.0;
  FigureMesh sphere = make_figure("calibration-sphere");
  place(sphere, {1.0, Vec3(d, 0, 0)});
  for (double origin : {0.0, kPi / 2}) {
    IdealScanOptions o;
    o.angle_origin_rad = origin;
    const ScanGrid g = ideal_scan(sphere, o);
    int near_axis_void = 0;
    for (int v = 0; v < g.n_height(); ++v) {
      const double dz = g.height_at(v) - c;
      if (std::abs(dz) >= R - 0.5) continue;
      const double rho = std::sqrt(R * R - dz * dz);
      for (int u = 0; u < g.n_angle(); ++u) {
        const double theta = g.angle_at(u);
        if (rho > d + 2.0) {  // the section contains the axis: every ray hits
          ASSERT_TRUE(g.valid(u, v));
          ASSERT_NEAR(g.radius(u, v), off_axis_radius(theta, d, rho), 0.05) << u << " " << v;
        } else if (rho < d - 2.0 && std::cos(theta) < 0) {  // the section is on the other side of the axis
          ASSERT_FALSE(g.valid(u, v));
          ++near_axis_void;
        }
      }
    }
    EXPECT_GT(near_axis_void, 1000);
  }
}

TEST(IdealScan, FillsTheMetadata) {
  IdealScanOptions o;
  o.n_angle = 360;
  o.n_height = 100;
  o.angle_origin_rad = 0.25;
  o.height_origin_mm = 50;
  o.height_step_mm = 2;
  o.device_id = "sim:test";
  const ScanGrid g = ideal_scan(make_figure("calibration-sphere"), o);
  EXPECT_EQ(g.n_angle(), 360);
  EXPECT_EQ(g.n_height(), 100);
  const GridMetadata& m = g.metadata();
  EXPECT_DOUBLE_EQ(m.angle_origin_rad, 0.25);
  EXPECT_DOUBLE_EQ(m.angle_step_rad, 2 * kPi / 360);
  EXPECT_DOUBLE_EQ(m.height_origin_mm, 50);
  EXPECT_DOUBLE_EQ(m.height_step_mm, 2);
  EXPECT_EQ(m.units, "mm");
  EXPECT_EQ(m.device_id, "sim:test");
  EXPECT_TRUE(is_iso8601_utc(m.capture_time)) << m.capture_time;
  EXPECT_NE(m.notes.find("calibration-sphere"), std::string::npos) << m.notes;
}

TEST(IdealScan, IsBitIdenticalAcrossRuns) {
  const FigureMesh head = make_figure("head");
  const ScanGrid a = ideal_scan(head), b = ideal_scan(head);
  ASSERT_EQ(a.radii().size(), b.radii().size());
  EXPECT_EQ(std::memcmp(a.radii().data(), b.radii().data(), a.radii().size_bytes()), 0);
  EXPECT_TRUE(std::equal(a.mask().begin(), a.mask().end(), b.mask().begin()));
  EXPECT_TRUE(std::equal(a.texels().begin(), a.texels().end(), b.texels().begin()));
}

// Speed is measured in bench/sim_bench.cpp, not here.
TEST(IdealScan, ScansTheWholeHeadAt512By512) {
  const ScanGrid g = ideal_scan(make_figure("head"));
  // The head covers z 0..250 of the 0..255.5 mm rows; all of it is seen.
  EXPECT_GT(g.valid_share(), 0.95);
  EXPECT_LT(g.valid_share(), 0.99);
}

TEST(IdealScan, RejectsBadOptionsAndFiguresBeyondTheStartRadius) {
  const FigureMesh sphere = make_figure("calibration-sphere");
  const auto with = [](auto change) {
    IdealScanOptions o;
    change(o);
    return o;
  };
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.n_angle = 2; })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.n_angle = 16385; })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.n_height = 1; })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.height_step_mm = 0; })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.height_step_mm = -0.5; })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.height_origin_mm = std::nan(""); })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.max_radius_mm = 0; })), ArgumentError);
  EXPECT_THROW(ideal_scan(sphere, with([](auto& o) { o.max_radius_mm = 40; })), ArgumentError);
  FigureMesh far = sphere;
  place(far, {1.0, Vec3(380, 0, 0)});
  EXPECT_THROW(ideal_scan(far), ArgumentError);
  FigureMesh broken = sphere;
  broken.triangles.push_back({0, 1, 999999});
  EXPECT_THROW(ideal_scan(broken), ArgumentError);
}

TEST(IdealScan, TexturedFigureGivesTheTexelAtTheHit) {
  // One big quad facing the ray at theta = 0 (x = 30), textured left half red, right half blue.
  FigureMesh quad;
  quad.vertices = {{30, -40, 0}, {30, 40, 0}, {30, 40, 100}, {30, -40, 100}};
  quad.triangles = {{0, 1, 2}, {0, 2, 3}};
  quad.texture = Image(2, 1);
  quad.texture.at(0, 0) = {255, 0, 0};
  quad.texture.at(1, 0) = {0, 0, 255};
  quad.corner_uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 0}, {1, 1}, {0, 1}};
  IdealScanOptions o;
  o.n_angle = 64;
  o.n_height = 10;
  o.height_origin_mm = 5;
  o.height_step_mm = 10;
  const ScanGrid g = ideal_scan(quad, o);
  // Column 3 is at theta = 16.9 degrees: y > 0, the right half (u > 0.5) of the texture.
  EXPECT_NEAR(g.radius(0, 5), 30.0, 1e-4);
  EXPECT_EQ(g.texture(3, 5), (Rgb8{0, 0, 255}));
  EXPECT_EQ(g.texture(-3, 5), (Rgb8{255, 0, 0}));
  EXPECT_NEAR(g.radius(3, 5), 30.0 / std::cos(3 * 2 * kPi / 64), 1e-3);
  EXPECT_FALSE(g.valid(32, 5));  // behind the axis there is nothing
}

}  // namespace
}  // namespace scanmesh::sim

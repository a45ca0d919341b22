#include "scanmesh/grid/scan_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "scanmesh/base/error.hpp"

namespace scanmesh {
namespace {

TEST(ScanGrid, StartsVoidWithDefaultAngleStep) {
  ScanGrid g(512, 256);
  EXPECT_EQ(g.cell_count(), 512u * 256u);
  EXPECT_DOUBLE_EQ(g.metadata().angle_step_rad, 2 * std::numbers::pi / 512);
  EXPECT_FALSE(g.valid(0, 0));
  EXPECT_TRUE(std::isnan(g.radius(3, 4)));
  EXPECT_EQ(g.valid_share(), 0.0);
  EXPECT_TRUE(std::isnan(g.radius_range().first));
}

TEST(ScanGrid, RejectsBadLayout) {
  EXPECT_THROW(ScanGrid(2, 10), ArgumentError);
  EXPECT_THROW(ScanGrid(10, 1), ArgumentError);
  EXPECT_THROW(ScanGrid(ScanGrid::kMaxSize + 1, 10), ArgumentError);
  GridMetadata m;
  m.height_step_mm = 0.0;
  EXPECT_THROW(ScanGrid(10, 10, m), ArgumentError);
  m.height_step_mm = -1.0;
  EXPECT_THROW(ScanGrid(10, 10, m), ArgumentError);
}

TEST(ScanGrid, AngleIndexWraps) {
  ScanGrid g(8, 4);
  g.set_radius(-1, 2, 5.0f);
  EXPECT_TRUE(g.valid(7, 2));
  EXPECT_EQ(g.radius(15, 2), 5.0f);
  EXPECT_EQ(g.index(8, 0), g.index(0, 0));
  EXPECT_DOUBLE_EQ(g.u_at(-g.metadata().angle_step_rad), 7.0);
  EXPECT_DOUBLE_EQ(g.u_at(2 * std::numbers::pi), 0.0);
}

TEST(ScanGrid, RejectsBadRadius) {
  ScanGrid g(8, 4);
  EXPECT_THROW(g.set_radius(0, 0, -1.0f), ArgumentError);
  EXPECT_THROW(g.set_radius(0, 0, std::nanf("")), ArgumentError);
  EXPECT_THROW(g.set_radius(0, 0, INFINITY), ArgumentError);
  EXPECT_FALSE(g.valid(0, 0));
}

TEST(ScanGrid, PointAndCylindricalAreInverse) {
  GridMetadata m;
  m.angle_origin_rad = 0.3;
  m.height_origin_mm = -20.0;
  m.height_step_mm = 0.25;
  ScanGrid g(512, 512, m);
  for (double u : {0.0, 10.5, 255.0, 511.9}) {
    for (double v : {0.0, 100.25, 511.0}) {
      const Vec3 p = g.point(u, v, 73.5);
      EXPECT_NEAR(p.z(), -20.0 + 0.25 * v, 1e-12);
      const Vec3 c = g.cylindrical_of(p);
      EXPECT_NEAR(c.x(), u, 1e-9);
      EXPECT_NEAR(c.y(), v, 1e-9);
      EXPECT_NEAR(c.z(), 73.5, 1e-9);
    }
  }
  // theta = 0 lies on +x, theta = pi/2 on +y (counter-clockwise seen from above).
  GridMetadata m0;
  ScanGrid g0(4, 2, m0);
  EXPECT_NEAR(g0.point(1, 0, 2.0).y(), 2.0, 1e-12);
  EXPECT_NEAR(g0.point(0, 0, 2.0).x(), 2.0, 1e-12);
}

TEST(ScanGrid, ShareAndRange) {
  ScanGrid g(4, 2);
  g.set_radius(0, 0, 10.0f);
  g.set_radius(1, 1, 30.0f);
  EXPECT_DOUBLE_EQ(g.valid_share(), 2.0 / 8.0);
  EXPECT_EQ(g.radius_range(), std::make_pair(10.0f, 30.0f));
  g.set_void(0, 0);
  EXPECT_EQ(g.radius_range(), std::make_pair(30.0f, 30.0f));
}

}  // namespace
}  // namespace scanmesh

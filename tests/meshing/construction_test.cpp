#include "scanmesh/meshing/construction.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace scanmesh::meshing {
namespace {

GridMetadata rows(double step_mm) {
  GridMetadata m;
  m.height_step_mm = step_mm;
  return m;
}

SurfaceNode node(const Surface& s, double u, double v) { return {Vec2(u, v), *s.position(u, v)}; }

TEST(Rotative, ApexOnACylinderIsOnTheSurfaceAndEquilateral) {
  const auto cyl = AnalyticSurface::cylinder(100.0, 512, 512, rows(0.5));
  // A vertical edge going up: its left, seen from outside, is towards smaller u.
  const SurfaceNode a = node(cyl, 0.0, 100.0), b = node(cyl, 0.0, 110.0);
  const auto r = rotative_apex(cyl, a, b, 5.0);
  ASSERT_TRUE(r);
  EXPECT_NEAR(*cyl.radial_offset(r->node.xyz), 0.0, 1e-9);
  EXPECT_NEAR((r->node.xyz - a.xyz).norm(), 5.0, 1e-3);
  EXPECT_NEAR((r->node.xyz - b.xyz).norm(), 5.0, 1e-3);
  EXPECT_LT(r->node.uv.x(), 0.0);  // unwrapped next to the edge, on its left
  EXPECT_NEAR(r->node.uv.y(), 105.0, 1e-6);
  EXPECT_EQ(r->shortenings, 0);
  // Walking the edge the other way builds on the other side.
  const auto back = rotative_apex(cyl, b, a, 5.0);
  ASSERT_TRUE(back);
  EXPECT_GT(back->node.uv.x(), 0.0);
}

TEST(Rotative, ApexOnASphereStaysEquilateralIn3D) {
  const auto sph = AnalyticSurface::sphere(80.0, 512, 512, rows(0.5));
  const SurfaceNode a = node(sph, 40.0, 240.0), b = node(sph, 46.0, 250.0);
  const double base = (b.xyz - a.xyz).norm();
  RotativeOptions loose;
  loose.centre_tolerance_mm = 0.5;
  const auto r = rotative_apex(sph, a, b, base, loose);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->shortenings, 0);
  EXPECT_NEAR(*sph.radial_offset(r->node.xyz), 0.0, 1e-9);
  EXPECT_NEAR((r->node.xyz - a.xyz).norm() / base, 1.0, 0.01);
  EXPECT_NEAR((r->node.xyz - b.xyz).norm() / base, 1.0, 0.01);
  // The new edges' centres sag below the sphere by about side^2 / (8 R).
  EXPECT_NEAR(r->centre_distance_mm, base * base / (8 * 80.0), 0.02);
}

TEST(Rotative, ShortensTheSideWhereTheSurfaceBendsAway) {
  // Ridges 4 mm high every 12 mm: a 10 mm triangle's new edges cut through ridges and valleys. Over edges at
  // every phase of the ridges, each result meets the tolerance, and several needed shorter sides to do so.
  const auto ribs = AnalyticSurface::bumpy(80.0, 4.0, 12.0, 0.0, 0, 512, 512, rows(0.5));
  RotativeOptions opt;
  opt.centre_tolerance_mm = 0.2;
  int shortened = 0, built = 0;
  for (double v = 190; v < 214; v += 2) {
    const SurfaceNode a = node(ribs, 100.0, v), b = node(ribs, 112.0, v);
    const auto r = rotative_apex(ribs, a, b, 10.0, opt);
    if (!r) continue;
    ++built;
    EXPECT_LE(r->centre_distance_mm, 0.2) << v;
    EXPECT_NEAR(*ribs.radial_offset(r->node.xyz), 0.0, 1e-6) << v;
    EXPECT_GE(r->side_mm, 0.3 * 10.0);
    if (r->shortenings > 0) {
      ++shortened;
      EXPECT_LT(r->side_mm, 10.0);
    }
  }
  // Where no side down to 30 % meets the tolerance there is no R; the mesher then takes the CDT's S.
  EXPECT_GE(built, 6);
  EXPECT_GE(shortened, 3);
}

TEST(Rotative, NoApexBeyondTheGrid) {
  const auto cyl = AnalyticSurface::cylinder(100.0, 512, 512, rows(0.5));
  // A horizontal edge on the top row walked so that its left side is above the grid.
  const SurfaceNode a = node(cyl, 10.0, 511.0), b = node(cyl, 20.0, 511.0);
  EXPECT_FALSE(rotative_apex(cyl, a, b, 8.0));
  EXPECT_TRUE(rotative_apex(cyl, b, a, 8.0));   // its other side lies inside
  EXPECT_FALSE(rotative_apex(cyl, a, b, 1.0));  // too short a side for the base
}

}  // namespace
}  // namespace scanmesh::meshing

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "meshing/test_meshes.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/scan_grid.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/quality.hpp"

namespace scanmesh::meshing {
namespace {

/// The sagitta of the band's chords: the largest radial gap between a chord and its arc.
double band_sagitta() {
  return testing::CylinderBand::kRadius * (1.0 - std::cos(std::numbers::pi / testing::CylinderBand::kRing));
}

AnalyticSurface band_cylinder() {
  GridMetadata meta;
  meta.height_step_mm = 2.0;
  return AnalyticSurface::cylinder(testing::CylinderBand::kRadius, 64, 64, meta);
}

TEST(ApproximationError, ChordsOfACylinderDeviateByTheirSagitta) {
  const auto band = testing::cylinder_band();
  const auto cyl = band_cylinder();
  const auto e = approximation_error(band.mesh, cyl, -1, 1.0);
  EXPECT_NEAR(e.mesh_to_surface_max_mm, band_sagitta(), 0.01 * band_sagitta());
  EXPECT_NEAR(e.surface_to_mesh_max_mm, band_sagitta(), 0.01 * band_sagitta());
  EXPECT_NEAR(e.hausdorff_mm, band_sagitta(), 0.01 * band_sagitta());
  EXPECT_GT(e.mesh_to_surface_rms_mm, 0.0);
  EXPECT_LT(e.mesh_to_surface_rms_mm, e.mesh_to_surface_max_mm);
  EXPECT_GT(e.surface_to_mesh_rms_mm, 0.0);
  EXPECT_LT(e.surface_to_mesh_rms_mm, e.surface_to_mesh_max_mm);
  EXPECT_GT(e.samples, 32U * 10);
  EXPECT_EQ(e.spacing_mm, 1.0);
  // Each region holds a row of chords, so each deviates by the sagitta too.
  const auto report = approximation_error_by_region(band.mesh, cyl, 1.0);
  ASSERT_EQ(report.regions.size(), 2U);
  for (const auto& [region, r] : report.regions) {
    EXPECT_NEAR(r.hausdorff_mm, band_sagitta(), 0.01 * band_sagitta()) << region;
  }
  EXPECT_EQ(report.total.hausdorff_mm, e.hausdorff_mm);
  EXPECT_EQ(report.total.samples, e.samples);
  EXPECT_EQ(report.regions.at(0).samples + report.regions.at(1).samples, e.samples);
}

TEST(ApproximationError, ARegionAloneAndAnEmptySelection) {
  const auto band = testing::cylinder_band();
  const auto cyl = band_cylinder();
  const auto one = approximation_error(band.mesh, cyl, 1, 1.0);
  EXPECT_NEAR(one.hausdorff_mm, band_sagitta(), 0.01 * band_sagitta());
  const auto none = approximation_error(band.mesh, cyl, 7, 1.0);
  EXPECT_EQ(none.samples, 0U);
  EXPECT_EQ(none.hausdorff_mm, 0.0);
  EXPECT_EQ(none.mesh_to_surface_rms_mm, 0.0);
}

// A scan with an occluded step: radius 40 mm on columns [0, 32), 25 mm on [32, 64), so the surface has a
// 15 mm wall between columns 31 and 32 (and another across the seam). A triangle bridging the first wall
// from its rim to its foot hangs in front of the wall: the radial ray from a point of it meets the lower
// side far off, while the wall itself is close.
TEST(ApproximationError, ATriangleOverAnOccludedStepIsMeasuredToTheWallNotAlongTheRay) {
  GridMetadata meta;
  meta.height_step_mm = 1.0;
  ScanGrid grid(64, 32, meta);
  for (int iv = 0; iv < 32; ++iv) {
    for (int iu = 0; iu < 64; ++iu) grid.set_radius(iu, iv, iu < 32 ? 40.0F : 25.0F);
  }
  const GridSurface surface(grid);
  TriangleMesh mesh;
  mesh.n_angle = 64;
  mesh.n_height = 32;
  for (const Vec2& uv : {Vec2(28, 10), Vec2(36, 10), Vec2(32, 20)}) {
    mesh.uv.push_back(uv);
    mesh.xyz.push_back(*surface.position(uv.x(), uv.y()));
    mesh.node_size_mm.push_back(5.0);
    mesh.node_origin.push_back({NodeOrigin::Kind::interior, 0});
  }
  mesh.triangles = {{0, 1, 2}};
  mesh.triangle_region = {0};

  // The truth, from the surface sampled 8 times finer than its cells around the triangle, at the points
  // of a barycentric grid over it.
  const auto truth = [&](const Vec3& p) {
    double best = HUGE_VAL;
    for (double u = 24; u <= 40; u += 1.0 / 8) {
      for (double v = 0; v <= 31; v += 1.0 / 8) best = std::min(best, (p - *surface.position(u, v)).norm());
    }
    return best;
  };
  double true_max = 0, ray_max = 0;
  constexpr int kSteps = 10;
  for (int i = 0; i <= kSteps; ++i) {
    for (int j = 0; i + j <= kSteps; ++j) {
      const double a = double(i) / kSteps, b = double(j) / kSteps;
      const Vec3 p = (1 - a - b) * mesh.xyz[0] + a * mesh.xyz[1] + b * mesh.xyz[2];
      true_max = std::max(true_max, truth(p));
      ray_max = std::max(ray_max, *distance_to_surface(surface, p));
    }
  }
  const auto e = approximation_error(mesh, surface, -1, 0.25);
  // The radial ray and the search from it overstate the distance by more than half here ...
  EXPECT_GT(ray_max, 1.5 * true_max) << true_max;
  // ... while the measure is within a tenth of the truth, and never below it.
  EXPECT_GE(e.mesh_to_surface_max_mm, true_max - 0.05);
  EXPECT_LE(e.mesh_to_surface_max_mm, 1.1 * true_max) << true_max;
}

TEST(ApproximationError, TheCapWidensTheSpacing) {
  const auto band = testing::cylinder_band();
  const auto e = approximation_error(band.mesh, band_cylinder(), -1, 1e-4);
  EXPECT_LE(e.samples, kMaxApproximationSamples);
  EXPECT_GT(e.spacing_mm, 1e-4);
  EXPECT_NEAR(e.hausdorff_mm, band_sagitta(), 0.01 * band_sagitta());
}

// A spacing asked for far below what the cap allows (a quarter of a 1e-300 mm edge) starts from the cap's
// own spacing over the mesh's area, rather than widening step by step from 1e-300 mm and never getting
// there, and measures what the capped spacing measures.
TEST(ApproximationError, AVanishingSpacingStartsAtTheCap) {
  const auto band = testing::cylinder_band();
  const auto capped = approximation_error(band.mesh, band_cylinder(), -1, 1e-4);
  const auto e = approximation_error(band.mesh, band_cylinder(), -1, 1e-300);
  EXPECT_LE(e.samples, kMaxApproximationSamples);
  EXPECT_GT(e.spacing_mm, 1e-4);
  EXPECT_NEAR(e.hausdorff_mm, capped.hausdorff_mm, 0.01 * band_sagitta());
  const std::vector<double> worst = triangle_errors(band.mesh, band_cylinder(), -1, 1e-300);
  ASSERT_EQ(worst.size(), band.mesh.triangles.size());
  EXPECT_NEAR(*std::max_element(worst.begin(), worst.end()), band_sagitta(), 0.01 * band_sagitta());
}

TEST(ApproximationError, TheSpacingWidensNoFurtherThanHalfTheLongestEdge) {
  // A ring mesh of more triangles than the cap holds at their fewest samples (14 each): 2 x 400 x 180.
  constexpr int kAround = 400, kRows = 180;
  GridMetadata meta;
  meta.height_step_mm = 2.0;
  const auto cyl = AnalyticSurface::cylinder(100.0, kAround, kRows + 1, meta);
  TriangleMesh m;
  m.n_angle = kAround;
  m.n_height = kRows + 1;
  for (int v = 0; v <= kRows; ++v) {
    for (int u = 0; u < kAround; ++u) {
      m.uv.emplace_back(u, v);
      m.xyz.push_back(*cyl.position(u, v));
      m.node_size_mm.push_back(2.0);
      m.node_origin.push_back(NodeOrigin{});
    }
  }
  for (int v = 0; v < kRows; ++v) {
    for (int u = 0; u < kAround; ++u) {
      const int a = v * kAround + u, b = v * kAround + (u + 1) % kAround;
      m.triangles.push_back({a, b, a + kAround});
      m.triangles.push_back({b, b + kAround, a + kAround});
      m.triangle_region.push_back(0);
      m.triangle_region.push_back(0);
    }
  }
  m.rebuild_edges();
  ASSERT_GT(14 * m.triangle_count(), kMaxApproximationSamples);
  double longest = 0;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k)
      longest = std::max(
          longest,
          (m.xyz[std::size_t(t[std::size_t(k)])] - m.xyz[std::size_t(t[std::size_t((k + 1) % 3)])]).norm());
  }
  const auto e = approximation_error(m, cyl, -1, 0.1);
  EXPECT_NEAR(e.spacing_mm, 0.5 * longest, 1e-9);  // not the thousands of mm it once reported
  EXPECT_EQ(e.samples, 14 * m.triangle_count());
  // The chords' sagitta at 400 around a 100 mm radius.
  EXPECT_NEAR(e.hausdorff_mm, 100.0 * (1 - std::cos(std::numbers::pi / kAround)), 1e-3);
}

TEST(ApproximationError, RejectsABadSpacing) {
  const auto band = testing::cylinder_band();
  EXPECT_THROW(approximation_error(band.mesh, band_cylinder(), -1, 0.0), ArgumentError);
  EXPECT_THROW(approximation_error_by_region(band.mesh, band_cylinder(), -2.0), ArgumentError);
}

/// The plane x = -d seen from the axis, over theta around pi: r = -d / cos(theta).
AnalyticSurface plane_surface(double d) {
  GridMetadata meta;
  meta.angle_step_rad = 2 * std::numbers::pi / 64;
  meta.height_step_mm = 1.0;
  RadialFunction f;
  f.eval = [d](double theta, double) -> std::optional<std::array<double, 6>> {
    const double c = std::cos(theta), s = std::sin(theta);
    if (c > -0.2) return std::nullopt;
    return std::array<double, 6>{-d / c, -d * s / (c * c), 0.0, -d * (1 + s * s) / (c * c * c), 0.0, 0.0};
  };
  return AnalyticSurface(f, 64, 64, meta);
}

TEST(ApproximationError, AMeshOnAPlaneHasNoError) {
  const auto plane = plane_surface(80.0);
  TriangleMesh m;
  m.n_angle = 64;
  m.n_height = 64;
  m.uv = {Vec2(27, 10), Vec2(37, 10), Vec2(37, 40), Vec2(27, 40)};
  for (const Vec2& uv : m.uv) m.xyz.push_back(*plane.position(uv.x(), uv.y()));
  m.node_size_mm.assign(4, 10.0);
  m.node_origin.assign(4, NodeOrigin{});
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.triangle_region = {0, 0};
  m.rebuild_edges();
  for (const Vec3& p : m.xyz) EXPECT_NEAR(p.x(), -80.0, 1e-9);
  const auto e = approximation_error(m, plane, -1, 0.5);
  EXPECT_GT(e.samples, 1000U);
  // Zero up to the closest-point search's convergence: it stops once its next step would move the point by
  // less than a micrometre, and keeps the distance it has.
  EXPECT_LT(e.mesh_to_surface_max_mm, 1e-3);
  EXPECT_LT(e.surface_to_mesh_max_mm, 1e-6);
  EXPECT_LT(e.hausdorff_mm, 1e-3);
}

TEST(ApproximationError, AMeshOffAPlaneIsMeasuredAlongTheNormalNotTheRay) {
  // The mesh 1 mm outside the plane x = -80: the true distance is 1 mm everywhere, while the radial
  // distance grows to 1 / cos(theta - pi) = 1.2 mm at the sides; a steep flank is the same case.
  const auto plane = plane_surface(80.0);
  TriangleMesh m;
  m.n_angle = 64;
  m.n_height = 64;
  m.uv = {Vec2(26, 10), Vec2(38, 10), Vec2(38, 40), Vec2(26, 40)};
  for (const Vec2& uv : m.uv) m.xyz.push_back(*plane.position(uv.x(), uv.y()) - Vec3(1, 0, 0));
  m.node_size_mm.assign(4, 10.0);
  m.node_origin.assign(4, NodeOrigin{});
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.triangle_region = {0, 0};
  m.rebuild_edges();
  const auto e = approximation_error(m, plane, -1, 1.0);
  EXPECT_NEAR(e.mesh_to_surface_max_mm, 1.0, 1e-6);
  EXPECT_NEAR(e.mesh_to_surface_rms_mm, 1.0, 1e-6);
  EXPECT_NEAR(e.surface_to_mesh_max_mm, 1.0, 1e-6);
  EXPECT_NEAR(e.hausdorff_mm, 1.0, 1e-6);
}

/// The band's two ring segments as a map: segment 0 sketched along the bottom ring's arc from node 0 to
/// node 8 (v = 10), segment 1 the rest of the ring.
RegionMap band_map() {
  RegionMap map;
  map.n_angle = 64;
  map.n_height = 64;
  map.segments.resize(2);
  map.segments[0].lines = {3};
  map.segments[0].points = {Vec2(0, 10), Vec2(8, 10), Vec2(32, 10)};
  map.segments[1].points = {Vec2(32, 10), Vec2(64, 10)};
  return map;
}

TEST(LineConformance, AChordChainOnAnArcDeviatesByTheSagitta) {
  const auto band = testing::cylinder_band();
  const double c = line_conformance_mm(band.mesh, band_map(), band_cylinder(), 0.5);
  EXPECT_NEAR(c, band_sagitta(), 0.01 * band_sagitta());
  // Segment 0 borders no region 5 (its sides are -1 in this hand-built map).
  EXPECT_EQ(line_conformance_mm(band.mesh, band_map(), band_cylinder(), 0.5, 5), 0.0);
}

TEST(LineConformance, ACurveSketchedOffTheChainCountsItsOffset) {
  const auto band = testing::cylinder_band();
  RegionMap map = band_map();
  // Two rows (4 mm) higher: the chain's ends are 4 mm from the curve, its chord midpoints farther.
  for (Vec2& p : map.segments[0].points) p.y() += 2;
  const double c = line_conformance_mm(band.mesh, map, band_cylinder(), 0.5);
  EXPECT_NEAR(c, std::hypot(4.0, band_sagitta()), 0.01 * band_sagitta());
}

TEST(LineConformance, SegmentsWithoutALineOrAChainAreLeftOut) {
  auto band = testing::cylinder_band();
  band.mesh.segment_line = {-1, -1};
  EXPECT_EQ(line_conformance_mm(band.mesh, band_map(), band_cylinder(), 0.5), 0.0);
  band.mesh.segment_nodes = {{}, {}};
  band.mesh.segment_line = {3, -1};
  EXPECT_EQ(line_conformance_mm(band.mesh, band_map(), band_cylinder(), 0.5), 0.0);
}

TEST(LineConformance, RejectsAMapThatDoesNotFitTheMesh) {
  const auto band = testing::cylinder_band();
  RegionMap map = band_map();
  map.segments.resize(3);
  EXPECT_THROW(line_conformance_mm(band.mesh, map, band_cylinder(), 0.5), ArgumentError);
  EXPECT_THROW(line_conformance_mm(band.mesh, band_map(), band_cylinder(), 0.0), ArgumentError);
}

}  // namespace
}  // namespace scanmesh::meshing

#include "scanmesh/meshing/quality.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "meshing/test_meshes.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {
namespace {

const double kRightIsoscelesGamma = 2 * (std::numbers::sqrt2 - 1);

TEST(QualityTriangle, EquilateralHasGammaOne) {
  EXPECT_NEAR(triangle_gamma(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, std::sqrt(3.0) / 2, 0)), 1.0, 1e-12);
  // Tilted in 3D and far from the origin: the measure is 3D, not the projection.
  const Vec3 o(250, -80, 40);
  EXPECT_NEAR(triangle_gamma(o + Vec3(7, 0, 0), o + Vec3(0, 7, 0), o + Vec3(0, 0, 7)), 1.0, 1e-12);
}

TEST(QualityTriangle, RightIsoscelesHasGammaTwoRootTwoMinusTwo) {
  EXPECT_NEAR(triangle_gamma(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)), kRightIsoscelesGamma, 1e-12);
  EXPECT_NEAR(triangle_gamma(Vec3(0, 0, 0), Vec3(0, 0, 3), Vec3(0, 3, 0)), kRightIsoscelesGamma, 1e-12);
  EXPECT_NEAR(kRightIsoscelesGamma, 0.828427, 1e-6);
}

TEST(QualityTriangle, DegenerateHasGammaZeroNotNaN) {
  EXPECT_EQ(triangle_gamma(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)), 0.0);  // collinear
  EXPECT_EQ(triangle_gamma(Vec3(0, 0, 0), Vec3(0, 0, 0), Vec3(1, 1, 0)), 0.0);  // repeated corner
  EXPECT_EQ(triangle_gamma(Vec3(1, 2, 3), Vec3(1, 2, 3), Vec3(1, 2, 3)), 0.0);  // a point
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(triangle_gamma(Vec3(nan, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)), 0.0);
}

TEST(QualityTriangle, AnglesAreThoseOfKnownTriangles) {
  const auto eq = triangle_angles_deg(Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(1, std::sqrt(3.0), 0));
  for (const double a : eq) EXPECT_NEAR(a, 60.0, 1e-12);
  const auto right = triangle_angles_deg(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0));
  EXPECT_NEAR(right[0], 90.0, 1e-12);
  EXPECT_NEAR(right[1], 45.0, 1e-12);
  EXPECT_NEAR(right[2], 45.0, 1e-12);
  const auto half = triangle_angles_deg(Vec3(0, 0, 0), Vec3(std::sqrt(3.0), 0, 0), Vec3(0, 1, 0));
  EXPECT_NEAR(half[0], 90.0, 1e-12);
  EXPECT_NEAR(half[1], 30.0, 1e-12);
  EXPECT_NEAR(half[2], 60.0, 1e-12);
}

TEST(QualityTriangle, AnglesSumTo180) {
  const Vec3 a(0.3, -1.2, 5.0), b(4.1, 0.7, 2.2), c(-2.5, 3.3, 0.9);
  const auto t = triangle_angles_deg(a, b, c);
  EXPECT_NEAR(t[0] + t[1] + t[2], 180.0, 1e-12);
  const auto flat = triangle_angles_deg(Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(1, 0, 0));  // c between a, b
  EXPECT_NEAR(flat[0], 0.0, 1e-12);
  EXPECT_NEAR(flat[1], 0.0, 1e-12);
  EXPECT_NEAR(flat[2], 180.0, 1e-12);
  const auto repeated = triangle_angles_deg(Vec3(0, 0, 0), Vec3(0, 0, 0), Vec3(1, 0, 0));
  EXPECT_NEAR(repeated[0] + repeated[1] + repeated[2], 180.0, 1e-12);
  for (const double x : repeated) EXPECT_TRUE(std::isfinite(x));
}

TEST(QualityMesh, UnitSquareWholeAndPerRegion) {
  const TriangleMesh m = testing::unit_square();
  const QualitySummary all = measure_quality(m);
  EXPECT_EQ(all.nodes, 4u);
  EXPECT_EQ(all.triangles, 2u);
  EXPECT_EQ(all.edges, 5u);
  EXPECT_NEAR(all.gamma_mean, kRightIsoscelesGamma, 1e-12);
  EXPECT_NEAR(all.gamma_min, kRightIsoscelesGamma, 1e-12);
  EXPECT_EQ(all.share_gamma_above_0_9, 0.0);
  EXPECT_NEAR(all.min_angle_deg, 45.0, 1e-12);
  EXPECT_NEAR(all.max_angle_deg, 90.0, 1e-12);
  EXPECT_NEAR(all.edge_conformance, 3.0 / 5.0, 1e-15);

  // Region 0 is triangle 0-1-2: edges 0-1 and 1-2 conform, the diagonal does not.
  const QualitySummary r0 = measure_quality(m, 0);
  EXPECT_EQ(r0.nodes, 3u);
  EXPECT_EQ(r0.triangles, 1u);
  EXPECT_EQ(r0.edges, 3u);
  EXPECT_NEAR(r0.edge_conformance, 2.0 / 3.0, 1e-15);
  // Region 1 is triangle 0-2-3: only 2-3 conforms.
  const QualitySummary r1 = measure_quality(m, 1);
  EXPECT_EQ(r1.nodes, 3u);
  EXPECT_EQ(r1.edges, 3u);
  EXPECT_NEAR(r1.edge_conformance, 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(r1.gamma_mean, kRightIsoscelesGamma, 1e-12);
}

// Angles under 15 degrees: a 5.7-degree triangle in the corner between two segment edges (the line turns
// that sharply there, so no triangle can do better) and a 5.7-degree sliver whose narrow corner has one
// segment edge and one free: one of two is at a corner.
TEST(QualityMesh, SmallAnglesAreCountedAndTheOnesInNarrowCornersToldApart) {
  TriangleMesh m;
  m.n_angle = 64;
  m.n_height = 64;
  m.xyz = {Vec3(0, 0, 0), Vec3(10, 0, 0), Vec3(10, 1, 0), Vec3(0, 10, 0), Vec3(20, 0.5, 0)};
  for (std::size_t i = 0; i < m.xyz.size(); ++i) m.uv.emplace_back(double(i), double(i));
  m.node_size_mm.assign(m.xyz.size(), 10.0);
  m.node_origin.assign(m.xyz.size(), NodeOrigin{});
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 4, 2}};
  m.triangle_region = {0, 0, 1};
  m.segment_nodes = {{1, 0, 2}, {1, 4}};
  m.rebuild_edges();
  const QualitySummary all = measure_quality(m);
  EXPECT_EQ(all.small_angle_triangles, 2U);
  EXPECT_EQ(all.small_angle_at_corners, 1U);
  const QualitySummary corner = measure_quality(m, 0);
  EXPECT_EQ(corner.small_angle_triangles, 1U);
  EXPECT_EQ(corner.small_angle_at_corners, 1U);
  const QualitySummary sliver = measure_quality(m, 1);
  EXPECT_EQ(sliver.small_angle_triangles, 1U);
  EXPECT_EQ(sliver.small_angle_at_corners, 0U);
  // Without the line, the corner triangle is an exception too.
  m.segment_nodes.clear();
  EXPECT_EQ(measure_quality(m).small_angle_at_corners, 0U);
  EXPECT_EQ(measure_quality(testing::unit_square()).small_angle_triangles, 0U);
}

TEST(QualityMesh, EmptySelectionIsAllZero) {
  const TriangleMesh m = testing::unit_square();
  for (const QualitySummary& q :
       {measure_quality(m, 7), measure_quality(m, std::vector<int>{}), measure_quality(TriangleMesh{})}) {
    EXPECT_EQ(q.nodes, 0u);
    EXPECT_EQ(q.triangles, 0u);
    EXPECT_EQ(q.edges, 0u);
    EXPECT_EQ(q.gamma_mean, 0.0);
    EXPECT_EQ(q.gamma_min, 0.0);
    EXPECT_EQ(q.share_gamma_above_0_9, 0.0);
    EXPECT_EQ(q.min_angle_deg, 0.0);
    EXPECT_EQ(q.max_angle_deg, 0.0);
    EXPECT_EQ(q.edge_conformance, 0.0);
  }
}

TEST(QualityMesh, EquilateralBandOnACylinder) {
  const auto band = testing::cylinder_band();
  const QualitySummary q = measure_quality(band.mesh);
  EXPECT_EQ(q.nodes, 32u);
  EXPECT_EQ(q.triangles, 32u);
  EXPECT_EQ(q.edges, 64u);  // 16 on each ring, 32 between them
  EXPECT_NEAR(q.gamma_mean, 1.0, 1e-12);
  EXPECT_NEAR(q.gamma_min, 1.0, 1e-12);
  EXPECT_EQ(q.share_gamma_above_0_9, 1.0);
  EXPECT_NEAR(q.min_angle_deg, 60.0, 1e-6);
  EXPECT_NEAR(q.max_angle_deg, 60.0, 1e-6);
  EXPECT_EQ(q.edge_conformance, 1.0);
  for (const int region : {0, 1}) {
    const QualitySummary r = measure_quality(band.mesh, region);
    EXPECT_EQ(r.triangles, 16u);
    EXPECT_EQ(r.nodes, 32u);
    EXPECT_EQ(r.edges, 48u);  // one ring and all 32 edges between the rings
  }
}

TEST(QualityMesh, TrianglesAcrossTheSeam) {
  const auto band = testing::cylinder_band();
  // Triangle 15 (bottom 15, bottom 0, top 15) and 31 (top 15, bottom 0, top 0); 31 twice counts once.
  const QualitySummary q = measure_quality(band.mesh, std::vector<int>{15, 31, 31});
  EXPECT_EQ(q.triangles, 2u);
  EXPECT_EQ(q.nodes, 4u);
  EXPECT_EQ(q.edges, 5u);
  EXPECT_NEAR(q.gamma_min, 1.0, 1e-12);
}

TEST(QualityMesh, ConformanceFollowsTheNodeSizes) {
  auto band = testing::cylinder_band();
  // Twice the side: every edge is shorter than h / sqrt 2.
  for (double& h : band.mesh.node_size_mm) h = 2 * band.side;
  EXPECT_EQ(measure_quality(band.mesh).edge_conformance, 0.0);
  // Bottom ring nodes at 0.6 s, top ring nodes at 1.2 s: bottom ring edges (h = 0.6 s, s > 0.85 s) fail,
  // top ring edges (h = 1.2 s) and the edges between the rings (h = 0.9 s) conform.
  for (int k = 0; k < 16; ++k) band.mesh.node_size_mm[std::size_t(k)] = 0.6 * band.side;
  for (int k = 16; k < 32; ++k) band.mesh.node_size_mm[std::size_t(k)] = 1.2 * band.side;
  EXPECT_NEAR(measure_quality(band.mesh).edge_conformance, 48.0 / 64.0, 1e-15);
  EXPECT_NEAR(measure_quality(band.mesh, 0).edge_conformance, 32.0 / 48.0, 1e-15);
  EXPECT_EQ(measure_quality(band.mesh, 1).edge_conformance, 1.0);
}

TEST(QualityMesh, RejectsInconsistentMeshes) {
  TriangleMesh m = testing::unit_square();
  EXPECT_THROW(measure_quality(m, std::vector<int>{2}), ArgumentError);
  EXPECT_THROW(measure_quality(m, std::vector<int>{-1}), ArgumentError);
  m.node_size_mm.pop_back();
  EXPECT_THROW(measure_quality(m), ArgumentError);
  m = testing::unit_square();
  m.triangles[1][2] = 4;
  EXPECT_THROW(measure_quality(m), ArgumentError);
  m = testing::unit_square();
  m.triangle_region.pop_back();
  EXPECT_THROW(measure_quality(m, 0), ArgumentError);
}

}  // namespace
}  // namespace scanmesh::meshing

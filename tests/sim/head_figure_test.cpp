// The procedural head: topology (closed, oriented, genus 0), size, and the features the mesher relies on.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <numbers>
#include <numeric>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Built once for every test in this file.
class HeadFigure : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    head_ = new FigureMesh(make_head_figure());
    scan_ = new ScanGrid(ideal_scan(*head_));
  }
  static void TearDownTestSuite() {
    delete head_;
    delete scan_;
  }
  static const FigureMesh& head() { return *head_; }
  static const ScanGrid& scan() { return *scan_; }
  static inline FigureMesh* head_ = nullptr;
  static inline ScanGrid* scan_ = nullptr;
};

TEST_F(HeadFigure, EveryEdgeIsSharedByTwoTrianglesWithOppositeOrientations) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : head().triangles) {
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  }
  std::size_t bad = 0;
  for (const auto& [edge, count] : directed) {
    const auto reverse = directed.find({edge.second, edge.first});
    if (count != 1 || reverse == directed.end() || reverse->second != 1) ++bad;
  }
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(directed.size(), 3 * head().triangles.size());
}

TEST_F(HeadFigure, IsOneComponentOfGenusZero) {
  // The mouth is a blind pocket and the eyeballs are fused into their sockets: a topological sphere, chi = 2.
  const auto& m = head();
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  std::vector<std::uint32_t> parent(m.vertices.size());
  std::iota(parent.begin(), parent.end(), 0u);
  const auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      const auto a = t[k], b = t[(k + 1) % 3];
      edges[std::minmax(a, b)] = 1;
      parent[find(a)] = find(b);
    }
  }
  std::size_t components = 0;
  for (std::uint32_t v = 0; v < parent.size(); ++v) components += find(v) == v;
  const long long chi =
      (long long)m.vertices.size() - (long long)edges.size() + (long long)m.triangles.size();
  EXPECT_EQ(components, 1u);
  EXPECT_EQ(chi, 2);
}

TEST_F(HeadFigure, HasNoDegenerateTrianglesAndOneColourPerVertex) {
  const auto& m = head();
  double min_area = 1e9;
  for (const auto& t : m.triangles) {
    ASSERT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    const Eigen::Vector3d a = m.vertices[t[0]].cast<double>(), b = m.vertices[t[1]].cast<double>(),
                          c = m.vertices[t[2]].cast<double>();
    min_area = std::min(min_area, 0.5 * (b - a).cross(c - a).norm());
  }
  EXPECT_GT(min_area, 1e-5);  // mm^2; vertices stay at least 2 % of a cell away from the grid nodes
  EXPECT_EQ(m.vertex_colors.size(), m.vertices.size());
  EXPECT_NO_THROW(m.validate());
}

TEST_F(HeadFigure, SignedVolumeIsPositiveAndPlausible) {
  double volume = 0;
  for (const auto& t : head().triangles) {
    const Eigen::Vector3d a = head().vertices[t[0]].cast<double>(), b = head().vertices[t[1]].cast<double>(),
                          c = head().vertices[t[2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  // A 230 mm head is a few litres (the cranium ellipsoid alone is 2.6 l).
  EXPECT_GT(volume, 2.5e6);
  EXPECT_LT(volume, 4.5e6);
}

TEST_F(HeadFigure, BoundsAreAsDocumented) {
  const auto [lo, hi] = head().bounds();
  EXPECT_GE(lo.z(), 0.0f);
  EXPECT_LT(lo.z(), 0.01f);  // standing on the turntable
  EXPECT_NEAR(hi.z(), 250.0f, 1.0f);
  EXPECT_LE(hi.z(), 255.0f);
  double max_r = 0;
  Eigen::Vector3f farthest;
  for (const auto& v : head().vertices) {
    if (std::hypot(v.x(), v.y()) > max_r) max_r = std::hypot(v.x(), v.y()), farthest = v;
  }
  EXPECT_LT(max_r, 130.0);
  EXPECT_GT(max_r, 100.0);  // the nose stands out
  // The farthest point is the nose tip, on the face side (theta = pi).
  EXPECT_LT(farthest.x(), 0.0f);
  EXPECT_LT(std::abs(farthest.y()), 3.0f);
}

TEST_F(HeadFigure, BuildsDeterministically) {
  const FigureMesh again = make_head_figure();
  EXPECT_EQ(again.vertices, head().vertices);
  EXPECT_EQ(again.triangles, head().triangles);
  EXPECT_EQ(again.vertex_colors, head().vertex_colors);
}

TEST_F(HeadFigure, CoarserCellsGiveFewerTrianglesAndStillAClosedSurface) {
  HeadParams coarse;
  coarse.cell_mm = 4.0;
  const FigureMesh m = make_head_figure(coarse);
  EXPECT_LT(m.triangles.size(), head().triangles.size() / 4);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  }
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1);
    ASSERT_TRUE(directed.count({edge.second, edge.first}));
  }
}

TEST_F(HeadFigure, RejectsParametersOutOfRange) {
  HeadParams p;
  p.nose_length = 80;
  EXPECT_THROW(make_head_figure(p), ArgumentError);
  p = {};
  p.cell_mm = 0;
  EXPECT_THROW(make_head_figure(p), ArgumentError);
  p = {};
  p.head_height = std::nan("");
  EXPECT_THROW(make_head_figure(p), ArgumentError);
}

// --- features, seen through an ideal scan (theta = pi is column n/2 with the default options)

int column_of(const ScanGrid& g, double theta) { return int(std::lround(g.u_at(theta))) % g.n_angle(); }

TEST_F(HeadFigure, MouthIsADeepDarkOpeningBetweenTheCheeks) {
  const ScanGrid& g = scan();
  const int front = column_of(g, kPi);
  // The deepest point of the lower face on the midline is the mouth.
  int mouth_row = -1;
  float deepest = 1e9f;
  for (int v = int(g.v_at(40)); v <= int(g.v_at(105)); ++v) {
    if (g.valid(front, v) && g.radius(front, v) < deepest) deepest = g.radius(front, v), mouth_row = v;
  }
  ASSERT_GE(mouth_row, 0);
  const float cheek_left = g.radius(column_of(g, kPi + 0.45), mouth_row);
  const float cheek_right = g.radius(column_of(g, kPi - 0.45), mouth_row);
  EXPECT_LT(deepest, 55.0f);  // a few cm into the head
  EXPECT_GT(cheek_left, deepest + 20.0f);
  EXPECT_GT(cheek_right, deepest + 20.0f);
  const Rgb8 c = g.texture(front, mouth_row);  // dark red inside the mouth
  EXPECT_GT(int(c.r), int(c.g) + 30);
  EXPECT_LT(int(c.r), 140);
}

TEST_F(HeadFigure, NoseTipIsTheLargestRadiusAtItsHeight) {
  const ScanGrid& g = scan();
  int best_u = -1, best_v = -1;
  float best = 0;
  for (int v = 0; v < g.n_height(); ++v) {
    for (int u = 0; u < g.n_angle(); ++u) {
      if (g.valid(u, v) && g.radius(u, v) > best) best = g.radius(u, v), best_u = u, best_v = v;
    }
  }
  EXPECT_LE(std::abs(best_u - column_of(g, kPi)), 2);
  EXPECT_GT(g.height_at(best_v), 90.0);
  EXPECT_LT(g.height_at(best_v), 135.0);
  // Steep flanks: 12 columns (8.4 degrees) to the side the radius has dropped by more than 15 mm.
  EXPECT_LT(g.radius(best_u + 12, best_v), best - 15.0f);
  EXPECT_LT(g.radius(best_u - 12, best_v), best - 15.0f);
}

TEST_F(HeadFigure, EyesAreWhiteBallsWithDarkPupilsLookingForward) {
  const ScanGrid& g = scan();
  for (double side : {-1.0, 1.0}) {
    int dark = 0, white = 0;
    for (int v = int(g.v_at(115)); v <= int(g.v_at(155)); ++v) {
      for (int u = column_of(g, kPi + side * 0.15); u != column_of(g, kPi + side * 0.6);
           u += side > 0 ? 1 : -1) {
        if (!g.valid(u, v)) continue;
        const Rgb8 c = g.texture(u, v);
        dark += c.r < 30 && c.g < 30 && c.b < 30;
        white += c.r > 235 && c.g > 235 && c.b > 225;
      }
    }
    EXPECT_GT(dark, 20) << "side " << side;
    EXPECT_GT(white, 100) << "side " << side;
  }
}

}  // namespace
}  // namespace scanmesh::sim

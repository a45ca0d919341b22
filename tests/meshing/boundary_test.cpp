#include "scanmesh/meshing/boundary.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <set>

#include "crossings.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::meshing {
namespace {

// A cylinder of radius 100 mm on a 64 x 64 grid with 1 mm rows.
struct CylinderCase {
  ScanGrid grid;
  GridSurface surface;
  CylinderCase() : grid(make()), surface(grid) {}
  static ScanGrid make() {
    GridMetadata m;
    m.height_step_mm = 1.0;
    return AnalyticSurface::cylinder(100.0, 64, 64, m).sample();
  }
};

LineSet lines64(std::vector<AnimationLine> lines) {
  LineSet s;
  s.n_angle = s.n_height = 64;
  s.lines = std::move(lines);
  return s;
}

std::vector<double> edge_lengths(const SegmentNodes& n) {
  std::vector<double> e;
  for (std::size_t i = 1; i < n.xyz.size(); ++i) e.push_back((n.xyz[i] - n.xyz[i - 1]).norm());
  return e;
}

// Which pieces cross, found from their overlapping boxes, is what comparing every pair one by one on the
// plane finds (around the cylinder, with the other piece also a turn or two to either side): with lines
// across the seam both ways, and on a plane whose pieces range from a hundredth of a unit to thousands
// (the annulus chart's bottom and top rows). Pieces are shorter than a quarter turn, so no pair meets two
// turns apart. Fixed seeds.
TEST(Boundary, CrossingPiecesAreThoseEveryPairByItselfFinds) {
  for (const int n_angle : {64, 0}) {
    std::mt19937 rng(n_angle + 11);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::vector<std::vector<Vec2>> lines;
    for (int l = 0; l < 12; ++l) {
      std::vector<Vec2> pts;
      if (n_angle > 0) {
        Vec2 p(unit(rng) * n_angle, unit(rng) * 60);
        for (int k = 0; k < 8; ++k) {
          pts.push_back(p);
          p += Vec2((unit(rng) - 0.5) * 20, (unit(rng) - 0.5) * 20);
        }
      } else {
        // A walk in log-polar steps, at radii from 0.01 to about 5000.
        double t = unit(rng) * 13, phi = unit(rng) * 6.3;
        for (int k = 0; k < 8; ++k) {
          const double rho = 0.01 * std::exp(t);
          pts.emplace_back(rho * std::cos(phi), rho * std::sin(phi));
          t += (unit(rng) - 0.5) * 1.5;
          phi += (unit(rng) - 0.5) * 1.5;
        }
      }
      lines.push_back(pts);
    }
    if (n_angle > 0) {
      // Two lines that cross each other on the seam, drawn from either side of it.
      lines.push_back({Vec2(58, 10), Vec2(70, 22)});
      lines.push_back({Vec2(6, 10), Vec2(-6, 22)});
    }
    const auto found = detail::crossing_pieces(lines, n_angle);
    std::set<std::pair<std::size_t, std::size_t>> expected;
    for (std::size_t a = 0; a < lines.size(); ++a) {
      for (std::size_t i = 0; i + 1 < lines[a].size(); ++i) {
        for (std::size_t b = 0; b < lines.size(); ++b) {
          for (std::size_t j = 0; j + 1 < lines[b].size(); ++j) {
            if (a == b && i == j) continue;
            // On the plane, each copy of the other piece a whole turn or two away.
            for (int turns = -2; turns <= 2; ++turns) {
              const Vec2 shift(double(turns) * n_angle, 0.0);
              const std::vector<std::vector<Vec2>> pair{{lines[a][i], lines[a][i + 1]},
                                                        {lines[b][j] + shift, lines[b][j + 1] + shift}};
              if (!detail::crossing_pieces(pair, 0).empty()) expected.insert({a, i});
            }
          }
        }
      }
    }
    const std::set<std::pair<std::size_t, std::size_t>> got(found.begin(), found.end());
    EXPECT_EQ(got, expected) << (n_angle > 0 ? "around the cylinder" : "on the plane");
    std::cout << (n_angle > 0 ? "cylinder: " : "plane: ") << expected.size() << " of "
              << (n_angle > 0 ? 86 : 84) << " pieces cross\n";
    EXPECT_GT(expected.size(), 10U) << "the fixture should cross itself";
    EXPECT_LT(expected.size(), 12U * 7U) << "and not everywhere";
    if (n_angle > 0) {
      EXPECT_TRUE(got.contains({12, 0}) && got.contains({13, 0})) << "the two across the seam";
    }
  }
}

TEST(Boundary, StraightSegmentGetsTheSmallestCountThatKeepsTheTarget) {
  CylinderCase c;
  LineSet s = lines64({{"v", "", false, {{20, 10}, {20, 30}}, {}}});
  s.defaults.target_edge_mm = 3.0;
  const RegionMap m = decompose_regions(s, &c.grid, &c.surface);
  const BoundaryNodes b = initialize_boundary(m, c.surface);
  const Segment* line = nullptr;
  std::size_t index = 0;
  for (std::size_t i = 0; i < m.segments.size(); ++i) {
    if (m.segments[i].kind == SegmentKind::line) {
      line = &m.segments[i];
      index = i;
    }
  }
  ASSERT_NE(line, nullptr);
  const SegmentNodes& n = b.segments[index];
  EXPECT_NEAR(n.length_mm, 20.0, 1e-9);
  ASSERT_EQ(n.xyz.size(), 8u);  // ceil(20 / 3) = 7 edges
  for (double e : edge_lengths(n)) EXPECT_NEAR(e, 20.0 / 7.0, 1e-6);
  EXPECT_EQ(n.target_mm, 3.0);
}

TEST(Boundary, LoopIsEquidistantIn3D) {
  CylinderCase c;
  // A full turn at constant height is a circle of radius 100 mm: equal arcs give exactly equal chords.
  LineSet s = lines64({{"ring", "", false, {{3, 30}, {35, 30}, {67, 30}}, {}},
                       {"patch", "", true, {{8, 40}, {24, 40}, {24, 55}, {8, 55}}, {}}});
  s.defaults.target_edge_mm = 4.0;
  const RegionMap m = decompose_regions(s, &c.grid, &c.surface);
  const BoundaryNodes b = initialize_boundary(m, c.surface);
  for (std::size_t i = 0; i < m.segments.size(); ++i) {
    const Segment& seg = m.segments[i];
    if (seg.kind != SegmentKind::line) continue;
    const SegmentNodes& n = b.segments[i];
    EXPECT_EQ((n.xyz.front() - n.xyz.back()).norm(), 0.0);  // closed: one shared end node
    const auto e = edge_lengths(n);
    for (double x : e) EXPECT_LE(x, 4.0 + 1e-9);
    if (s.lines[std::size_t(seg.lines[0])].id == "ring") {
      const double L = 2 * 3.141592653589793 * 100.0;
      EXPECT_NEAR(n.length_mm, L, 0.05);                     // measured by chords of quarter-cell samples
      ASSERT_EQ(e.size(), std::size_t(std::ceil(L / 4.0)));  // 158 edges
      for (double x : e) EXPECT_NEAR(x, 2 * 100.0 * std::sin(3.141592653589793 / 158), 1e-3);
    }
  }
}

TEST(Boundary, GradedWhereTargetsMeetAndConformsToTheSmallerSide) {
  CylinderCase c;
  LineSet s = lines64({{"a", "", false, {{10, 0}, {10, 63}}, {}}, {"b", "", false, {{40, 0}, {40, 63}}, {}}});
  s.regions.push_back({Vec2(25, 30), "fine", 2.0, std::nullopt, std::nullopt, std::nullopt});
  s.regions.push_back({Vec2(50, 30), "coarse", 8.0, std::nullopt, std::nullopt, std::nullopt});
  const RegionMap m = decompose_regions(s, &c.grid, &c.surface);
  const BoundaryNodes b = initialize_boundary(m, c.surface);
  const Region* coarse = m.find_region("coarse");
  ASSERT_NE(coarse, nullptr);
  bool saw_graded = false;
  for (std::size_t i = 0; i < m.segments.size(); ++i) {
    const Segment& seg = m.segments[i];
    const SegmentNodes& n = b.segments[i];
    if (seg.kind == SegmentKind::line) {
      EXPECT_EQ(n.target_mm, 2.0);  // shared by both regions: the smaller target
      for (double e : edge_lengths(n)) EXPECT_LE(e, 2.0 + 1e-9);
    }
    // The coarse region's border pieces start at 2 mm at the lines and grow without jumps.
    if (seg.kind == SegmentKind::border &&
        (seg.left_region == coarse->id || seg.right_region == coarse->id)) {
      const auto e = edge_lengths(n);
      ASSERT_GE(e.size(), 5u);
      // Next to the 2 mm lines the edges start at 2 mm and grow by the gradation (0.3 per mm).
      EXPECT_LE(e.front(), 2.0 * 1.3);
      EXPECT_LE(e.back(), 2.0 * 1.3);
      double largest = 0;
      for (std::size_t k = 0; k < e.size(); ++k) {
        largest = std::max(largest, e[k]);
        EXPECT_LE(e[k], 8.0 + 1e-9);
        if (k > 0) {
          EXPECT_LE(std::max(e[k], e[k - 1]) / std::min(e[k], e[k - 1]), 1.6) << k;
        }
      }
      EXPECT_GT(largest, 6.0);  // it does grow towards the coarse target
      saw_graded = true;
    }
  }
  EXPECT_TRUE(saw_graded);
}

TEST(Boundary, HolesAndVoidsGetNodesOnlyWhereTheyTouchAMeshedRegion) {
  CylinderCase c;
  LineSet s = lines64({{"outer", "", true, {{10, 10}, {30, 10}, {30, 30}, {10, 30}}, {}},
                       {"inner", "", true, {{15, 15}, {25, 15}, {25, 25}, {15, 25}}, {}}});
  // Between the two loops a hole ring; inside the inner loop another hole: the inner loop bounds two holes.
  s.regions.push_back({Vec2(12, 12), "ring", std::nullopt, std::nullopt, RegionRole::hole, std::nullopt});
  s.regions.push_back({Vec2(20, 20), "core", std::nullopt, std::nullopt, RegionRole::hole, std::nullopt});
  const RegionMap m = decompose_regions(s, &c.grid, &c.surface);
  const BoundaryNodes b = initialize_boundary(m, c.surface);
  for (std::size_t i = 0; i < m.segments.size(); ++i) {
    if (m.segments[i].lines.empty()) continue;
    const bool inner = s.lines[std::size_t(m.segments[i].lines[0])].id == "inner";
    EXPECT_EQ(b.segments[i].xyz.empty(), inner) << i;
  }
}

TEST(Boundary, TheHeadsSegmentsShareTheirEndNodes) {
  const sim::HeadParams p;
  const ScanGrid g = sim::ideal_scan(sim::make_head_figure(p));
  const GridSurface surface(g);
  const LineSet lines = sim::head_default_lines(p, g.metadata(), g.n_angle(), g.n_height());
  const RegionMap m = decompose_regions(lines, &g, &surface);
  const BoundaryNodes b = initialize_boundary(m, surface);
  // As placed, every chord is within its target; relaxed beside a nearly parallel segment, within a
  // quarter more, with the same count of nodes.
  BoundaryOptions placed_only;
  placed_only.relax_neighbours = false;
  const BoundaryNodes placed = initialize_boundary(m, surface, placed_only);
  std::size_t with_nodes = 0, relaxed = 0;
  for (std::size_t i = 0; i < m.segments.size(); ++i) {
    const SegmentNodes& n = b.segments[i];
    if (n.xyz.empty()) continue;
    ++with_nodes;
    for (double e : edge_lengths(n)) EXPECT_LE(e, 1.25 * n.target_mm * (1 + 1e-9)) << "segment " << i;
    for (double e : edge_lengths(placed.segments[i]))
      EXPECT_LE(e, n.target_mm * (1 + 1e-9)) << "segment " << i;
    EXPECT_EQ(n.uv.size(), placed.segments[i].uv.size()) << "segment " << i;
    relaxed += n.uv != placed.segments[i].uv;
    // Every segment meeting at an endpoint has the very same end node there.
    for (int e : {m.segments[i].start, m.segments[i].end}) {
      const Vec3& mine = e == m.segments[i].start ? n.xyz.front() : n.xyz.back();
      for (int other : m.endpoints[std::size_t(e)].segments) {
        const SegmentNodes& o = b.segments[std::size_t(other)];
        if (o.xyz.empty()) continue;
        const Vec3& theirs = m.segments[std::size_t(other)].start == e ? o.xyz.front() : o.xyz.back();
        EXPECT_EQ(mine, theirs) << "segments " << i << " and " << other;
      }
    }
  }
  EXPECT_GT(with_nodes, 40u);
  // The lips and the lines that run close beside each other near the nose are relaxed; most are not.
  EXPECT_GT(relaxed, 0u);
  EXPECT_LT(relaxed, with_nodes / 2);
}

}  // namespace
}  // namespace scanmesh::meshing

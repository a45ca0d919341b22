// The head's default animation lines against an ideal scan of the same head.
#include "scanmesh/sim/head_lines.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "scanmesh/grid/error.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::sim {
namespace {

class HeadLines : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scan_ = new ScanGrid(ideal_scan(make_head_figure()));
    lines_ = new LineSet(head_default_lines({}, scan_->metadata(), scan_->n_angle(), scan_->n_height()));
  }
  static void TearDownTestSuite() {
    delete scan_;
    delete lines_;
  }
  static const ScanGrid& scan() { return *scan_; }
  static const LineSet& lines() { return *lines_; }
  static const AnimationLine& line(const char* id) {
    const AnimationLine* l = lines_->find(id);
    if (!l) throw std::runtime_error(std::string("no line ") + id);
    return *l;
  }
  static inline ScanGrid* scan_ = nullptr;
  static inline LineSet* lines_ = nullptr;
};

bool inside_polygon(const std::vector<Vec2>& poly, const Vec2& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2 &a = poly[i], &b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y())) {
      in = !in;
    }
  }
  return in;
}

double signed_area(const std::vector<Vec2>& poly) {
  double a = 0;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    a += poly[j].x() * poly[i].y() - poly[i].x() * poly[j].y();
  }
  return 0.5 * a;
}

// Proper crossing of segments ab and cd (touching at an endpoint does not count).
bool segments_cross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const auto orient = [](const Vec2& p, const Vec2& q, const Vec2& r) {
    return (q.x() - p.x()) * (r.y() - p.y()) - (q.y() - p.y()) * (r.x() - p.x());
  };
  const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
  return o1 * o2 < 0 && o3 * o4 < 0;
}

std::vector<std::pair<Vec2, Vec2>> segments(const AnimationLine& l) {
  std::vector<std::pair<Vec2, Vec2>> s;
  for (std::size_t i = 0; i + 1 < l.points.size(); ++i) s.emplace_back(l.points[i], l.points[i + 1]);
  if (l.closed) s.emplace_back(l.points.back(), l.points.front());
  return s;
}

TEST_F(HeadLines, HasTheExpectedLines) {
  std::set<std::string> ids;
  for (const auto& l : lines().lines) {
    ids.insert(l.id);
    EXPECT_FALSE(l.name.empty());
  }
  EXPECT_EQ(ids,
            (std::set<std::string>{"mouth", "eye-left", "eye-right", "brow-left", "brow-right",
                                   "nasolabial-left", "nasolabial-right", "jaw", "midline", "midline-chin"}));
  EXPECT_EQ(lines().n_angle, 512);
  EXPECT_EQ(lines().n_height, 512);
  for (const char* id : {"mouth", "eye-left", "eye-right"}) EXPECT_TRUE(line(id).closed) << id;
  for (const char* id :
       {"brow-left", "brow-right", "nasolabial-left", "nasolabial-right", "jaw", "midline"}) {
    EXPECT_FALSE(line(id).closed) << id;
  }
}

TEST_F(HeadLines, MouthAndEyesAreHoleRegionsLabelledInsideTheirLoops) {
  ASSERT_EQ(lines().regions.size(), 3u);
  for (const auto& r : lines().regions) {
    ASSERT_TRUE(r.role.has_value());
    EXPECT_EQ(*r.role, RegionRole::hole) << r.name;
    EXPECT_TRUE(inside_polygon(line(r.name.c_str()).points, r.label)) << r.name;
  }
}

TEST_F(HeadLines, LieOnValidCellsOfTheScan) {
  for (const auto& l : lines().lines) {
    for (const auto& p : l.points) {
      ASSERT_GE(p.y(), 0.0) << l.id;
      ASSERT_LE(p.y(), scan().n_height() - 1.0) << l.id;
      ASSERT_GE(p.x(), -scan().n_angle()) << l.id;
      ASSERT_LE(p.x(), 2.0 * scan().n_angle()) << l.id;
      const int u = int(std::floor(p.x())), v = int(std::floor(p.y()));
      for (int du = 0; du < 2; ++du) {
        for (int dv = 0; dv < 2; ++dv) {
          ASSERT_TRUE(scan().valid(u + du, v + dv)) << l.id << " at " << p.transpose();
        }
      }
    }
  }
}

TEST_F(HeadLines, LoopsAreSimpleClosedCurvesAndNoTwoLinesCross) {
  for (const char* id : {"mouth", "eye-left", "eye-right"}) {
    const auto& l = line(id);
    ASSERT_GE(l.points.size(), 8u);
    EXPECT_GT(std::abs(signed_area(l.points)), 50.0) << id;  // cells^2
    const auto s = segments(l);
    for (std::size_t i = 0; i < s.size(); ++i) {
      for (std::size_t j = i + 2; j < s.size(); ++j) {
        EXPECT_FALSE(segments_cross(s[i].first, s[i].second, s[j].first, s[j].second))
            << id << " self-crossing";
      }
    }
  }
  const auto& all = lines().lines;
  for (std::size_t a = 0; a < all.size(); ++a) {
    for (std::size_t b = a + 1; b < all.size(); ++b) {
      for (const auto& sa : segments(all[a])) {
        for (const auto& sb : segments(all[b])) {
          ASSERT_FALSE(segments_cross(sa.first, sa.second, sb.first, sb.second))
              << all[a].id << " x " << all[b].id;
        }
      }
    }
  }
}

TEST_F(HeadLines, MidlineEndsOnTheMouthLoopAndTheJaw) {
  const auto& mouth = line("mouth");
  const auto& mid = line("midline");
  const auto& chin = line("midline-chin");
  const auto& jaw = line("jaw");
  const auto on = [](const AnimationLine& l, const Vec2& p) {
    for (const auto& q : l.points)
      if (q == p) return true;
    return false;
  };
  EXPECT_TRUE(on(mouth, mid.points.back()));
  EXPECT_TRUE(on(mouth, chin.points.front()));
  EXPECT_TRUE(on(jaw, chin.points.back()));
  EXPECT_GT(mid.points.front().y(), mid.points.back().y());  // runs down the face
  for (const auto& p : mid.points) EXPECT_NEAR(p.x(), scan().u_at(std::numbers::pi), 1e-6);  // straight down
}

TEST_F(HeadLines, MouthLoopEnclosesTheMouthCavity) {
  const auto& mouth = line("mouth");
  const ScanGrid& g = scan();
  double inside_sum = 0, ring_sum = 0, inside_min = 1e9;
  int inside_n = 0, ring_n = 0, dark = 0;
  Vec2 lo = mouth.points[0], hi = mouth.points[0];
  for (const auto& p : mouth.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  // The ring: cells outside the loop but within 6 cells of its bounding box.
  for (int v = int(lo.y()) - 6; v <= int(hi.y()) + 6; ++v) {
    for (int u = int(lo.x()) - 6; u <= int(hi.x()) + 6; ++u) {
      ASSERT_TRUE(g.valid(u, v));
      const double r = g.radius(u, v);
      if (inside_polygon(mouth.points, Vec2(u, v))) {
        inside_sum += r, ++inside_n, inside_min = std::min(inside_min, r);
        const Rgb8 c = g.texture(u, v);
        dark += c.r >= 2 * c.g && c.r > 30;  // red lips, dark red mouth, darker throat
      } else if (u < lo.x() || u > hi.x() || v < lo.y() || v > hi.y()) {
        ring_sum += r, ++ring_n;
      }
    }
  }
  ASSERT_GT(inside_n, 100);
  ASSERT_GT(ring_n, 100);
  EXPECT_LT(inside_min, ring_sum / ring_n - 25.0);  // the opening goes a few cm in
  EXPECT_LT(inside_sum / inside_n, ring_sum / ring_n);
  EXPECT_GT(dark, inside_n * 3 / 4);
}

TEST_F(HeadLines, EyeLoopsEncloseTheEyeballsAndBrowsSitOnDarkBrows) {
  const ScanGrid& g = scan();
  for (const char* id : {"eye-left", "eye-right"}) {
    const auto& eye = line(id);
    int white = 0, pupil = 0;
    for (int v = 0; v < g.n_height(); ++v) {
      for (int u = 0; u < g.n_angle(); ++u) {
        const Rgb8 c = g.texture(u, v);
        if (!inside_polygon(eye.points, Vec2(u, v))) continue;
        white += c.r > 235 && c.g > 235;
        pupil += c.r < 30 && c.g < 30 && c.b < 30;
      }
    }
    EXPECT_GT(white, 100) << id;
    EXPECT_GT(pupil, 20) << id;
  }
  for (const char* id : {"brow-left", "brow-right"}) {
    int dark = 0;
    const auto& brow = line(id);
    for (const auto& p : brow.points) {
      const Rgb8 c = g.texture(int(std::lround(p.x())), int(std::lround(p.y())));
      dark += c.r < 100 && c.g < 80;
    }
    EXPECT_GE(dark, int(brow.points.size()) - 2) << id;
  }
  // The character's left is -y, which is the larger angle (theta > pi).
  EXPECT_GT(line("eye-left").points[0].x(), scan().u_at(std::numbers::pi));
  EXPECT_LT(line("eye-right").points[0].x(), scan().u_at(std::numbers::pi));
}

TEST_F(HeadLines, JawRunsFromEarToEarUnderTheChin) {
  const auto& jaw = line("jaw");
  const double front = scan().u_at(std::numbers::pi);
  EXPECT_LT(jaw.points.front().x(), front - 0.3 * 512 / 2);  // below the right ear, about 90 degrees round
  EXPECT_GT(jaw.points.back().x(), front + 0.3 * 512 / 2);
  double lowest = 1e9;
  for (const auto& p : jaw.points) lowest = std::min(lowest, p.y());
  EXPECT_NEAR(lowest, jaw.points[jaw.points.size() / 2].y(), 1e-9);  // lowest under the chin
  // Just below the line the scan sees the neck, well inside the jaw.
  const Vec2 mid = jaw.points[jaw.points.size() / 2];
  const int u = int(std::lround(mid.x())), v = int(std::lround(mid.y()));
  EXPECT_LT(scan().radius(u, v - 6), scan().radius(u, v + 6) - 15.0f);
}

TEST(HeadLinesGrid, FollowTheGridWhereverItsOriginIs) {
  // With the angle origin at pi the face straddles the seam: u runs past n_angle and stays continuous.
  GridMetadata meta;
  meta.angle_origin_rad = std::numbers::pi;
  meta.height_origin_mm = -5.0;
  meta.height_step_mm = 1.0;
  const LineSet set = head_default_lines({}, meta, 360, 300);
  EXPECT_EQ(set.n_angle, 360);
  for (const auto& l : set.lines) {
    for (std::size_t i = 0; i < l.points.size(); ++i) {
      ASSERT_GE(l.points[i].x(), -360.0);
      ASSERT_LE(l.points[i].x(), 720.0);
      if (i > 0) {
        ASSERT_LT(std::abs(l.points[i].x() - l.points[i - 1].x()), 60.0) << l.id;
      }
    }
  }
  const auto* mouth = set.find("mouth");
  ASSERT_NE(mouth, nullptr);
  EXPECT_NEAR(std::fmod(mouth->points[8].x() + 360.0, 360.0), 0.0,
              1e-6);  // the top of the mouth is at theta = pi
  // A grid that does not reach the head's features is an error.
  meta.height_origin_mm = 150.0;
  EXPECT_THROW(head_default_lines({}, meta, 360, 300), ArgumentError);
  EXPECT_THROW(head_default_lines({}, meta, 2, 300), ArgumentError);
}

TEST(HeadLinesGrid, FormatAsALineSetFileAndBack) {
  const LineSet set = head_default_lines({}, GridMetadata{}, 512, 512);
  const LineSet back = parse_line_set(format_line_set(set), "<memory>");
  ASSERT_EQ(back.lines.size(), set.lines.size());
  for (std::size_t i = 0; i < set.lines.size(); ++i) {
    EXPECT_EQ(back.lines[i].id, set.lines[i].id);
    ASSERT_EQ(back.lines[i].points.size(), set.lines[i].points.size());
    for (std::size_t k = 0; k < set.lines[i].points.size(); ++k) {
      EXPECT_NEAR((back.lines[i].points[k] - set.lines[i].points[k]).norm(), 0.0, 1e-6);
    }
  }
}

}  // namespace
}  // namespace scanmesh::sim

// The head's default animation lines against an ideal scan of the same head.
#include "scanmesh/sim/head_lines.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "scanmesh/base/error.hpp"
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

const char* const kLoops[] = {"mouth", "eye-left", "eye-right", "nose", "ear-left", "ear-right"};
const char* const kFullTurns[] = {"crown", "neck"};

TEST_F(HeadLines, HasTheExpectedLines) {
  std::set<std::string> ids;
  for (const auto& l : lines().lines) {
    ids.insert(l.id);
    EXPECT_FALSE(l.name.empty());
  }
  EXPECT_EQ(ids, (std::set<std::string>{"mouth",
                                        "eye-left",
                                        "eye-right",
                                        "nose",
                                        "ear-left",
                                        "ear-right",
                                        "crown",
                                        "neck",
                                        "brow",
                                        "nasolabial-left",
                                        "nasolabial-right",
                                        "cheek-left",
                                        "cheek-right",
                                        "chin",
                                        "jaw",
                                        "neck-side-left",
                                        "neck-side-right",
                                        "midline",
                                        "midline-lip",
                                        "midline-chin"}));
  EXPECT_EQ(lines().lines.size(), ids.size());
  EXPECT_EQ(lines().n_angle, 512);
  EXPECT_EQ(lines().n_height, 512);
  std::size_t closed = 0;
  for (const char* id : kLoops) EXPECT_TRUE(line(id).closed) << id;
  for (const auto& l : lines().lines) closed += l.closed;
  EXPECT_EQ(closed, std::size(kLoops));
}

TEST_F(HeadLines, FullTurnsGoOnceRoundAndCloseExactly) {
  for (const char* id : kFullTurns) {
    const auto& l = line(id);
    ASSERT_FALSE(l.closed) << id;
    EXPECT_EQ(l.points.back().x(), l.points.front().x() + 512.0) << id;  // exact: one point on the cylinder
    EXPECT_EQ(l.points.back().y(), l.points.front().y()) << id;
    for (std::size_t i = 1; i < l.points.size(); ++i) {
      EXPECT_GT(l.points[i].x(), l.points[i - 1].x()) << id << " turns back at point " << i;
    }
  }
  // The neck line runs below the jaw all the way round; the crown line touches the tops of the ears and
  // runs above everything else.
  double neck_top = 0, jaw_bottom = 1e9, crown_bottom = 1e9, below_crown = 0;
  for (const auto& p : line("neck").points) neck_top = std::max(neck_top, p.y());
  for (const auto& p : line("jaw").points) jaw_bottom = std::min(jaw_bottom, p.y());
  for (const auto& p : line("crown").points) crown_bottom = std::min(crown_bottom, p.y());
  for (const auto& l : lines().lines) {
    if (l.id == "crown") continue;
    for (const auto& p : l.points) below_crown = std::max(below_crown, p.y());
  }
  EXPECT_LT(neck_top + 6.0, jaw_bottom);  // rows: 3 mm in height, under the chin a steep band of throat
  EXPECT_EQ(crown_bottom, below_crown);
}

TEST_F(HeadLines, EveryRegionIsLabelledOnceAndLoopRegionsInsideTheirLoops) {
  std::set<std::string> names, holes;
  for (const auto& r : lines().regions) {
    EXPECT_TRUE(names.insert(r.name).second) << r.name << " labelled twice";
    if (r.role == RegionRole::hole) holes.insert(r.name);
    if (r.target_edge_mm) {
      EXPECT_GT(*r.target_edge_mm, 0.0) << r.name;
    }
  }
  EXPECT_EQ(names,
            (std::set<std::string>{
                "mouth",          "eye-left",        "eye-right",   "nose",           "chin",
                "forehead",       "cheek-left",      "cheek-right", "upper-lip-left", "upper-lip-right",
                "lower-lip-left", "lower-lip-right", "jaw-left",    "jaw-right",      "ear-left",
                "ear-right",      "throat",          "back",        "crown",          "neck"}));
  EXPECT_EQ(holes, (std::set<std::string>{"mouth", "eye-left", "eye-right"}));
  for (const char* id : kLoops) {
    const auto it = std::find_if(lines().regions.begin(), lines().regions.end(),
                                 [&](const RegionSettings& r) { return r.name == id; });
    ASSERT_NE(it, lines().regions.end()) << id;
    EXPECT_TRUE(inside_polygon(line(id).points, it->label)) << id;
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
  for (const char* id : kLoops) {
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
  // Lines meet only at shared points, across the angle seam too (u is unwrapped: compare shifted copies).
  const auto& all = lines().lines;
  for (std::size_t a = 0; a < all.size(); ++a) {
    for (std::size_t b = a + 1; b < all.size(); ++b) {
      for (const auto& sa : segments(all[a])) {
        for (const auto& sb : segments(all[b])) {
          for (double shift : {-512.0, 0.0, 512.0}) {
            const Vec2 d(shift, 0.0);
            ASSERT_FALSE(segments_cross(sa.first, sa.second, sb.first + d, sb.second + d))
                << all[a].id << " x " << all[b].id;
          }
        }
      }
    }
  }
}

// Whether p is one of l's points, up to whole turns.
bool holds(const AnimationLine& l, const Vec2& p) {
  return std::any_of(l.points.begin(), l.points.end(),
                     [&](const Vec2& q) { return q.y() == p.y() && std::fmod(q.x() - p.x(), 512.0) == 0.0; });
}

TEST_F(HeadLines, LinesMeetAtPointsBothHoldExactly) {
  // Each open line's first and last point, on the lines they end on (the full turns end on themselves).
  const struct {
    const char *id, *first_on, *last_on;
  } ends[] = {{"midline", "brow", "nose"},
              {"midline-lip", "nose", "mouth"},
              {"midline-chin", "mouth", "chin"},
              {"nasolabial-right", "nose", "jaw"},
              {"nasolabial-left", "nose", "jaw"},
              {"cheek-right", "mouth", "ear-right"},
              {"cheek-left", "mouth", "ear-left"},
              {"chin", "nasolabial-right", "nasolabial-left"},
              {"jaw", "ear-right", "ear-left"},
              {"brow", "ear-right", "ear-left"},
              {"neck-side-right", "ear-right", "neck"},
              {"neck-side-left", "ear-left", "neck"}};
  for (const auto& e : ends) {
    const auto& l = line(e.id);
    EXPECT_TRUE(holds(line(e.first_on), l.points.front())) << e.id << " starts off " << e.first_on;
    EXPECT_TRUE(holds(line(e.last_on), l.points.back())) << e.id << " ends off " << e.last_on;
  }
  std::size_t open = 0;
  for (const auto& l : lines().lines) open += !l.closed;
  EXPECT_EQ(open, std::size(ends) + std::size(kFullTurns));  // every open line is listed
  // Lines that pass through another: the cheek lines through the folds, the crown line over the ear tops.
  for (const std::string side : {"left", "right"}) {
    const auto& cheek = line(("cheek-" + side).c_str());
    const auto& fold = line(("nasolabial-" + side).c_str());
    EXPECT_EQ(std::count_if(cheek.points.begin() + 1, cheek.points.end() - 1,
                            [&](const Vec2& p) { return holds(fold, p); }),
              1)
        << side;
    const auto& crown = line("crown");
    EXPECT_EQ(std::count_if(crown.points.begin(), crown.points.end(),
                            [&](const Vec2& p) { return holds(line(("ear-" + side).c_str()), p); }),
              1)
        << side;
  }
}

TEST_F(HeadLines, NoseAndEarLoopsEncloseWhatStandsOut) {
  const ScanGrid& g = scan();
  for (const std::string id : {"nose", "ear-left", "ear-right"}) {
    const auto& loop = line(id.c_str());
    double on_loop = 0, inside_max = 0;
    for (const auto& p : loop.points) on_loop += g.radius(int(std::lround(p.x())), int(std::lround(p.y())));
    on_loop /= double(loop.points.size());
    Vec2 lo = loop.points[0], hi = loop.points[0];
    for (const auto& p : loop.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    for (int v = int(lo.y()); v <= int(hi.y()) + 1; ++v) {
      for (int u = int(lo.x()); u <= int(hi.x()) + 1; ++u) {
        if (inside_polygon(loop.points, Vec2(u, v)))
          inside_max = std::max(inside_max, double(g.radius(u, v)));
      }
    }
    // The nose tip stands about 3 cm out of the face; the ears a few mm out of the side of the head.
    EXPECT_GT(inside_max, on_loop + (id == "nose" ? 20.0 : 3.0)) << id;
  }
}

TEST_F(HeadLines, MidlineRunsStraightDownTheFaceInThreePieces) {
  double last_v = 1e9;
  for (const char* id : {"midline", "midline-lip", "midline-chin"}) {
    const auto& mid = line(id);
    EXPECT_GT(mid.points.front().y(), mid.points.back().y()) << id;  // runs down the face
    EXPECT_LT(mid.points.front().y(), last_v) << id;                 // below the piece before
    last_v = mid.points.back().y();
    for (const auto& p : mid.points) EXPECT_NEAR(p.x(), scan().u_at(std::numbers::pi), 1e-6) << id;
  }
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
  {
    // Along both ridges (9 points each) the brow line sits on the dark brows; over the temples it does not.
    int dark = 0;
    for (const auto& p : line("brow").points) {
      const Rgb8 c = g.texture(int(std::lround(p.x())), int(std::lround(p.y())));
      dark += c.r < 100 && c.g < 80;
    }
    EXPECT_GE(dark, 16);
    EXPECT_LT(dark, int(line("brow").points.size()) - 6);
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
  for (const char* id : {"crown", "neck"}) {
    const auto* l = set.find(id);
    ASSERT_NE(l, nullptr);
    EXPECT_EQ(l->points.back(), l->points.front() + Vec2(360.0, 0.0)) << id;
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

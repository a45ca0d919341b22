#include "scanmesh/meshing/regions.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "meshing/region_checks.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {
namespace {

// Tiny line sets on a 64 x 64 grid, built in code.
LineSet lines_on_grid(std::vector<AnimationLine> lines, int n = 64) {
  LineSet s;
  s.n_angle = n;
  s.n_height = n;
  s.lines = std::move(lines);
  return s;
}

AnimationLine open_line(std::string id, std::vector<Vec2> pts) {
  return {std::move(id), "", false, std::move(pts), {}};
}
AnimationLine loop(std::string id, std::vector<Vec2> pts) {
  return {std::move(id), "", true, std::move(pts), {}};
}
AnimationLine square(std::string id, double u0, double v0, double u1, double v1) {
  return loop(std::move(id), {{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}});
}

std::size_t count_kind(const RegionMap& m, SegmentKind k) {
  return std::size_t(
      std::count_if(m.segments.begin(), m.segments.end(), [&](const Segment& s) { return s.kind == k; }));
}

std::size_t count_cycles(const Region& r, BoundaryCycle::Kind k) {
  return std::size_t(std::count_if(r.boundaries.begin(), r.boundaries.end(),
                                   [&](const BoundaryCycle& c) { return c.kind == k; }));
}

// A cylinder of radius 80 mm on 256 x 64 samples (cells 1.96 mm wide) with a void block over columns
// 120-135 and rows 10 up to `void_end`.
ScanGrid cylinder_with_void(int void_end) {
  GridMetadata meta;
  ScanGrid g = AnalyticSurface::cylinder(80.0, 256, 64, meta).sample();
  for (int iv = 10; iv < void_end; ++iv)
    for (int iu = 120; iu < 136; ++iu) g.set_void(iu, iv);
  return g;
}

void expect_consistent(const RegionMap& m) { EXPECT_EQ(testing::check_consistent(m), ""); }

TEST(Regions, NoLinesIsOneBandWithTwoBorders) {
  const RegionMap m = decompose_regions(lines_on_grid({}));
  expect_consistent(m);
  ASSERT_EQ(m.regions.size(), 1u);
  EXPECT_EQ(m.segments.size(), 2u);
  EXPECT_EQ(count_kind(m, SegmentKind::border), 2u);
  EXPECT_EQ(count_cycles(m.regions[0], BoundaryCycle::Kind::wrap), 2u);
  EXPECT_EQ(m.endpoints.size(), 2u);
}

TEST(Regions, TwoVerticalLinesMakeTwoRegions) {
  const RegionMap m = decompose_regions(
      lines_on_grid({open_line("a", {{10, 0}, {10, 63}}), open_line("b", {{40, 0}, {40, 63}})}));
  expect_consistent(m);
  ASSERT_EQ(m.regions.size(), 2u);
  EXPECT_EQ(count_kind(m, SegmentKind::line), 2u);
  EXPECT_EQ(count_kind(m, SegmentKind::border), 4u);
  // Each region is a quadrilateral: line, border, line, border.
  for (const auto& r : m.regions) {
    ASSERT_EQ(r.boundaries.size(), 1u);
    EXPECT_EQ(r.boundaries[0].kind, BoundaryCycle::Kind::outer);
    EXPECT_EQ(r.boundaries[0].uses.size(), 4u);
  }
  EXPECT_NE(m.region_at_cell(20, 30), m.region_at_cell(50, 30));
  EXPECT_EQ(m.region_at_cell(50, 30), m.region_at_cell(5, 30));                             // across the seam
  EXPECT_EQ(m.regions[std::size_t(m.region_at_cell(20, 30))].cells, std::size_t(30 * 64));  // u = 10..39
}

// The paper's Figure 2 layout: segments a-h forming regions A-D. Here: a square crossed by a vertical and a
// horizontal line that end on its sides; 4 T-junctions and one crossing split it into 8 segments.
TEST(Regions, Figure2Layout) {
  const RegionMap m = decompose_regions(
      lines_on_grid({square("outline", 10, 10, 50, 50), open_line("vertical", {{30, 50}, {30, 10}}),
                     open_line("horizontal", {{10, 30}, {50, 30}})}));
  expect_consistent(m);
  EXPECT_EQ(count_kind(m, SegmentKind::line), 8u);  // a-h
  EXPECT_EQ(m.regions.size(), 5u);                  // A-D and the rest of the cylinder
  int quadrants = 0;
  for (const auto& r : m.regions) {
    if (count_cycles(r, BoundaryCycle::Kind::wrap) == 2) {
      // The surrounding region: both borders, and the square as one hole of four segments.
      EXPECT_EQ(count_cycles(r, BoundaryCycle::Kind::inner), 1u);
      EXPECT_EQ(r.boundaries.back().uses.size(), 4u);
      continue;
    }
    ++quadrants;
    ASSERT_EQ(r.boundaries.size(), 1u);
    EXPECT_EQ(r.boundaries[0].kind, BoundaryCycle::Kind::outer);
    EXPECT_EQ(r.boundaries[0].uses.size(), 3u);  // one side arc, two half-lines
    EXPECT_EQ(r.cells, std::size_t(20 * 20));
  }
  EXPECT_EQ(quadrants, 4);
  // Endpoints shared by many: the crossing joins four segments, each T-junction three.
  std::vector<std::size_t> degrees;
  for (const auto& e : m.endpoints) degrees.push_back(e.segments.size());
  std::sort(degrees.begin(), degrees.end());
  EXPECT_EQ(degrees,
            (std::vector<std::size_t>{2, 2, 3, 3, 3, 3, 4}));  // two border loops use their point twice
}

// The paper's Figure 3: a region with internal segments, one dangling from its boundary, one isolated.
TEST(Regions, InternalSegments) {
  const RegionMap m = decompose_regions(
      lines_on_grid({square("outline", 10, 10, 50, 50), open_line("dangling", {{10, 40}, {25, 40}, {30, 35}}),
                     open_line("isolated", {{20, 20}, {40, 25}})}));
  expect_consistent(m);
  ASSERT_EQ(m.regions.size(), 2u);
  const Region& inside = m.regions[std::size_t(m.region_at_cell(30, 15))];
  EXPECT_EQ(inside.internal_segments.size(), 2u);
  ASSERT_EQ(inside.boundaries.size(), 1u);
  EXPECT_EQ(inside.boundaries[0].kind, BoundaryCycle::Kind::outer);
  // The T-junction is the outline's only endpoint: the outline is one closed segment from it back to it.
  // The internal segments are not part of the boundary.
  ASSERT_EQ(inside.boundaries[0].uses.size(), 1u);
  const Segment& outline = m.segments[std::size_t(inside.boundaries[0].uses[0].segment)];
  EXPECT_EQ(outline.start, outline.end);
  EXPECT_EQ(m.endpoints[std::size_t(outline.start)].uv, Vec2(10, 40));
  for (int s : inside.internal_segments) EXPECT_TRUE(m.segments[std::size_t(s)].internal());
}

TEST(Regions, LoopAcrossTheSeamIsOneRegion) {
  const RegionMap m =
      decompose_regions(lines_on_grid({loop("patch", {{56, 20}, {72, 20}, {72, 40}, {56, 40}})}));
  expect_consistent(m);
  ASSERT_EQ(m.regions.size(), 2u);
  const int inside = m.region_at_cell(60, 30);
  EXPECT_EQ(m.region_at_cell(3, 30), inside);
  EXPECT_NE(m.region_at_cell(20, 30), inside);
  const Region& r = m.regions[std::size_t(inside)];
  EXPECT_EQ(r.cells, std::size_t(16 * 20));
  ASSERT_EQ(r.boundaries.size(), 1u);
  EXPECT_EQ(r.boundaries[0].kind, BoundaryCycle::Kind::outer);
  EXPECT_EQ(r.boundaries[0].uses.size(), 1u);  // one closed segment, no artificial break at the seam
  const Segment& s = m.segments[std::size_t(r.boundaries[0].uses[0].segment)];
  EXPECT_EQ(s.start, s.end);
  // Its points are continuous across the seam.
  for (std::size_t i = 1; i < s.points.size(); ++i) EXPECT_LE((s.points[i] - s.points[i - 1]).norm(), 32.0);
}

TEST(Regions, BandAroundTheCylinder) {
  const RegionMap m = decompose_regions(lines_on_grid(
      {open_line("low", {{0, 20}, {32, 20}, {64, 20}}), open_line("high", {{5, 44}, {37, 44}, {69, 44}})}));
  expect_consistent(m);
  ASSERT_EQ(m.regions.size(), 3u);
  const Region& band = m.regions[std::size_t(m.region_at_cell(10, 30))];
  EXPECT_EQ(band.boundaries.size(), 2u);
  EXPECT_EQ(count_cycles(band, BoundaryCycle::Kind::wrap), 2u);
  EXPECT_EQ(band.cells, std::size_t(24 * 64));
  // Lowest wrap cycle first.
  const Segment& first = m.segments[std::size_t(band.boundaries[0].uses[0].segment)];
  EXPECT_EQ(first.points[0].y(), 20.0);
}

TEST(Regions, NestedLoops) {
  LineSet s = lines_on_grid({square("face", 10, 10, 54, 54), square("eye", 20, 30, 30, 40)});
  s.regions.push_back({Vec2(25, 35), "eye", std::nullopt, std::nullopt, RegionRole::hole, std::nullopt});
  s.regions.push_back({Vec2(40, 20), "cheek", 3.0, 0.2, std::nullopt, 9});
  const RegionMap m = decompose_regions(s);
  expect_consistent(m);
  ASSERT_EQ(m.regions.size(), 3u);
  const Region* face = m.find_region("cheek");
  const Region* eye = m.find_region("eye");
  ASSERT_TRUE(face && eye);
  EXPECT_EQ(eye->role, RegionRole::hole);
  EXPECT_EQ(face->role, RegionRole::mesh);
  EXPECT_EQ(face->target_edge_mm, 3.0);
  EXPECT_EQ(face->seed, 9u);
  EXPECT_EQ(eye->target_edge_mm, s.defaults.target_edge_mm);
  ASSERT_EQ(face->boundaries.size(), 2u);
  EXPECT_EQ(face->boundaries[0].kind, BoundaryCycle::Kind::outer);
  EXPECT_EQ(face->boundaries[1].kind, BoundaryCycle::Kind::inner);
  EXPECT_EQ(eye->cells, std::size_t(10 * 10));
  EXPECT_EQ(face->cells, std::size_t(44 * 44 - 100));
  EXPECT_TRUE(m.diagnostics.empty());
}

TEST(Regions, HandDrawnTJunctionsSnap) {
  // The dividing line stops 1.2 units short of the square's side and overshoots the other by 0.8.
  const RegionMap m = decompose_regions(
      lines_on_grid({square("outline", 10, 10, 50, 50), open_line("divider", {{11.2, 30}, {50.8, 30}})}));
  expect_consistent(m);
  EXPECT_EQ(m.regions.size(), 3u);
  const auto snapped = std::count_if(m.diagnostics.begin(), m.diagnostics.end(), [](const Diagnostic& d) {
    return d.code == Diagnostic::Code::snapped_endpoint;
  });
  EXPECT_EQ(snapped, 2);
  EXPECT_EQ(m.regions[std::size_t(m.region_at_cell(30, 20))].internal_segments.size(), 0u);
}

TEST(Regions, AShortStrokeIsNotSnappedOntoItself) {
  const RegionMap m = decompose_regions(lines_on_grid({open_line("tick", {{20, 20}, {21, 20}})}));
  expect_consistent(m);
  EXPECT_TRUE(m.diagnostics.empty());
  ASSERT_EQ(m.regions.size(), 1u);
  EXPECT_EQ(m.regions[0].internal_segments.size(), 1u);  // the stroke is still there, inside the band
  // A stroke of three points whose ends nearly meet is closed, and says so.
  const RegionMap c =
      decompose_regions(lines_on_grid({open_line("hook", {{20, 20}, {30, 20}, {25, 28}, {21, 20.5}})}));
  expect_consistent(c);
  EXPECT_EQ(c.regions.size(), 2u);
  ASSERT_EQ(c.diagnostics.size(), 1u);
  EXPECT_EQ(c.diagnostics[0].code, Diagnostic::Code::snapped_endpoint);
}

// What an end is not snapped onto. Count of snapped-endpoint warnings in a map.
std::size_t snaps(const RegionMap& m) {
  return std::size_t(std::count_if(m.diagnostics.begin(), m.diagnostics.end(), [](const Diagnostic& d) {
    return d.code == Diagnostic::Code::snapped_endpoint;
  }));
}

TEST(Regions, AnEndIsNotSnappedOntoItsOwnWiggles) {
  // A zig-zag of 0.25-column steps, 4 rows high: its ends are within reach of its own pieces all along.
  std::vector<Vec2> zig;
  for (int k = 0; k < 40; ++k) zig.emplace_back(20 + 0.25 * k, k % 2 == 0 ? 30.0 : 34.0);
  const RegionMap z = decompose_regions(lines_on_grid({open_line("zig", zig)}));
  expect_consistent(z);
  EXPECT_EQ(snaps(z), 0U);
  // A V of three points whose ends are 0.4 apart stays a V, not a loop folded onto one stroke.
  const RegionMap v =
      decompose_regions(lines_on_grid({open_line("vee", {{30, 30}, {30.2, 34}, {30.4, 30}})}));
  expect_consistent(v);
  EXPECT_EQ(snaps(v), 0U);
  ASSERT_EQ(v.regions.size(), 1U);
  ASSERT_EQ(count_kind(v, SegmentKind::line), 1U);
  for (const Segment& seg : v.segments) {
    if (seg.kind == SegmentKind::line) {
      EXPECT_EQ(seg.points.size(), 3U);
    }
  }
}

TEST(Regions, RingsHalfARowApartAreNotPinchedTogether) {
  // Four rings around the cylinder half a row apart near the bottom, each written 0 to n_angle: their
  // ends meet as drawn and are within 2 units of each other's, which must not move them.
  std::vector<AnimationLine> rings;
  for (int r = 0; r < 4; ++r) {
    const double v = 0.5 * (r + 1);
    rings.push_back(open_line("r" + std::to_string(r), {{0, v}, {32, v}, {64, v}}));
  }
  const RegionMap m = decompose_regions(lines_on_grid(rings));
  expect_consistent(m);
  EXPECT_EQ(snaps(m), 0U);
  EXPECT_EQ(m.regions.size(), 5U);
  for (const Segment& seg : m.segments) {
    for (const Vec2& p : seg.points) EXPECT_TRUE(std::abs(2 * p.y() - std::round(2 * p.y())) < 1e-9) << p.y();
  }
}

TEST(Regions, AnEndOnABorderRowStaysOnItOnAGridOfTwoRows) {
  LineSet set = lines_on_grid({open_line("diagonal", {{5, 0}, {12, 1}})}, 32);
  set.n_height = 2;
  const RegionMap m = decompose_regions(set);
  expect_consistent(m);
  EXPECT_EQ(snaps(m), 0U);
  ASSERT_EQ(count_kind(m, SegmentKind::line), 1U);
  for (const Segment& seg : m.segments) {
    if (seg.kind != SegmentKind::line) continue;
    const Vec2 low = seg.points.front().y() < seg.points.back().y() ? seg.points.front() : seg.points.back();
    EXPECT_NEAR(std::fmod(low.x() + 32, 32), 5.0, 1e-9) << "the line keeps its slope";
  }
}

TEST(Regions, DiagnosticsNameTheProblem) {
  LineSet s = lines_on_grid({square("a", 10, 10, 30, 30), open_line("dup", {{40, 5}, {40, 5}, {40, 60}}),
                             open_line("copy", {{40, 5}, {40, 60}}), open_line("bad", {{1, 2}, {3, 99}})});
  s.regions.push_back({Vec2(20, 20), "first", {}, {}, {}, {}});
  s.regions.push_back({Vec2(25, 25), "second", {}, {}, {}, {}});
  s.regions.push_back({Vec2(10, 20), "on-line", {}, {}, {}, {}});
  const RegionMap m = decompose_regions(s);
  auto find = [&](Diagnostic::Code c) -> const Diagnostic* {
    for (const auto& d : m.diagnostics) {
      if (d.code == c) return &d;
    }
    return nullptr;
  };
  ASSERT_TRUE(find(Diagnostic::Code::zero_length_piece));
  EXPECT_NE(find(Diagnostic::Code::zero_length_piece)->message.find("line \"dup\" repeats a point 1 time"),
            std::string::npos);
  ASSERT_TRUE(find(Diagnostic::Code::overlapping_lines));
  EXPECT_NE(find(Diagnostic::Code::overlapping_lines)->message.find("\"dup\", \"copy\""), std::string::npos);
  ASSERT_TRUE(find(Diagnostic::Code::line_outside));
  EXPECT_EQ(find(Diagnostic::Code::line_outside)->severity, Diagnostic::Severity::error);
  EXPECT_TRUE(m.has_errors());
  ASSERT_TRUE(find(Diagnostic::Code::duplicate_label));
  EXPECT_NE(find(Diagnostic::Code::duplicate_label)
                ->message.find("label \"second\" is in the same region as label \"first\""),
            std::string::npos);
  ASSERT_TRUE(find(Diagnostic::Code::label_outside));
  EXPECT_NE(find(Diagnostic::Code::label_outside)->message.find("\"on-line\""), std::string::npos);
  expect_consistent(m);
}

TEST(Regions, RefusesALineSetOfAnotherGrid) {
  const ScanGrid g(128, 64);
  EXPECT_THROW(decompose_regions(lines_on_grid({}), &g), ArgumentError);
}

TEST(Regions, MeasuresOnTheSurface) {
  // A cylinder of radius 100 mm, 1 mm rows: a 16 x 20 cell patch has an exactly known area and perimeter.
  GridMetadata meta;
  meta.height_step_mm = 1.0;
  const auto cyl = AnalyticSurface::cylinder(100.0, 64, 64, meta);
  const ScanGrid g = cyl.sample();
  const GridSurface surf(g);
  LineSet s = lines_on_grid({square("patch", 8, 20, 24, 40)});
  s.defaults.target_edge_mm = 4.0;
  const RegionMap m = decompose_regions(s, &g, &surf);
  expect_consistent(m);
  const Region& r = m.regions[std::size_t(m.region_at_cell(16, 30))];
  const double arc = 100.0 * 2 * 3.141592653589793 / 64;  // mm per angle step
  // Two arcs of 16 angle steps and two 20 mm verticals, measured along the surface to 0.05 mm.
  EXPECT_NEAR(r.boundary_length_mm, 2 * (16 * arc + 20.0), 0.05);
  EXPECT_NEAR(r.area_mm2, 16 * 20 * arc * 1.0, 1e-6);  // cells times the area element
  EXPECT_FALSE(m.has_errors());
}

TEST(Regions, CloseSegmentsAndSmallRegionsAreReported) {
  GridMetadata meta;
  meta.height_step_mm = 1.0;
  const auto cyl = AnalyticSurface::cylinder(100.0, 64, 64, meta);
  const ScanGrid g = cyl.sample();
  const GridSurface surf(g);
  LineSet s =
      lines_on_grid({open_line("upper", {{0, 30}, {64, 30}}), open_line("lower", {{0, 32.5}, {64, 32.5}})});
  s.defaults.target_edge_mm = 6.0;
  const RegionMap m = decompose_regions(s, &g, &surf);
  bool close = false, small = false;
  for (const auto& d : m.diagnostics) {
    close |=
        d.code == Diagnostic::Code::close_segments && d.message.find("within 2.50 mm") != std::string::npos;
    small |= d.code == Diagnostic::Code::small_region;
  }
  EXPECT_TRUE(close);
  EXPECT_FALSE(small);  // the thin band is long: 64 cells around, 2.5 mm high, about 1570 mm^2
  LineSet t = lines_on_grid({square("speck", 30, 30, 31, 31)});
  t.defaults.target_edge_mm = 6.0;
  const RegionMap n = decompose_regions(t, &g, &surf);
  small = false;
  for (const auto& d : n.diagnostics) small |= d.code == Diagnostic::Code::small_region;
  EXPECT_TRUE(small);
}

TEST(Regions, VoidAreasBecomeRegions) {
  GridMetadata meta;
  ScanGrid g = AnalyticSurface::cylinder(80.0, 64, 64, meta).sample();
  for (int iv = 50; iv < 64; ++iv) {
    for (int iu = 0; iu < 64; ++iu) g.set_void(iu, iv);  // the top rows: nothing was hit
  }
  for (int iv = 10; iv < 20; ++iv) {
    for (int iu = 30; iu < 40; ++iu) g.set_void(iu, iv);  // a hole of 100 cells
  }
  g.set_void(5, 5);  // a single void cell stays inside its region
  const GridSurface surf(g);
  const RegionMap m = decompose_regions(lines_on_grid({}), &g, &surf);
  expect_consistent(m);
  std::size_t voids = 0;
  for (const auto& r : m.regions) voids += r.is_void;
  EXPECT_EQ(voids, 2u);
  EXPECT_EQ(m.regions.size(), 3u);
  EXPECT_TRUE(m.regions[std::size_t(m.region_at_cell(35, 15))].is_void);
  EXPECT_TRUE(m.regions[std::size_t(m.region_at_cell(10, 60))].is_void);
  EXPECT_FALSE(m.regions[std::size_t(m.region_at_cell(5, 5))].is_void);
  EXPECT_EQ(m.regions[std::size_t(m.region_at_cell(35, 15))].role, RegionRole::hole);
  EXPECT_GE(count_kind(m, SegmentKind::void_edge), 2u);
}

// Where a line crosses the mouth of a notch in a void's edge (a real scan's voids follow its cells), the
// notch beyond the line is a region of its own between the line and the void, a few mm^2: unnamed, it is
// left open with the void and the operator told so; named by a label, it is meshed as drawn.
TEST(Regions, ASliverBetweenALineAndAVoidIsLeftOpenWithTheVoidUnlessNamed) {
  GridMetadata meta;
  ScanGrid g = AnalyticSurface::cylinder(80.0, 256, 64, meta).sample();  // cells 1.96 mm wide
  for (int iv = 10; iv < 20; ++iv)
    for (int iu = 120; iu < 136; ++iu)
      if (!(iv < 13 && (iu == 127 || iu == 128))) g.set_void(iu, iv);  // a notch 2 cells wide, 3 rows up
  const GridSurface surf(g);
  LineSet set;
  set.n_angle = 256;
  set.n_height = 64;
  set.defaults.target_edge_mm = 6.0;
  set.lines = {square("brow", 100, 10.6, 156, 40)};
  const auto notch_of = [&](const RegionMap& m) -> const Region& {
    return m.regions[std::size_t(m.region_at_cell(127, 11))];
  };
  const RegionMap m = decompose_regions(set, &g, &surf);
  expect_consistent(m);
  const Region& notch = notch_of(m);
  EXPECT_FALSE(notch.is_void);
  EXPECT_EQ(notch.role, RegionRole::hole);
  EXPECT_FALSE(notch.meshed());
  EXPECT_LT(notch.area_mm2, std::sqrt(3.0) / 4 * 36);
  std::vector<std::string> said;
  for (const auto& d : m.diagnostics)
    if (d.code == Diagnostic::Code::small_region && d.regions == std::vector<int>{notch.id})
      said.push_back(d.message);
  ASSERT_EQ(said.size(), 1U);
  EXPECT_NE(said[0].find("region \"" + notch.name + "\" beside the void"), std::string::npos) << said[0];
  EXPECT_NE(said[0].find("it is left open with the void (name it with a label to mesh it)"),
            std::string::npos)
      << said[0];
  // The regions beside it are meshed as ever.
  EXPECT_TRUE(m.regions[std::size_t(m.region_at_cell(110, 30))].meshed());
  EXPECT_TRUE(m.regions[std::size_t(m.region_at_cell(110, 5))].meshed());
  // Named, the operator's region is meshed as drawn.
  set.regions.push_back({Vec2(127.2, 11.0), "notch", std::nullopt, std::nullopt, std::nullopt, std::nullopt});
  const RegionMap named = decompose_regions(set, &g, &surf);
  EXPECT_EQ(notch_of(named).name, "notch");
  EXPECT_TRUE(notch_of(named).meshed());
}

// A line that runs just inside a void's edge cuts a sliver off the void thinner than a row: it holds no
// sample to say it is off the surface, and meshed, its boundary chords crossed (a real scan's demo had
// thirteen such). It is a void like the rest.
TEST(Regions, ASliverOfAVoidCutOffByALineIsAVoidToo) {
  ScanGrid g = cylinder_with_void(20);
  const GridSurface surf(g);
  LineSet set;
  set.n_angle = 256;
  set.n_height = 64;
  set.lines = {square("brow", 100, 9.4, 156, 40)};
  const RegionMap m = decompose_regions(set, &g, &surf);
  expect_consistent(m);
  std::vector<int> meshed;
  for (const Region& r : m.regions)
    if (r.meshed()) meshed.push_back(r.id);
  std::vector<int> expected = {m.region_at_cell(110, 5), m.region_at_cell(110, 30)};
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(meshed, expected) << "only the surface outside the square and inside it";
  std::size_t voids = 0;
  for (const Region& r : m.regions) voids += r.is_void;
  EXPECT_EQ(voids, m.regions.size() - 2);
}

// Lines drawn in a void where they meet no sample: a thin loop inside the void's first row of cells, and the
// strip between two lines there. Neither holds a sample nor has a void edge; their lines run where the scan
// has no surface, so they are voids (meshed, their boundary chords crossed). A loop of the same size on the
// surface is not.
TEST(Regions, ARegionOfLinesWhereTheScanHasNoSurfaceIsAVoid) {
  ScanGrid g = cylinder_with_void(20);
  const GridSurface surf(g);
  LineSet set;
  set.n_angle = 256;
  set.n_height = 64;
  set.lines = {loop("in-void", {{122.2, 9.2}, {133.8, 9.2}, {133.8, 9.45}, {122.2, 9.45}}),
               loop("on-surface", {{60.2, 30.2}, {71.8, 30.2}, {71.8, 30.45}, {60.2, 30.45}}),
               loop("strip", {{124.3, 12.2}, {131.7, 12.2}, {131.7, 14.8}, {124.3, 14.8}}),
               loop("strip-in", {{124.6, 12.4}, {131.4, 12.4}, {131.4, 14.6}, {124.6, 14.6}})};
  const RegionMap m = decompose_regions(set, &g, &surf);
  expect_consistent(m);
  // Each loop runs counter-clockwise: what it encloses is on its left.
  const auto inside = [&](int line) -> const Region& {
    for (const Segment& seg : m.segments)
      if (seg.kind == SegmentKind::line && seg.lines == std::vector<int>{line})
        return m.regions[std::size_t(seg.left_region)];
    throw std::logic_error("no segment of the line");
  };
  const Region& in_void = inside(0);
  EXPECT_TRUE(in_void.is_void) << in_void.name;
  EXPECT_FALSE(in_void.meshed());
  const Region& ring = inside(2);
  EXPECT_TRUE(ring.is_void) << ring.name;
  const Region& core = inside(3);
  EXPECT_TRUE(core.is_void) << core.name << ": it holds void samples";
  const Region& on_surface = inside(1);
  EXPECT_FALSE(on_surface.is_void);
  EXPECT_TRUE(on_surface.meshed());
}

// A sliver of surface in the corner of two voids, along the last valid column and the last valid row: it
// holds no sample, and most of its boundary runs on the edges of the voids' quads. The surface is still
// defined there (on the edge of the valid quads beside them), so it is surface, not void.
TEST(Regions, ASliverAlongTheLastValidColumnAndRowIsNotAVoid) {
  ScanGrid g = cylinder_with_void(50);
  for (int iv = 30; iv < 50; ++iv)
    for (int iu = 100; iu < 120; ++iu) g.set_void(iu, iv);
  const GridSurface surf(g);
  LineSet set;
  set.n_angle = 256;
  set.n_height = 64;
  set.lines = {loop("sliver", {{119.0, 12.0}, {119.0, 29.0}, {118.6, 29.0}})};
  const RegionMap m = decompose_regions(set, &g, &surf);
  expect_consistent(m);
  const Segment* seg = nullptr;
  for (const Segment& s : m.segments)
    if (s.kind == SegmentKind::line) seg = &s;
  ASSERT_NE(seg, nullptr);
  const Region& sliver = m.regions[std::size_t(seg->left_region)];
  EXPECT_FALSE(sliver.is_void) << sliver.name;
}

// A line drawn where the scan has no surface (the top rows above a head) shapes no edge: it is said, naming
// the line. A line across the surface, or one that only crosses the void, is not.
TEST(Regions, ALineWhollyInAVoidIsReported) {
  GridMetadata meta;
  ScanGrid g = AnalyticSurface::cylinder(80.0, 64, 64, meta).sample();
  for (int iv = 50; iv < 64; ++iv) {
    for (int iu = 0; iu < 64; ++iu) g.set_void(iu, iv);
  }
  const GridSurface surf(g);
  const RegionMap m = decompose_regions(
      lines_on_grid({open_line("top", {{10, 60}, {40, 60}}), open_line("across", {{20, 10}, {20, 63}}),
                     open_line("low", {{5, 20}, {50, 20}})}),
      &g, &surf);
  expect_consistent(m);
  std::vector<std::string> said;
  for (const auto& d : m.diagnostics) {
    if (d.code != Diagnostic::Code::line_in_void) continue;
    said.push_back(d.message);
    EXPECT_EQ(d.severity, Diagnostic::Severity::warning);
    EXPECT_EQ(d.lines, std::vector<int>{0});
    EXPECT_FALSE(d.segments.empty());
  }
  ASSERT_EQ(said.size(), 1U);
  EXPECT_EQ(
      said[0],
      "line \"top\" lies in a void area of the scan over its whole length, where there is no surface: it "
      "shapes no edge of the mesh");
  EXPECT_STREQ(to_string(Diagnostic::Code::line_in_void), "line-in-void");
}

// A piece drawn across the seam the short way (60 -> 3 on 64 columns) runs the long way round, as the line
// format says; it is kept as drawn and said, with the u that crosses. A long piece drawn on purpose, and a
// seam crossing written past n_angle, are not.
TEST(Regions, APieceDrawnTheWrongWayAcrossTheSeamIsReported) {
  const RegionMap m = decompose_regions(lines_on_grid(
      {open_line("wrong", {{50, 10}, {60, 10}, {3, 10}}), open_line("long", {{2, 30}, {40, 30}}),
       open_line("right", {{58, 50}, {70, 50}}), open_line("ring", {{0, 40}, {64, 40}})}));
  expect_consistent(m);
  std::vector<Diagnostic> said;
  for (const auto& d : m.diagnostics) {
    if (d.code == Diagnostic::Code::long_way_round) said.push_back(d);
  }
  ASSERT_EQ(said.size(), 1U);
  EXPECT_EQ(said[0].severity, Diagnostic::Severity::warning);
  EXPECT_EQ(said[0].lines, std::vector<int>{0});
  EXPECT_EQ(said[0].message,
            "line \"wrong\": its piece from u = 60 to u = 3 (v = 10) runs 57 columns, the long way round the "
            "scan; to cross the seam there instead, write the second point as u = 67");
  EXPECT_STREQ(to_string(Diagnostic::Code::long_way_round), "long-way-round");
}

TEST(Regions, DeterministicAndIndependentOfLineOrder) {
  const auto a =
      decompose_regions(lines_on_grid({square("s", 10, 10, 50, 50), open_line("v", {{30, 0}, {30, 63}})}));
  const auto b =
      decompose_regions(lines_on_grid({open_line("v", {{30, 0}, {30, 63}}), square("s", 10, 10, 50, 50)}));
  EXPECT_EQ(a.regions.size(), b.regions.size());
  EXPECT_EQ(a.segments.size(), b.segments.size());
  std::vector<std::size_t> ca, cb;
  for (const auto& r : a.regions) ca.push_back(r.cells);
  for (const auto& r : b.regions) cb.push_back(r.cells);
  std::sort(ca.begin(), ca.end());
  std::sort(cb.begin(), cb.end());
  EXPECT_EQ(ca, cb);
  const auto again =
      decompose_regions(lines_on_grid({square("s", 10, 10, 50, 50), open_line("v", {{30, 0}, {30, 63}})}));
  EXPECT_EQ(again.cell_region, a.cell_region);
}

}  // namespace
}  // namespace scanmesh::meshing

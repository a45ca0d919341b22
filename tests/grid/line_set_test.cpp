#include "scanmesh/grid/line_set.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "scanmesh/base/error.hpp"
#include "test_grids.hpp"

namespace scanmesh {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_line_set(text, "lines.json");
  } catch (const FileError& e) {
    return e.what();
  }
  return "no error";
}

const std::string kGood = R"({
  "format": "scanmesh-lines", "version": 1, "grid": {"n_angle": 512, "n_height": 512},
  "lines": [
    {"id": "mouth", "name": "Mouth", "closed": true, "points": [[250, 100], [262, 100], [256, 110]]},
    {"id": "seam-crosser", "points": [[500.5, 10], [520, 12.25]]}
  ]})";

TEST(LineSet, ParsesTheDocumentedForm) {
  const LineSet s = parse_line_set(kGood, "x");
  EXPECT_EQ(s.n_angle, 512);
  ASSERT_EQ(s.lines.size(), 2u);
  EXPECT_EQ(s.lines[0].id, "mouth");
  EXPECT_EQ(s.lines[0].name, "Mouth");
  EXPECT_TRUE(s.lines[0].closed);
  EXPECT_EQ(s.lines[0].points.size(), 3u);
  EXPECT_FALSE(s.lines[1].closed);
  EXPECT_EQ(s.lines[1].points[1], Vec2(520, 12.25));  // unwrapped across the seam, kept as written
  EXPECT_EQ(s.find("seam-crosser"), &s.lines[1]);
  EXPECT_EQ(s.find("nose"), nullptr);
}

TEST(LineSet, RoundTripsThroughText) {
  const LineSet s = parse_line_set(kGood, "x");
  EXPECT_EQ(parse_line_set(format_line_set(s), "y"), s);
  const auto dir = testing::temp_dir("lines");
  save_line_set(s, dir / "l.json");
  EXPECT_EQ(load_line_set(dir / "l.json"), s);
}

TEST(LineSet, ErrorsNameTheLocation) {
  auto with_line = [](const std::string& line) {
    return R"({"format":"scanmesh-lines","version":1,"grid":{"n_angle":512,"n_height":512},"lines":[)" +
           line + "]}";
  };
  EXPECT_EQ(error_of("{"), error_of("{"));  // deterministic
  EXPECT_NE(error_of("{").find("lines.json: not valid JSON"), std::string::npos);
  EXPECT_NE(error_of("[]").find("top level must be a JSON object"), std::string::npos);
  // Two equal keys in one line would let the last silently win.
  EXPECT_EQ(error_of(with_line(R"({"id":"a","closed":false,"closed":true,"points":[[1,2],[3,4]]})")),
            R"(lines.json: key "closed" given twice in one object)");
  // A number past a double's range is named with where it stands: byte 122, the first character of the
  // number; the id holding the same text, in a string, is not taken for it.
  const std::string big = with_line(R"({"id":"1e400","points":[[21e4,60],[1e400,61]]})");
  EXPECT_EQ(big.rfind("1e400") + 1, 122U);
  EXPECT_NE(error_of(big).find("lines.json: not valid JSON: the number 1e400 at byte 122 is out of range"),
            std::string::npos)
      << error_of(big);
  EXPECT_NE(error_of(R"({"format":"other","version":1})").find("format: must be \"scanmesh-lines\""),
            std::string::npos);
  EXPECT_NE(error_of(R"({"format":"scanmesh-lines","version":7,"grid":{},"lines":[]})")
                .find("version: 7 is not supported"),
            std::string::npos);
  EXPECT_NE(
      error_of(
          R"({"format":"scanmesh-lines","version":1,"grid":{"n_angle":512,"n_height":512},"lines":[],"extra":1})")
          .find("unknown key \"extra\""),
      std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","points":[[1,2],[3,4]],"colour":"red"})"))
                .find("lines[0]: unknown key \"colour\""),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","points":[[1,2],[3,4]]},{"id":"a","points":[[1,2],[3,4]]})"))
                .find("lines[1].id: \"a\" is used by an earlier line"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","points":[[1,2],[3,600]]})"))
                .find("lines[0].points[1]: v = 600 is outside"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","points":[[1,2],[-600,6]]})"))
                .find("lines[0].points[1]: u = -600 is outside"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","closed":true,"points":[[1,2],[3,4]]})"))
                .find("a closed line needs at least 3 points, has 2"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a b","points":[[1,2],[3,4]]})")).find("lines[0].id: must be"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","points":[[1,2],[3]]})")).find("points[1]: must be a pair"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"id":"a","points":[[1,2],[3,4]],"closed":"yes"})"))
                .find("closed: must be true or false"),
            std::string::npos);
  EXPECT_NE(error_of(with_line(R"({"points":[[1,2],[3,4]]})")).find("lines[0]: missing key \"id\""),
            std::string::npos);
}

}  // namespace
}  // namespace scanmesh

namespace scanmesh {
namespace {

const std::string kVersion2 = R"({
  "format": "scanmesh-lines", "version": 2, "grid": {"n_angle": 512, "n_height": 512},
  "defaults": {"target_edge_mm": 8, "max_error_mm": 0.4, "role": "mesh", "seed": 3},
  "lines": [
    {"id": "brow", "bspline": {"degree": 3, "control_points": [[200, 300], [220, 320], [240, 320], [260, 300]]}},
    {"id": "eye", "closed": true, "bspline": {"control_points": [[300, 300], [310, 300], [305, 310]]}}
  ],
  "regions": [
    {"label": [305, 304], "name": "eye", "role": "hole"},
    {"label": [250, 100], "name": "mouth area", "target_edge_mm": 3.5, "max_error_mm": 0.1, "seed": 12}
  ]})";

TEST(LineSetV2, ReadsSplinesRegionsAndDefaults) {
  const LineSet s = parse_line_set(kVersion2, "v2.json");
  ASSERT_EQ(s.lines.size(), 2u);
  const AnimationLine& brow = s.lines[0];
  EXPECT_TRUE(brow.is_bspline());
  EXPECT_EQ(brow.control_points.size(), 4u);
  // A clamped open spline passes through its end control points.
  EXPECT_NEAR((brow.points.front() - Vec2(200, 300)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((brow.points.back() - Vec2(260, 300)).norm(), 0.0, 1e-12);
  for (std::size_t i = 1; i < brow.points.size(); ++i)
    EXPECT_LE((brow.points[i] - brow.points[i - 1]).norm(), 0.5 + 1e-9);
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_EQ(s.regions[0].role, RegionRole::hole);
  EXPECT_FALSE(s.regions[0].target_edge_mm.has_value());
  EXPECT_EQ(s.regions[1].target_edge_mm, 3.5);
  EXPECT_EQ(s.regions[1].seed, 12u);
  EXPECT_EQ(s.defaults.target_edge_mm, 8.0);
  EXPECT_EQ(s.defaults.seed, 3u);
  EXPECT_EQ(parse_line_set(format_line_set(s), "again"), s);
}

TEST(LineSetV2, SplineShapes) {
  // Uniform cubic B-spline of collinear, evenly spaced control points is the straight line through them.
  const auto open = sample_bspline({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}}, false, 0.1);
  for (const auto& p : open) EXPECT_NEAR(p.y(), 0.0, 1e-12);
  EXPECT_NEAR(open.back().x(), 4.0, 1e-12);
  // Closed on a square: symmetric, strictly inside the control polygon, never repeating its first sample.
  const auto closed = sample_bspline({{0, 0}, {10, 0}, {10, 10}, {0, 10}}, true, 0.25);
  for (const auto& p : closed) {
    EXPECT_GT(p.x(), 0.0);
    EXPECT_LT(p.x(), 10.0);
    EXPECT_NEAR((p - Vec2(5, 5)).norm(), (closed.front() - Vec2(5, 5)).norm(), 2.0);
  }
  EXPECT_GT((closed.back() - closed.front()).norm(), 0.0);
  // At a knot a uniform cubic B-spline sits at (P[i-1] + 4 P[i] + P[i+1]) / 6.
  EXPECT_NEAR((closed.front() - Vec2(10.0 / 6.0, 10.0 / 6.0)).norm(), 0.0, 1e-12);
  EXPECT_THROW(sample_bspline({{0, 0}, {1, 1}, {2, 2}}, false), ArgumentError);
  EXPECT_THROW(sample_bspline({{0, 0}, {1, 1}}, true), ArgumentError);
}

TEST(LineSetV2, RefusesSplinesThatWouldSampleWithoutBound) {
  // A few control points far apart would sample to millions of points: refused before sampling.
  std::string cps;
  for (int i = 0; i < 40; ++i)
    cps += fmt::format("{}[{}, {}]", i ? "," : "", (i % 2) * 16000 - 8000, (i % 3) * 8000);
  const std::string doc =
      R"({"format":"scanmesh-lines","version":2,"grid":{"n_angle":16384,"n_height":16384},"lines":[)"
      R"({"id":"bomb","bspline":{"control_points":[)" +
      cps + "]}}]}";
  EXPECT_NE(error_of(doc).find("lines[0].bspline: the B-spline would sample to more than"), std::string::npos)
      << error_of(doc);
  EXPECT_THROW(sample_bspline({{0, 0}, {1e6, 0}, {0, 1e6}, {1e6, 1e6}}, false, 0.5, 1000), ArgumentError);
}

TEST(LineSetV2, NumbersBeyondDoubleAreAFileError) {
  const std::string doc = R"({"format":"scanmesh-lines","version":2,"grid":{"n_angle":8,"n_height":8},)"
                          R"("lines":[{"id":"a","points":[[1,2],[3,1e999]]}]})";
  EXPECT_EQ(error_of(doc).rfind("lines.json: not ", 0), 0u) << error_of(doc);
}

TEST(LineSetV2, VersionOneStillReadsAndRefusesNewKeys) {
  const std::string v1 = R"({"format":"scanmesh-lines","version":1,"grid":{"n_angle":8,"n_height":8},)"
                         R"("lines":[{"id":"a","points":[[1,1],[2,2]]}]})";
  const LineSet s = parse_line_set(v1, "v1.json");
  EXPECT_EQ(s.lines.size(), 1u);
  EXPECT_TRUE(s.regions.empty());
  EXPECT_EQ(s.defaults, RegionDefaults{});
  const std::string v1_regions =
      R"({"format":"scanmesh-lines","version":1,"grid":{"n_angle":8,"n_height":8},)"
      R"("lines":[],"regions":[]})";
  EXPECT_NE(error_of(v1_regions).find("unknown key \"regions\""), std::string::npos);
}

TEST(LineSetV2, ErrorsNameTheLocation) {
  auto doc = [](const std::string& lines, const std::string& regions) {
    return R"({"format":"scanmesh-lines","version":2,"grid":{"n_angle":512,"n_height":512},"lines":[)" +
           lines + R"(],"regions":[)" + regions + "]}";
  };
  EXPECT_NE(error_of(doc(R"({"id":"a","bspline":{"control_points":[[1,2],[3,4],[5,6]]}})", ""))
                .find("lines[0].bspline.control_points: an open B-spline needs at least 4 points, has 3"),
            std::string::npos);
  EXPECT_NE(
      error_of(doc(R"({"id":"a","bspline":{"degree":2,"control_points":[[1,2],[3,4],[5,6],[7,8]]}})", ""))
          .find("only cubic"),
      std::string::npos);
  EXPECT_NE(
      error_of(doc(R"({"id":"a","points":[[1,2],[3,4]],"bspline":{}})", "")).find("needs exactly one of"),
      std::string::npos);
  EXPECT_NE(error_of(doc(R"({"id":"a"})", "")).find("needs exactly one of"), std::string::npos);
  EXPECT_NE(
      error_of(doc("", R"({"label":[1,2],"role":"mouth"})")).find("regions[0].role: \"mouth\" is not a role"),
      std::string::npos);
  EXPECT_NE(error_of(doc("", R"({"label":[1,2],"target_edge_mm":-3})"))
                .find("regions[0].target_edge_mm: must be a positive"),
            std::string::npos);
  EXPECT_NE(error_of(doc("", R"({"label":[1,2],"target_edge_mm":1e300})"))
                .find("regions[0].target_edge_mm: must be from 0.001 to 1000 mm, got 1e+300"),
            std::string::npos);
  EXPECT_NE(error_of(doc("", R"({"label":[1,2],"target_edge_mm":1e-300})"))
                .find("regions[0].target_edge_mm: must be from 0.001 to 1000 mm, got 1e-300"),
            std::string::npos);
  EXPECT_NE(error_of(doc("", R"({"label":[1,900]})")).find("regions[0].label: v = 900 is outside"),
            std::string::npos);
  EXPECT_NE(error_of(doc("", R"({"name":"x"})")).find("regions[0]: missing key \"label\""),
            std::string::npos);
  EXPECT_NE(error_of(doc("", R"({"label":[1,2],"seed":-1})"))
                .find("regions[0].seed: must be a non-negative integer"),
            std::string::npos);
}

}  // namespace
}  // namespace scanmesh

#include "scanmesh/grid/line_set.hpp"

#include <gtest/gtest.h>

#include "scanmesh/grid/error.hpp"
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

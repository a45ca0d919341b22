// The calibration file: what is written reads back the same, and every bad field is named.
#include "scanmesh/acquisition/calibration_file.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <filesystem>

#include "scanmesh/base/error.hpp"

namespace scanmesh::acquisition {
namespace {

CalibrationFile sample() {
  CalibrationFile f;
  f.device = "scanmesh-sim head 0001";
  f.created = "2026-12-24T16:00:00Z";
  CameraCalibration c;
  c.intrinsics = {1280, 1024, 1800.5, 1801.25, 640.5, 511.75, {-0.12, 0.05, 0.001, -0.0005, 0.01}};
  c.rms_px = 0.21;
  c.views = 14;
  c.pattern = {9, 6, 20};
  c.verdict = Verdict::marginal;
  f.camera = c;
  return f;
}

TEST(CalibrationFile, WhatIsSavedLoadsBackTheSame) {
  const auto path = std::filesystem::temp_directory_path() / "scanmesh-calibration-test.json";
  save_calibration(sample(), path);
  const CalibrationFile back = load_calibration(path);
  EXPECT_EQ(back.version, 1);
  EXPECT_EQ(back.device, "scanmesh-sim head 0001");
  EXPECT_EQ(back.created, "2026-12-24T16:00:00Z");
  ASSERT_TRUE(back.camera);
  EXPECT_EQ(back.camera->intrinsics.width, 1280);
  EXPECT_DOUBLE_EQ(back.camera->intrinsics.fy, 1801.25);
  EXPECT_DOUBLE_EQ(back.camera->intrinsics.distortion[3], -0.0005);
  EXPECT_EQ(back.camera->views, 14);
  EXPECT_EQ(back.camera->pattern.square_mm, 20);
  EXPECT_EQ(back.camera->verdict, Verdict::marginal);
  std::filesystem::remove(path);
}

std::string problem_of(const std::string& text) {
  try {
    parse_calibration(text, "cal.json");
  } catch (const FileError& e) {
    return e.problem();
  }
  return "accepted";
}

TEST(CalibrationFile, BadFilesAreRefusedNamingTheField) {
  const std::string head =
      R"({"format": "scanmesh-calibration", "version": 1, "device": "", "created": "2026-12-24T16:05:09Z")";
  EXPECT_EQ(problem_of(head + "}"), "accepted");
  const auto created = [](const std::string& when) {
    return problem_of(R"({"format": "scanmesh-calibration", "version": 1, "device": "", "created": ")" +
                      when + "\"}");
  };
  EXPECT_EQ(created(""), "created: \"\" is not a UTC time as the scanner writes it (2026-12-24T16:05:09Z)");
  EXPECT_EQ(created("2026-02-29T10:00:00Z"),
            "created: \"2026-02-29T10:00:00Z\" is not a UTC time as the scanner writes it "
            "(2026-12-24T16:05:09Z)");
  EXPECT_EQ(created("2028-02-29T23:59:60Z"), "accepted") << "a leap day and a leap second";
  EXPECT_NE(created("2026-12-24 16:05:09").find("is not a UTC time"), std::string::npos);
  EXPECT_NE(created("2026-12-24T24:00:00Z").find("is not a UTC time"), std::string::npos);
  EXPECT_EQ(created(std::string(100, '9')),
            "created: is not a UTC time as the scanner writes it (2026-12-24T16:05:09Z)");
  EXPECT_EQ(created("2026\\n12"),
            "created: is not a UTC time as the scanner writes it (2026-12-24T16:05:09Z)")
      << "a control character is not echoed";
  EXPECT_NE(created("2026-06-15T10:17:60Z").find("is not a UTC time"), std::string::npos)
      << "a leap second ends a day";
  EXPECT_NE(created("0000-01-01T00:00:00Z").find("is not a UTC time"), std::string::npos);
  EXPECT_EQ(created("9999-12-31T23:59:59Z"), "accepted");
  EXPECT_EQ(problem_of(R"({"format": "other", "version": 1, "device": "", "created": ""})"),
            "format: is not \"scanmesh-calibration\": not a calibration file");
  EXPECT_EQ(problem_of(R"({"format": "scanmesh-calibration", "version": 7, "device": "", "created": ""})"),
            "version: 7 is newer than this scanmesh reads (1): update scanmesh");
  EXPECT_EQ(problem_of(head + R"(, "laser": {}})"), "unknown key \"laser\"");
  EXPECT_EQ(problem_of(head + R"(, "camera": {"width": 0}})"), "camera.width: 0 is outside 1..65535");
  const std::string camera =
      R"(, "camera": {"width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "rms_px": 0.2,
      "views": 10, "pattern": {"cols": 9, "rows": 6, "square_mm": 25}, "verdict": "good", "distortion": )";
  EXPECT_EQ(problem_of(head + camera + "[0, 0, 0, 0, 0]}}"), "accepted");
  EXPECT_EQ(problem_of(head + camera + "[0, 0, 0]}}"),
            "camera.distortion: must be 5 numbers: k1, k2, p1, p2, k3");
  EXPECT_EQ(problem_of(head + camera + R"([0, 0, "x", 0, 0]}})"),
            "camera.distortion[2]: must be a number of magnitude at most 1e4");
  EXPECT_EQ(problem_of("[1]"), "the top level must be a JSON object");
  const auto geometry = [&](double offset) {
    return problem_of(head + fmt::format(R"(, "geometry": {{"laser_normal": [1, 0, 0], "laser_offset_mm": {},
      "axis_point": [0, 0, 300], "axis_direction": [0, -1, 0], "angle_zero": [0, 0, -1],
      "carriage_direction": [0, -1, 0], "laser_residual_mm": 0.01, "turntable_residual_mm": 0.01,
      "carriage_residual_mm": 0.01, "verdict": "good"}}}})",
                                         offset));
  };
  EXPECT_EQ(geometry(-80), "accepted");
  EXPECT_EQ(
      geometry(0.2),
      "geometry.laser_offset_mm: 0.2 mm: the laser plane passes through the camera's centre, which then "
      "sees the sheet edge on and measures nothing; calibrate the scanner again (scanmesh calibrate "
      "all)");
  EXPECT_EQ(problem_of(head + camera + "[0, 0, 0, 0, 0]}, \"camera\": 1}"),
            "key \"camera\" given twice in one object");
}

}  // namespace
}  // namespace scanmesh::acquisition

// The calibration as the scanner runs it: every view captured through the drivers (axes moved, laser
// switched, frames grabbed from the head), the stages run on them, the file written; then the reference
// cylinder scanned with that calibration and nothing of the simulator's truth.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "scanmesh/app/calibration_operation.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::app {
namespace {

namespace fs = std::filesystem;

TEST(CalibrationRun, TheScannerCalibratesItselfAndThenScansTheCylinderWithinATenthOfAMillimetre) {
  const fs::path dir = fs::temp_directory_path() / ("scanmesh-calrun-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  sim::ScannerSimOptions o = sim::appliance_options("calibration-cylinder", 5);
  o.motion.time_scale = 20;
  drivers::DeviceConfig timing;
  timing.motion.heartbeat_ms = 50;
  timing.motion.watchdog_ms = 2000;
  timing.head.timeout_ms = 20000;  // a board frame takes seconds under the sanitizers
  const auto session = ScannerSession::open_simulator(std::make_unique<sim::ScannerSim>(o), timing);

  ScannerCalibrationRequest request;
  request.output = dir / "calibration.json";
  request.pictures = dir / "pictures";
  std::vector<std::string> asked;
  Progress progress;
  const ScannerCalibrationResult c = calibrate_scanner(
      *session, request, [&](const std::string& s) { asked.push_back(s); }, progress);
  std::printf(
      "  camera %s %.3f px; carriage %s %.4f mm; turntable %s %.4f mm; laser %s %.4f mm; %zu frames\n",
      std::string(to_string(c.camera.verdict)).c_str(), c.camera.rms_px,
      std::string(to_string(c.carriage.verdict)).c_str(), c.carriage.residual_mm,
      std::string(to_string(c.turntable.verdict)).c_str(), c.turntable.residual_mm,
      std::string(to_string(c.laser.verdict)).c_str(), c.laser.residual_mm, c.frames);
  for (const auto* r : {&c.carriage, &c.turntable, &c.laser})
    for (const auto& reason : r->reasons) std::printf("    %s: %s\n", r->stage.c_str(), reason.c_str());
  ASSERT_NE(c.verdict, acquisition::Verdict::failed);
  EXPECT_EQ(c.frames, 15u + 5 + 9 * 2 + 5 * 2);
  EXPECT_EQ(asked.size(), 15u + 3) << "each held pose, the board on the turntable, moved out, taken off";
  for (const char* name : {"camera", "carriage", "turntable", "laser"})
    EXPECT_TRUE(fs::exists(dir / "pictures" / (std::string(name) + ".png"))) << name;
  {
    // The laser picture marks each point found on the board by its distance from the fitted plane: nearly
    // all within 0.1 mm (green), and the strip below says how many.
    const Image laser = read_png(dir / "pictures" / "laser.png");
    EXPECT_EQ(laser.width, 640);
    std::size_t green = 0, red = 0;
    for (int y = 0; y < 512; ++y)
      for (int x = 0; x < laser.width; ++x) {
        const Rgb8 p = laser.at(x, y);
        green += p.g > 200 && p.r < 120 && p.b < 120;
        red += p.r > 230 && p.g < 90 && p.b < 90;
      }
    EXPECT_GT(green, 2000u) << "the laser points on the board are drawn";
    EXPECT_LT(red, green / 20) << "few points are off the plane";
  }
  EXPECT_FALSE(session->status().laser_emitting());
  const acquisition::CalibrationFile file = acquisition::load_calibration(request.output);
  EXPECT_EQ(file.device, c.device);
  ASSERT_TRUE(file.geometry.has_value());

  ScanRequest scan;
  scan.calibration = request.output;
  scan.output = dir / "cylinder.scan";
  scan.plan.n_angle = 64;
  scan.plan.texture_views = 4;
  (void)run_scan(*session, scan, progress);
  const ScanGrid grid = load_scan(scan.output);
  double sum = 0, worst = 0;
  std::size_t n = 0, cells = 0;
  for (int v = 0; v < grid.n_height(); ++v) {
    if (grid.height_at(v) < 2 || grid.height_at(v) > 198) continue;
    for (int u = 0; u < grid.n_angle(); ++u) {
      ++cells;
      if (!grid.valid(u, v)) continue;
      const double e = grid.radius(u, v) - 60.0;
      sum += e * e, worst = std::max(worst, std::abs(e)), ++n;
    }
  }
  const double rms = std::sqrt(sum / double(std::max<std::size_t>(n, 1)));
  std::printf(
      "  cylinder from the scanner's own calibration: %zu of %zu cells, radius rms %.4f mm, max %.4f mm\n", n,
      cells, rms, worst);
  EXPECT_GT(n, cells * 99 / 100);
  EXPECT_LT(rms, 0.1);
  EXPECT_LT(worst, 0.3);

  // One stage again, the others kept: the laser plane measured anew comes out where it was, everything else
  // is the base's exactly, and only the stage's frames are taken.
  const acquisition::CalibrationFile before = acquisition::load_calibration(request.output);
  ScannerCalibrationRequest again;
  again.output = dir / "laser-again.json";
  again.base = request.output;
  again.pictures = dir / "again";
  again.stages = {false, false, false, true};
  asked.clear();
  const ScannerCalibrationResult l = calibrate_scanner(
      *session, again, [&](const std::string& s) { asked.push_back(s); }, progress);
  ASSERT_NE(l.verdict, acquisition::Verdict::failed);
  EXPECT_EQ(l.kept, (std::vector<std::string>{"camera", "carriage", "turntable"}));
  EXPECT_EQ(l.frames, 9u * 2 + 5 * 2);
  EXPECT_EQ(asked.size(), 3u) << "the board stood up, moved out, taken off";
  EXPECT_TRUE(l.carriage.stage.empty() && l.turntable.stage.empty());
  EXPECT_EQ(l.laser.stage, "laser");
  EXPECT_TRUE(fs::exists(dir / "again" / "laser.png"));
  EXPECT_FALSE(fs::exists(dir / "again" / "turntable.png"));
  const acquisition::CalibrationFile after = acquisition::load_calibration(again.output);
  EXPECT_EQ(after.camera->intrinsics.fx, before.camera->intrinsics.fx);
  EXPECT_EQ(after.geometry->geometry.axis_point, before.geometry->geometry.axis_point);
  EXPECT_EQ(after.geometry->geometry.carriage_direction, before.geometry->geometry.carriage_direction);
  EXPECT_EQ(after.geometry->turntable_residual_mm, before.geometry->turntable_residual_mm);
  EXPECT_EQ(after.geometry->turntable_verdict, before.geometry->turntable_verdict);
  EXPECT_EQ(after.geometry->laser_verdict, l.laser.verdict) << "the stage run again is judged anew";
  const auto& n0 = before.geometry->geometry.laser_normal;
  const auto& n1 = after.geometry->geometry.laser_normal;
  const double angle_deg =
      std::acos(std::min(1.0, std::abs(n0.normalized().dot(n1.normalized())))) * 180 / std::numbers::pi;
  std::printf("  the laser plane again: %.4f degrees and %.4f mm from the first\n", angle_deg,
              std::abs(after.geometry->geometry.laser_offset_mm - before.geometry->geometry.laser_offset_mm));
  EXPECT_LT(angle_deg, 0.05);
  EXPECT_LT(std::abs(after.geometry->geometry.laser_offset_mm - before.geometry->geometry.laser_offset_mm),
            0.1);

  // The carriage again: the kept axis stays where the turns saw it (at their carriage height, 67 mm, in
  // the camera's frame), though the carriage that carries it down to 0 is measured anew.
  again.output = dir / "carriage-again.json";
  again.stages = {false, true, false, false};
  const ScannerCalibrationResult cr = calibrate_scanner(*session, again, {}, progress);
  ASSERT_NE(cr.verdict, acquisition::Verdict::failed);
  EXPECT_EQ(cr.frames, 5u);
  const acquisition::CalibrationFile moved = acquisition::load_calibration(again.output);
  const auto at_turns = [](const acquisition::CalibrationFile& cal) -> Eigen::Vector3d {
    return cal.geometry->geometry.axis_point - 67.0 * cal.geometry->geometry.carriage_direction;
  };
  EXPECT_LT((at_turns(moved) - at_turns(before)).norm(), 1e-9);
  EXPECT_NE(moved.geometry->geometry.carriage_direction, before.geometry->geometry.carriage_direction)
      << "the carriage was measured anew";
  EXPECT_EQ(moved.geometry->geometry.laser_normal, before.geometry->geometry.laser_normal);

  // The camera alone would leave every other stage measured through another camera: refused, as is a
  // single stage without a base.
  ScannerCalibrationRequest camera_only;
  camera_only.output = dir / "x.json";
  camera_only.stages = {true, false, false, false};
  try {
    (void)calibrate_scanner(*session, camera_only, {}, progress);
    ADD_FAILURE() << "a camera-only run was accepted";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("calibrate all stages (scanmesh calibrate all)"), std::string::npos);
  }
  ScannerCalibrationRequest no_base;
  no_base.output = dir / "none.json";
  no_base.stages = {false, false, true, false};
  try {
    (void)calibrate_scanner(*session, no_base, {}, progress);
    ADD_FAILURE() << "a turntable run without a base was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist: a run of single stages keeps the others"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(session->status().laser_emitting());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanmesh::app

// The calibration as the scanner runs it: every view captured through the drivers (axes moved, laser
// switched, frames grabbed from the head), the stages run on them, the file written; then the reference
// cylinder scanned with that calibration and nothing of the simulator's truth.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "scanmesh/app/calibration_operation.hpp"
#include "scanmesh/app/scan_operation.hpp"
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
  EXPECT_TRUE(fs::exists(dir / "pictures" / "camera.png"));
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
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanmesh::app

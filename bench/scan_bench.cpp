// The full scan as `scanmesh scan` runs it on the simulated appliance, against the simulated camera's
// renderer alone on the same frames (the reference: what the frames cost before any scanning is done),
// then the same scan with the machine at its own pace to check that the camera's frame rate, not the
// host, sets a profile turn's length. Issue 13's targets: a full 512-angle scan, rendering included,
// under 60 s; at time scale 1 with a 30 frames/s camera, a turn within 5 % of 512 / 30 s. One run of
// each (a scan takes a minute), no Google Benchmark harness; asserts nothing.
//
// The calibration is the simulator's true geometry, as in the scan tests, so that the scan alone is
// timed (`scanmesh calibrate all` takes about 45 s of its own).
#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>

#include "acquisition/true_geometry.hpp"
#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/acquisition/scan_journal.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/sim/appliance_scene.hpp"
#include "scanmesh/sim/motion_sim.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace {

using namespace scanmesh;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

const char* verdict(bool ok) { return ok ? "PASS" : "MISS"; }

struct Run {
  app::ScanResult result;
  double wall_s = 0;
};

/// `scanmesh scan` of the head on a simulated appliance whose machine time runs `time_scale` times the
/// wall clock, with the product's plan (512 columns, 16 texture views per pass).
Run scan_head(const fs::path& dir, double time_scale) {
  sim::ScannerSimOptions o = sim::appliance_options("head", 1);
  o.motion.time_scale = time_scale;
  drivers::DeviceConfig timing;  // as the demo opens its appliance
  timing.motion.heartbeat_ms = 50;
  timing.motion.watchdog_ms = 2000;
  timing.head.timeout_ms = 30000;
  auto session = app::ScannerSession::open_simulator(std::make_unique<sim::ScannerSim>(o), timing);
  const acquisition::CalibrationFile cal =
      acquisition::testing::true_calibration(app::head_identity_text(session->head().identity()));
  app::ScanRequest request;
  request.calibration = dir / "calibration.json";
  acquisition::save_calibration(cal, request.calibration);
  request.output = dir / fmt::format("head-x{:g}.scan", time_scale);
  fs::remove(request.output);
  fs::remove(acquisition::journal_path(request.output));
  Progress quiet;
  const auto t = Clock::now();
  Run run;
  run.result = app::run_scan(*session, request, quiet);
  run.wall_s = seconds_since(t);
  return run;
}

/// The renderer alone: the same frames the scan took (every column of every pass with the laser, the
/// texture views without), exposed one after another on a fresh scene.
double render_only(const acquisition::ScanPlan& plan) {
  const sim::HeadOptics optics = sim::HeadOptics::cls20();
  const sim::MachineConstants machine;
  sim::ApplianceScene scene("head", optics, machine.turntable_counts_per_rev, machine.carriage_counts_per_mm,
                            1);
  const double counts_per_column = double(machine.turntable_counts_per_rev) / plan.n_angle;
  const int every = plan.n_angle / plan.texture_views;
  std::uint32_t counter = 0;
  const auto t = Clock::now();
  for (const double carriage_mm : plan.carriage_mm) {
    for (int k = 0; k < plan.n_angle + plan.texture_views; ++k) {
      const bool laser = k < plan.n_angle;
      const double column = laser ? k + 0.5 : (k - plan.n_angle) * every + every / 2 + 0.5;
      sim::FrameRequest r;
      r.frame_counter = counter;
      r.trigger_counter = ++counter;
      r.laser_on = laser;
      r.width = std::uint16_t(optics.camera.width);
      r.height = std::uint16_t(optics.camera.height);
      r.turntable_counts = std::int32_t(std::lround(column * counts_per_column));
      r.carriage_counts = std::int32_t(std::lround(carriage_mm * machine.carriage_counts_per_mm));
      r.exposure_us = laser ? plan.exposure_us : plan.texture_exposure_us;
      const std::vector<std::uint8_t> pixels = scene.expose(r);
      if (pixels.empty()) std::abort();
    }
  }
  return seconds_since(t);
}

}  // namespace

int main() {
  const fs::path dir = fs::temp_directory_path() / fmt::format("scanmesh-bench-scan-{}", ::getpid());
  fs::create_directories(dir);
  std::printf("The head, 512 angles x 512 rows, as scanmesh scan takes it on the simulated appliance\n\n");

  const Run fast = scan_head(dir, 20);
  const app::ScanResult& r = fast.result;
  const double render_s = render_only(r.plan);
  std::printf("machine at 20x the wall clock (the demo's setting):\n");
  std::printf("  scan, rendering included    %7.1f s  (%zu frames, %zu passes; grid %.0f ms, save %.0f ms)\n",
              fast.wall_s, r.frames, r.plan.carriage_mm.size(), r.build_ms, r.save_ms);
  std::printf("  the renderer alone          %7.1f s  (the same frames, one after another)\n", render_s);
  std::printf("  ratio scan / renderer       %7.2f\n", fast.wall_s / render_s);
  std::printf("  %s  a full scan under 60 s: %.1f s\n\n", verdict(fast.wall_s < 60), fast.wall_s);

  const Run real = scan_head(dir, 1);
  const double ideal_turn = 512.0 / 30.0;
  std::printf("machine at its own pace (time scale 1), camera %.0f frames/s:\n", real.result.frame_rate);
  bool within = true;
  for (const app::TurnTiming& t : real.result.turns) {
    if (!t.laser) continue;
    // A turn's exposures span frames - 1 intervals; the turn itself one interval more.
    const double turn_s = t.exposure_span_s * t.frames / std::max(t.frames - 1, 1);
    within = within && std::abs(turn_s / ideal_turn - 1) <= 0.05;
    std::printf(
        "  pass %d profiles: %d frames at %.2f degrees/s, %.2f s of exposures by the head's clock; "
        "the turn %.2f s = %.3f x 512 / 30 s; frames received over %.1f s\n",
        t.pass + 1, t.frames, t.degrees_per_s, t.exposure_span_s, turn_s, turn_s / ideal_turn, t.wall_s);
  }
  std::printf(
      "  whole scan %.1f s (the simulated camera renders a frame in %.0f ms on this machine, a real "
      "one in 33 ms)\n",
      real.wall_s, 1000 * render_s / double(r.frames));
  std::printf("  %s  each profile turn within 5 %% of 512 / 30 s\n", verdict(within));
  fs::remove_all(dir);
  return 0;
}

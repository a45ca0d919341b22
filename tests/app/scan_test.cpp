// The scan as the CLI and the web server run it: the simulated appliance's head renders the figure at
// every position-compare pulse, the frames travel the head's TCP protocol, and the grid that comes out is
// measured against the figure's ground truth. The calibration here is the simulator's true geometry, so
// that these tests measure the scan alone (the calibration stages have their own tests).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <thread>

#include "acquisition/true_geometry.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/acquisition/scan_journal.hpp"
#include "scanmesh/app/calibration_operation.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/sim/figure_camera.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::app {
namespace {

namespace fs = std::filesystem;

struct ScanFixture {
  fs::path dir;
  std::unique_ptr<ScannerSession> session;
  ScanRequest request;
  bool colour_head = true;  ///< the simulated head's sensor (open() reads it)

  /// `columns`: fewer than the product's 512 keep the tests short (the rows are the product's).
  ScanFixture(const std::string& figure, const std::string& name, int columns = 128) {
    dir = fs::temp_directory_path() / ("scanmesh-scan-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    open(figure);
    const acquisition::CalibrationFile cal =
        acquisition::testing::true_calibration(head_identity_text(session->head().identity()));
    request.calibration = dir / "calibration.json";
    acquisition::save_calibration(cal, request.calibration);
    request.output = dir / (name + ".scan");
    request.plan.n_angle = columns;
    request.plan.texture_views = columns / 16;
  }
  /// A simulated appliance of its own, as a new process would start one. At the default `time_scale` the
  /// turns take a moment and the frames still render one by one.
  void open(const std::string& figure, double time_scale = 20) {
    session.reset();
    sim::ScannerSimOptions o = sim::appliance_options(figure, 7);
    o.motion.time_scale = time_scale;
    o.head.colour = colour_head;
    drivers::DeviceConfig timing;
    timing.motion.heartbeat_ms = 50;
    timing.motion.watchdog_ms = 2000;
    // The head figure's first frame builds its ray-tracing scene: seconds under the sanitizers. The
    // cylinder's is quick, and its fault tests wait out this timeout.
    timing.head.timeout_ms = figure == "head" ? 30000 : 5000;
    session = ScannerSession::open_simulator(std::make_unique<sim::ScannerSim>(o), timing);
  }
  ~ScanFixture() { fs::remove_all(dir); }
};

TEST(Scan, TheReferenceCylinderComesOutRoundWithinATenthOfAMillimetre) {
  ScanFixture f("calibration-cylinder", "cylinder", 64);
  Progress progress;
  const ScanResult r = run_scan(*f.session, f.request, progress);
  EXPECT_EQ(r.plan.carriage_mm.size(), 2u) << "the grid's 256 mm need two of the camera's views";
  EXPECT_EQ(r.frames, 2u * (64 + 4));
  const ScanGrid grid = load_scan(f.request.output);
  std::vector<double> errors;
  std::size_t cells = 0, valid = 0;
  for (int v = 0; v < grid.n_height(); ++v) {
    const double z = grid.height_at(v);
    if (z < 2 || z > 198) continue;  // the cylinder's rim: its top edge and the turntable
    for (int u = 0; u < grid.n_angle(); ++u) {
      ++cells;
      if (!grid.valid(u, v)) continue;
      ++valid;
      errors.push_back(grid.radius(u, v) - 60.0);
    }
  }
  double rms = 0, worst = 0;
  for (const double e : errors) rms += e * e, worst = std::max(worst, std::abs(e));
  rms = std::sqrt(rms / double(std::max<std::size_t>(errors.size(), 1)));
  std::printf(
      "  %zu of %zu cells valid; radius error rms %.4f mm, max %.4f mm; capture %.1f s, grid %.0f ms\n",
      valid, cells, rms, worst, r.capture_s, r.build_ms);
  EXPECT_EQ(valid, cells) << "the cylinder hides nothing from the camera or the laser";
  EXPECT_LT(rms, 0.1);
  EXPECT_LT(worst, 0.3);
  EXPECT_EQ(grid.metadata().device_id, r.device);
  EXPECT_FALSE(f.session->status().laser_emitting());
}

TEST(Scan, TheHeadMatchesTheIdealSamplerWhereBothSawIt) {
  ScanFixture f("head", "head");
  Progress progress;
  const ScanResult r = run_scan(*f.session, f.request, progress);
  const ScanGrid grid = load_scan(f.request.output);
  sim::IdealScanOptions ideal_options;
  ideal_options.n_angle = grid.n_angle();
  const ScanGrid ideal = sim::ideal_scan(sim::make_figure("head"), ideal_options);
  std::vector<double> diff;
  std::size_t both = 0, only_ideal = 0, only_scan = 0, neither = 0;
  double filled_error = 0;
  for (int v = 0; v < grid.n_height(); ++v)
    for (int u = 0; u < grid.n_angle(); ++u) {
      const bool a = grid.valid(u, v), b = ideal.valid(u, v);
      both += a && b, only_scan += a && !b, only_ideal += !a && b, neither += !a && !b;
      // Measured cells only; the filled ones are interpolated across what neither the laser nor the
      // camera reached, and counted apart.
      if (a && b && r.grid.filled[grid.index(u, v)] == 0)
        diff.push_back(std::abs(grid.radius(u, v) - ideal.radius(u, v)));
      filled_error += a && b && r.grid.filled[grid.index(u, v)] != 0
                          ? std::abs(grid.radius(u, v) - ideal.radius(u, v))
                          : 0.0;
    }
  std::sort(diff.begin(), diff.end());
  const double median = diff[diff.size() / 2], p95 = diff[diff.size() * 95 / 100];
  std::printf(
      "  cells valid in both %zu, only the ideal sampler %zu, only the scan %zu, neither %zu\n"
      "  |dr| median %.4f mm, 95th percentile %.4f mm; %zu voids left, largest %zu cells, %zu filled (mean "
      "|dr| %.3f mm)\n",
      both, only_ideal, only_scan, neither, median, p95, r.grid.large_voids, r.grid.largest_void,
      r.grid.filled_cells, filled_error / double(std::max<std::size_t>(r.grid.filled_cells, 1)));
  for (const auto& note : r.grid.notes) std::printf("  %s\n", note.c_str());
  EXPECT_LT(median, 0.1);
  EXPECT_LT(p95, 0.3);
  EXPECT_GT(both, (both + only_ideal) * 9 / 10) << "the scan sees most of what the ideal sampler does";
  EXPECT_LT(only_scan, both / 200) << "a scan invents no surface where the figure has none";

  // The texture is the figure's colour: the room's light and the shading scale a cell's R, G and B alike,
  // so its chromaticity (each channel's share of the sum) is the figure's, cell by cell.
  ASSERT_TRUE(r.colour_texture.value_or(false));
  std::vector<double> chroma_r, chroma_b;
  for (int v = 0; v < grid.n_height(); ++v)
    for (int u = 0; u < grid.n_angle(); ++u) {
      if (!grid.valid(u, v) || !ideal.valid(u, v) || r.grid.filled[grid.index(u, v)] != 0) continue;
      const Rgb8 a = grid.texture(u, v), b = ideal.texture(u, v);
      const double sa = double(a.r) + a.g + a.b, sb = double(b.r) + b.g + b.b;
      if (sa < 30 || sb < 30) continue;
      chroma_r.push_back(std::abs(a.r / sa - b.r / sb));
      chroma_b.push_back(std::abs(a.b / sa - b.b / sb));
    }
  ASSERT_GT(chroma_r.size(), both / 2);
  std::sort(chroma_r.begin(), chroma_r.end());
  std::sort(chroma_b.begin(), chroma_b.end());
  const auto at = [](const std::vector<double>& x, int percent) { return x[x.size() * percent / 100]; };
  std::printf(
      "  texture chromaticity against the figure's: red share |d| median %.4f, 90th %.4f; blue %.4f, %.4f\n",
      at(chroma_r, 50), at(chroma_r, 90), at(chroma_b, 50), at(chroma_b, 90));
  EXPECT_LT(at(chroma_r, 50), 0.005);
  EXPECT_LT(at(chroma_b, 50), 0.005);
  EXPECT_LT(at(chroma_r, 90), 0.01);

  // No seam where one texture view hands over to the next. Each step's brightness change between
  // neighbouring cells, |d log L|, folded by the column's place between two views (the views stand
  // evenly around the turn) and by the row: a seam is a place whose mean step stands out.
  {
    const int period = grid.n_angle() / f.request.plan.texture_views;
    const auto level = [&](int u, int v) {
      const Rgb8 t = grid.texture(u, v);
      return std::log(4.0 + t.r + t.g + t.b);
    };
    const auto measured = [&](int u, int v) {
      return grid.valid(u, v) && r.grid.filled[grid.index(u, v)] == 0;
    };
    std::vector<double> by_phase(std::size_t(period), 0), phase_n(std::size_t(period), 0);
    std::vector<double> by_row(std::size_t(grid.n_height()), 0), row_n(std::size_t(grid.n_height()), 0);
    for (int v = 0; v < grid.n_height(); ++v)
      for (int u = 0; u < grid.n_angle(); ++u) {
        const int un = (u + 1) % grid.n_angle();
        if (measured(u, v) && measured(un, v)) {
          by_phase[std::size_t(u % period)] += std::abs(level(un, v) - level(u, v));
          phase_n[std::size_t(u % period)] += 1;
        }
        if (v + 1 < grid.n_height() && measured(u, v) && measured(u, v + 1)) {
          by_row[std::size_t(v)] += std::abs(level(u, v + 1) - level(u, v));
          row_n[std::size_t(v)] += 1;
        }
      }
    for (int p = 0; p < period; ++p) by_phase[std::size_t(p)] /= std::max(1.0, phase_n[std::size_t(p)]);
    for (int v = 0; v < grid.n_height(); ++v) by_row[std::size_t(v)] /= std::max(1.0, row_n[std::size_t(v)]);
    std::vector<double> sorted = by_phase;
    std::sort(sorted.begin(), sorted.end());
    const double column_seam = sorted.back() / sorted[sorted.size() / 2];
    // Between passes: the rows' step against the figure's own (its colours change from row to row too),
    // away from the crown and the base, where the shading of the scan changes fastest.
    double row_seam = 0;
    int row_seam_at = -1;
    for (int v = 30; v + 30 < grid.n_height(); ++v) {
      double ideal_step = 0, n = 0;
      for (int u = 0; u < grid.n_angle(); ++u)
        if (measured(u, v) && measured(u, v + 1) && ideal.valid(u, v) && ideal.valid(u, v + 1)) {
          const Rgb8 a = ideal.texture(u, v), b = ideal.texture(u, v + 1);
          ideal_step += std::abs(std::log(4.0 + a.r + a.g + a.b) - std::log(4.0 + b.r + b.g + b.b));
          n += 1;
        }
      if (const double excess = by_row[std::size_t(v)] - ideal_step / std::max(1.0, n); excess > row_seam)
        row_seam = excess, row_seam_at = v;
    }
    std::printf(
        "  texture seams: the steepest place between two views steps %.2f x the median place; the largest "
        "row step beyond the figure's own %.4f (row %d)\n",
        column_seam, row_seam, row_seam_at);
    // One view per cell stepped 3.6 x and 0.059 at the handover between the passes.
    EXPECT_LT(column_seam, 1.5);
    EXPECT_LT(row_seam, 0.03);
  }

  // Cell by cell, the voids against what the camera could see: each frame rendered again with its ground
  // truth (where the sheet lands on the figure and the camera sees it, one answer per image row), and a
  // cell counted as reached the way the grid joins profiles: the truth crosses its row in the two
  // profiles either side of its column (each crossing between image rows 2 mm apart at most, the outer
  // one where there are two), at radii 2 mm apart at most. Reached by any truth row, the surface is in
  // sight of both the sheet and the camera; reached by rows whose stripe the peak finder measures, it is
  // measurable (elsewhere the sheet grazes the surface and its stripe is too faint or too wide to trust).
  const sim::FigureCamera truth(sim::make_figure("head"), sim::HeadOptics::cls20());
  const double step = 2 * std::numbers::pi / grid.n_angle();
  const std::size_t cells = std::size_t(grid.n_angle()) * std::size_t(grid.n_height());
  std::vector<char> in_sight(cells, 0), measurable(cells, 0);
  for (const double carriage : r.plan.carriage_mm) {
    // Per row: each profile's crossing (angle in the figure's frame, radius), the outermost; for every
    // truth row, and for the rows the peak finder measures.
    std::vector<std::vector<std::pair<double, double>>> all_rows(std::size_t(grid.n_height())),
        measured_rows(std::size_t(grid.n_height()));
    for (int k = 0; k < grid.n_angle(); ++k) {
      const sim::RenderedFrame frame = truth.render({(k + 0.5) * step, carriage}, true, 2000, 0, 1);
      const auto peaks = acquisition::find_peaks(
          acquisition::GreyView::of(frame.pixels, frame.width, frame.height), nullptr);
      for (const bool only_measured : {false, true}) {
        std::vector<std::pair<double, double>> crossing(std::size_t(grid.n_height()), {0.0, -1.0});
        const Eigen::Vector3d* last = nullptr;
        for (std::size_t y = 0; y < frame.stripe_point.size(); ++y) {
          if (!std::isfinite(frame.stripe_u[y])) continue;
          if (only_measured && peaks[y].status != acquisition::PeakStatus::found) continue;
          const Eigen::Vector3d& q = frame.stripe_point[y];
          if (last && (q - *last).norm() <= 2.0 && q.z() != last->z()) {
            const Eigen::Vector3d& a = *last;
            for (int v = int(std::ceil(grid.v_at(std::min(a.z(), q.z()))));
                 v <= int(std::floor(grid.v_at(std::max(a.z(), q.z())))); ++v) {
              if (v < 0 || v >= grid.n_height()) continue;
              const Eigen::Vector3d c = a + (q - a) * ((grid.height_at(v) - a.z()) / (q.z() - a.z()));
              const double radius = std::hypot(c.x(), c.y());
              auto& best = crossing[std::size_t(v)];
              if (radius > best.second) best = {std::atan2(c.y(), c.x()), radius};
            }
          }
          last = &q;
        }
        auto& rows = only_measured ? measured_rows : all_rows;
        for (int v = 0; v < grid.n_height(); ++v)
          if (crossing[std::size_t(v)].second >= 0) rows[std::size_t(v)].push_back(crossing[std::size_t(v)]);
      }
    }
    for (const bool only_measured : {false, true}) {
      std::vector<char>& reached = only_measured ? measurable : in_sight;
      for (int v = 0; v < grid.n_height(); ++v) {
        auto& samples = (only_measured ? measured_rows : all_rows)[std::size_t(v)];
        for (auto& [a, radius] : samples) a = a < 0 ? a + 2 * std::numbers::pi : a;
        std::sort(samples.begin(), samples.end());
        for (std::size_t i = 0; i < samples.size(); ++i) {
          const auto& [a0, r0] = samples[i];
          const auto& [a1_raw, r1] = samples[(i + 1) % samples.size()];
          const double a1 = i + 1 < samples.size() ? a1_raw : a1_raw + 2 * std::numbers::pi;
          if (a1 - a0 > 1.5 * step || std::abs(r1 - r0) > 2.0) continue;  // not neighbours, or an edge
          for (int u = int(std::ceil(a0 / step)); u * step <= a1; ++u)
            reached[grid.index(u % grid.n_angle(), v)] = 1;
        }
      }
    }
  }
  std::size_t occluded = 0, oblique = 0, lost = 0;
  for (int v = 0; v < grid.n_height(); ++v)
    for (int u = 0; u < grid.n_angle(); ++u) {
      if (grid.valid(u, v) || !ideal.valid(u, v)) continue;
      const std::size_t i = grid.index(u, v);
      (measurable[i] ? lost : in_sight[i] ? oblique : occluded) += 1;
    }
  std::printf(
      "  of the %zu cells only the ideal sampler has: %zu where the sheet or the camera is blocked, %zu in "
      "sight but with a stripe the peak finder rejects (too faint or too wide where the sheet grazes), %zu "
      "measurable and lost\n",
      only_ideal, occluded, oblique, lost);
  EXPECT_LT(lost, only_ideal / 50) << "the scan loses no cell it could measure";
  // The profile turns go as fast as the CLS-20's 30 frames/s camera allows and no faster: every pulse
  // exposed, at the rate the turntable's speed gives, by the head's clock.
  EXPECT_EQ(r.frame_rate, 30.0);
  EXPECT_EQ(r.retakes, 0);
  int profile_turns = 0;
  for (const TurnTiming& t : r.turns) {
    if (!t.laser) continue;
    ++profile_turns;
    EXPECT_EQ(t.frames, 128);
    EXPECT_NEAR(t.degrees_per_s, 0.97 * 30 * 360 / 128, 1e-9);
    const double rate = (t.frames - 1) / t.exposure_span_s;
    std::printf("  pass %d: %d profiles at %.2f degrees/s, %.2f frames/s by the head's clock\n", t.pass + 1,
                t.frames, t.degrees_per_s, rate);
    // 0.97 of 30 at speed; the turntable's ramps at the turn's ends slow the first and last pulses (at
    // 128 columns 0.25 s of 4.6; at the product's 512, 0.06 s of 17.6).
    EXPECT_GT(rate, 0.9 * 30);
    EXPECT_LE(rate, 30.0);
  }
  EXPECT_EQ(profile_turns, 2);
}

TEST(Scan, ACancelledScanStopsSafelyKeepsItsProfilesAndResumesToTheUninterruptedGrid) {
  ScanFixture whole("head", "whole", 64);
  Progress quiet;
  (void)run_scan(*whole.session, whole.request, quiet);
  const ScanGrid uninterrupted = load_scan(whole.request.output);
  EXPECT_FALSE(fs::exists(acquisition::journal_path(whole.request.output)))
      << "a finished scan needs no journal";

  ScanFixture f("head", "resumed", 64);
  // Ctrl-C in the second pass's profiles, as an operator would press it.
  Progress* self = nullptr;
  Progress cancelling([&](const ProgressState& state) {
    for (const ProgressStage& stage : state.stages)
      if (stage.name == "profiles" && stage.detail.rfind("profile 20 of 64, pass 2", 0) == 0) self->cancel();
  });
  self = &cancelling;
  try {
    (void)run_scan(*f.session, f.request, cancelling);
    ADD_FAILURE() << "the scan ran to its end";
  } catch (const Cancelled& e) {
    EXPECT_NE(std::string(e.what()).find("--resume"), std::string::npos) << e.what();
  }
  const ScannerStatus after = f.session->status();
  EXPECT_FALSE(after.laser_emitting());
  EXPECT_FALSE(after.machine.laser_enable) << "the controller's laser request is off too";
  EXPECT_FALSE(fs::exists(f.request.output)) << "no half scan is written";
  const fs::path journal = acquisition::journal_path(f.request.output);
  ASSERT_TRUE(fs::exists(journal));
  const acquisition::JournalContents kept = acquisition::read_journal(journal);
  EXPECT_FALSE(kept.torn);
  // The profile whose report saw the cancel is captured; the next one is not.
  EXPECT_EQ(kept.profiles.size(), 64u + 20u) << "the first pass and the second's first 20 profiles";
  EXPECT_EQ(kept.views.size(), 4u);

  // A scan without --resume refuses to overwrite what was captured.
  f.open("head");
  try {
    (void)run_scan(*f.session, f.request, quiet);
    ADD_FAILURE() << "an interrupted scan's journal was overwritten";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("add --resume"), std::string::npos) << e.what();
  }
  // Resumed by a new process on a new session: only what is missing is captured.
  f.request.resume = true;
  const ScanResult r = run_scan(*f.session, f.request, quiet);
  EXPECT_EQ(r.resumed_profiles, 64u + 20u);
  EXPECT_EQ(r.frames, 64u - 20u + 4u) << "the rest of the second pass: its profiles and its texture";
  EXPECT_FALSE(fs::exists(journal));
  const ScanGrid resumed = load_scan(f.request.output);
  std::size_t mismatched = 0, valid = 0, texels = 0;
  double worst = 0;
  for (int v = 0; v < resumed.n_height(); ++v)
    for (int u = 0; u < resumed.n_angle(); ++u) {
      if (resumed.valid(u, v) != uninterrupted.valid(u, v)) ++mismatched;
      if (resumed.valid(u, v) && uninterrupted.valid(u, v)) {
        ++valid;
        worst = std::max(worst, double(std::abs(resumed.radius(u, v) - uninterrupted.radius(u, v))));
      }
      texels += resumed.texture(u, v) != uninterrupted.texture(u, v);
    }
  std::printf(
      "  %zu cells valid in both, %zu differ in validity, radius differs by at most %.2e mm, %zu texels\n",
      valid, mismatched, worst, texels);
  EXPECT_GT(valid, 25000u);
  EXPECT_EQ(mismatched, 0u);
  EXPECT_LE(worst, 1e-3);
  EXPECT_EQ(texels, 0u);
}

TEST(Scan, AMonochromeHeadGivesAGreyTextureAndSaysSo) {
  ScanFixture f("calibration-cylinder", "mono", 32);
  f.colour_head = false;
  f.open("calibration-cylinder");
  Progress progress;
  const ScanResult r = run_scan(*f.session, f.request, progress);
  ASSERT_TRUE(r.colour_texture.has_value());
  EXPECT_FALSE(*r.colour_texture);
  const ScanGrid grid = load_scan(f.request.output);
  std::size_t lit = 0;
  for (int v = 0; v < grid.n_height(); ++v)
    for (int u = 0; u < grid.n_angle(); ++u) {
      const Rgb8 c = grid.texture(u, v);
      EXPECT_TRUE(c.r == c.g && c.g == c.b) << "cell " << u << ", " << v;
      lit += c.r > 40;
    }
  EXPECT_GT(lit, std::size_t(grid.n_angle()) * std::size_t(grid.n_height()) / 4)
      << "the cylinder is textured";
}

TEST(Scan, OutputsThatCannotBeWrittenAreRefusedBeforeAnythingMoves) {
  ScanFixture f("calibration-cylinder", "outputs", 64);
  Progress quiet;
  const auto refused = [&](const fs::path& output, const std::string& expected) {
    ScanRequest r = f.request;
    r.output = output;
    try {
      (void)run_scan(*f.session, r, quiet);
      ADD_FAILURE() << output << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(acquisition::journal_path(output))) << output;
  };
  fs::create_directories(f.dir / "folder.scan");
  refused(f.dir / "folder.scan", "is a folder");
  refused(f.dir / "plain", "must end in .scan");
  // Under a file, where no folder can be made: said before the turntable turns.
  std::ofstream(f.dir / "a-file") << "x";
  refused(f.dir / "a-file" / "sub" / "x.scan",
          "cannot hold -o x.scan: " + (f.dir / "a-file").string() + " is not a folder");
  ScanRequest over = f.request;
  over.calibration = f.dir / "cal.scan";
  fs::copy_file(f.request.calibration, over.calibration);
  try {
    over.output = over.calibration;
    (void)run_scan(*f.session, over, quiet);
    ADD_FAILURE() << "the calibration would have been overwritten";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("is the calibration"), std::string::npos) << e.what();
  }
  ScanRequest missing = f.request;
  missing.calibration = f.dir / "nowhere.json";
  try {
    (void)run_scan(*f.session, missing, quiet);
    ADD_FAILURE() << "a missing calibration was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("scanmesh calibrate all"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(f.session->status().turntable.homed) << "nothing moved";
}

/// A laser plane the camera cannot see in the working volume (its sign flipped, or far off) would scan
/// nothing and save an empty grid: refused, naming the calibration, before anything moves.
TEST(Scan, ALaserPlaneTheCameraCannotSeeIsRefusedBeforeAnythingMoves) {
  ScanFixture f("calibration-cylinder", "unseen", 64);
  const acquisition::CalibrationFile good = acquisition::load_calibration(f.request.calibration);
  Progress quiet;
  for (const double offset : {-good.geometry->geometry.laser_offset_mm, 5.0, 99999.0}) {
    acquisition::CalibrationFile bad = good;
    bad.geometry->geometry.laser_offset_mm = offset;
    acquisition::save_calibration(bad, f.request.calibration);
    try {
      (void)run_scan(*f.session, f.request, quiet);
      ADD_FAILURE() << "a scan with the laser plane at " << offset << " mm ran";
    } catch (const FileError& e) {
      EXPECT_EQ(e.path(), f.request.calibration);
      EXPECT_EQ(
          e.problem(),
          "geometry: the calibrated camera does not see the laser sheet in the working volume: its laser "
          "plane cannot be this scanner's; calibrate the laser again (scanmesh calibrate laser)");
    }
    EXPECT_FALSE(fs::exists(f.request.output));
    EXPECT_FALSE(f.session->status().turntable.homed) << "nothing moved";
  }
}

/// The calibration against the device configuration's age, to the second, for any year the file may
/// name (the file clock's nanoseconds end in 2262).
TEST(CalibrationCheck, ACalibrationOlderThanTheDeviceConfigurationIsRefusedWhateverItsYear) {
  const fs::path dir = fs::temp_directory_path() / ("scanmesh-cal-age-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path config = dir / "scanner.toml";
  std::ofstream(config) << "[motion]\n";
  head::Identity id;
  id.model = "M", id.serial = "1", id.sensor_width = 1280, id.sensor_height = 1024;
  acquisition::CalibrationFile cal = acquisition::testing::true_calibration("M 1");
  for (const char* when : {"2262-06-01T00:00:00Z", "9999-12-31T23:59:59Z"}) {
    cal.created = when;
    EXPECT_NO_THROW(check_calibration_for(cal, dir / "cal.json", id, config)) << when;
  }
  cal.created = "2001-01-01T00:00:00Z";
  EXPECT_THROW(check_calibration_for(cal, dir / "cal.json", id, config), FileError);
  fs::remove_all(dir);
}

TEST(Scan, AResumeWithoutAJournalIsAMissingFile) {
  ScanFixture f("calibration-cylinder", "no-journal", 64);
  f.request.resume = true;
  Progress quiet;
  try {
    (void)run_scan(*f.session, f.request, quiet);
    ADD_FAILURE() << "resumed nothing";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), acquisition::journal_path(f.request.output));
    EXPECT_EQ(e.problem(),
              "does not exist, so there is nothing to resume (a scan that finished removes it; scan again "
              "without --resume)");
  }
  EXPECT_FALSE(f.session->status().turntable.homed) << "nothing moved";
}

TEST(Scan, AResumeWithAnotherCalibrationOfTheSameHeadAndSecondIsRefused) {
  ScanFixture f("calibration-cylinder", "recal", 64);
  Progress* self = nullptr;
  Progress cancelling([&](const ProgressState& state) {
    for (const ProgressStage& stage : state.stages)
      if (stage.detail.rfind("profile 10 of 64", 0) == 0) self->cancel();
  });
  self = &cancelling;
  EXPECT_THROW((void)run_scan(*f.session, f.request, cancelling), Cancelled);
  acquisition::CalibrationFile cal = acquisition::load_calibration(f.request.calibration);
  cal.geometry->geometry.laser_offset_mm += 30;  // same head, same creation time, another geometry
  acquisition::save_calibration(cal, f.request.calibration);
  f.request.resume = true;
  Progress quiet;
  try {
    (void)run_scan(*f.session, f.request, quiet);
    ADD_FAILURE() << "the scan resumed with another calibration";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("resume with the same scanner and calibration"), std::string::npos)
        << e.what();
  }
}

/// `calibrate validate`: both references scanned and fitted, their centres free; a good calibration
/// measures them within DESIGN's 0.1 mm rms.
TEST(Validate, TheReferencesMeasureWithinATenthOfAMillimetre) {
  ScanFixture f("head", "validate");
  ValidationRequest request;
  request.calibration = f.request.calibration;
  request.folder = f.dir / "validation";
  request.columns = 64;
  std::vector<std::string> told;
  Progress quiet;
  const ValidationResult r = validate_calibration(
      *f.session, request, [&](const std::string& s) { told.push_back(s); }, quiet);
  ASSERT_EQ(r.references.size(), 2u);
  for (const ReferenceReport& ref : r.references) {
    std::printf(
        "  %s: %zu cells, fitted %.4f mm (certified %.1f), rms %.4f mm, max %.4f mm, centre %.3f %.3f "
        "%.3f\n",
        ref.name.c_str(), ref.fit.cells, ref.fit.fitted_radius_mm, ref.certified_mm, ref.fit.rms_mm,
        ref.fit.max_mm, ref.fit.centre_x_mm, ref.fit.centre_y_mm, ref.fit.centre_z_mm);
    EXPECT_EQ(ref.verdict, acquisition::Verdict::good) << ref.reason;
    EXPECT_GT(ref.fit.cells, 3000u);
    EXPECT_LT(ref.fit.rms_mm, 0.1);
    EXPECT_LT(ref.fit.max_mm, 0.3);
    EXPECT_LT(std::hypot(ref.fit.centre_x_mm, ref.fit.centre_y_mm), 0.05) << "the simulator centres it";
    EXPECT_TRUE(fs::exists(ref.scan));
  }
  EXPECT_NEAR(r.references[1].fit.centre_z_mm, 120, 0.05);
  EXPECT_EQ(r.verdict, acquisition::Verdict::good);
  ASSERT_EQ(told.size(), 3u);
  EXPECT_EQ(told[0].rfind("stand the reference cylinder", 0), 0u) << told[0];
  EXPECT_EQ(told[2], "put the figure back on the turntable");
}

/// A calibration with its laser plane 1 mm off measures the reference cylinder the wrong size: the
/// validation fails, says why, and puts the figure back (a quick run, so that the sanitizers see it too).
TEST(CalibrationCheck, ALaserPlaneAMillimetreOffFailsTheCylinderAndSaysWhatToDo) {
  ScanFixture f("head", "validate-wrong", 32);
  acquisition::CalibrationFile wrong = acquisition::load_calibration(f.request.calibration);
  wrong.geometry->geometry.laser_offset_mm += 1.0;
  acquisition::save_calibration(wrong, f.request.calibration);
  ValidationRequest request;
  request.calibration = f.request.calibration;
  request.folder = f.dir / "validation";
  request.columns = 32;
  request.references = {"calibration-cylinder"};
  Progress quiet;
  const ValidationResult bad = validate_calibration(*f.session, request, nullptr, quiet);
  ASSERT_EQ(bad.references.size(), 1u);
  const ReferenceReport& ref = bad.references[0];
  std::printf("  1 mm off: fitted %.3f mm, rms %.3f mm\n  %s\n", ref.fit.fitted_radius_mm, ref.fit.rms_mm,
              ref.reason.c_str());
  EXPECT_EQ(bad.verdict, acquisition::Verdict::failed);
  EXPECT_GT(ref.fit.rms_mm, 0.2);
  EXPECT_GT(ref.fit.fitted_radius_mm, 61.0) << "the sheet nearer the camera: every radius larger";
  EXPECT_NE(ref.reason.find("run scanmesh calibrate all again"), std::string::npos) << ref.reason;
  // The figure is back on the simulated turntable: a scan now sees the head, not the cylinder.
  f.request.plan.n_angle = 32;
  f.request.plan.texture_views = 2;
  acquisition::save_calibration(acquisition::testing::true_calibration(bad.device), f.request.calibration);
  (void)run_scan(*f.session, f.request, quiet);
  const ScanGrid head = load_scan(f.request.output);
  float low = 1e9F, high = 0;
  const int v = int(std::lround(head.v_at(120)));  // the nose's height
  for (int u = 0; u < head.n_angle(); ++u)
    if (head.valid(u, v)) low = std::min(low, head.radius(u, v)), high = std::max(high, head.radius(u, v));
  EXPECT_GT(high - low, 10.0F) << "the head's radius varies around it; the cylinder's does not";
}

/// The fault's end as the client left it: the laser's request off on the controller (only the client
/// writes it), the head not emitting, the turntable at rest.
void expect_safe_after_fault(ScannerSession& session) {
  const ScannerStatus s = session.status();
  EXPECT_FALSE(s.machine.laser_enable) << "the client switched the controller's laser request off";
  EXPECT_FALSE(session.simulator()->head().laser_emitting());
  bool at_rest = false;
  for (int i = 0; i < 200 && !at_rest; ++i) {
    at_rest = !session.simulator()->motion().axis_moving(motion::Axis::turntable);
    if (!at_rest) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(at_rest) << "the turntable was stopped";
}

/// The 64-column cylinder scanned without a fault, in a session of its own: what a resumed or retaken
/// scan of it must equal.
ScanGrid uninterrupted_cylinder(const std::string& name) {
  ScanFixture whole("calibration-cylinder", name + "-whole", 64);
  Progress quiet;
  (void)run_scan(*whole.session, whole.request, quiet);
  return load_scan(whole.request.output);
}

/// The bar for a resumed or retaken scan: the same cells measured, each radius within 1 µm.
void expect_same_grid(const ScanGrid& got, const ScanGrid& uninterrupted) {
  ASSERT_EQ(got.n_angle(), uninterrupted.n_angle());
  ASSERT_EQ(got.n_height(), uninterrupted.n_height());
  std::size_t mismatched = 0;
  double worst = 0;
  for (int v = 0; v < got.n_height(); ++v)
    for (int u = 0; u < got.n_angle(); ++u) {
      mismatched += got.valid(u, v) != uninterrupted.valid(u, v);
      if (got.valid(u, v) && uninterrupted.valid(u, v))
        worst = std::max(worst, double(std::abs(got.radius(u, v) - uninterrupted.radius(u, v))));
    }
  EXPECT_EQ(mismatched, 0u);
  EXPECT_LE(worst, 1e-3);
}

TEST(Scan, AHeadThatLosesItsLinkMidScanEndsSafeAndTheResumedGridEqualsAnUninterruptedOne) {
  const ScanGrid uninterrupted = uninterrupted_cylinder("link");
  Progress quiet;

  ScanFixture f("calibration-cylinder", "link", 64);
  sim::HeadFaultPlan plan;
  plan.disconnect_at_frame = 30;  // in the first turn
  f.session->simulator()->head().set_fault_plan(plan);
  try {
    (void)run_scan(*f.session, f.request, quiet);
    ADD_FAILURE() << "the scan went on without its head";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), DeviceFault::unreachable) << e.what();
  }
  expect_safe_after_fault(*f.session);
  const acquisition::JournalContents kept =
      acquisition::read_journal(acquisition::journal_path(f.request.output));
  EXPECT_GE(kept.profiles.size(), 20u);
  EXPECT_LT(kept.profiles.size(), 40u);
  f.open("calibration-cylinder");
  f.request.resume = true;
  (void)run_scan(*f.session, f.request, quiet);
  const ScanGrid resumed = load_scan(f.request.output);
  expect_same_grid(resumed, uninterrupted);
}

TEST(Scan, FramesLostOnTheWayAreTakenAgainInAnotherTurnAndTheGridIsTheSame) {
  const ScanGrid uninterrupted = uninterrupted_cylinder("lost");
  Progress quiet;

  ScanFixture f("calibration-cylinder", "lost", 64);
  sim::HeadFaultPlan plan;
  plan.corrupt_frames = {20};  // a byte flipped after its CRC: refused by the client
  plan.drop_frames = {90};     // never sent: a gap in the frame counter (the second pass)
  f.session->simulator()->head().set_fault_plan(plan);
  const ScanResult r = run_scan(*f.session, f.request, quiet);
  for (const auto& reason : r.retake_reasons) std::printf("  taken again: %s\n", reason.c_str());
  EXPECT_EQ(r.retakes, 2);
  expect_same_grid(load_scan(f.request.output), uninterrupted);
  EXPECT_FALSE(f.session->status().laser_emitting());
}

TEST(Scan, PulsesTheCameraMissesMidTurnOrAtItsEndAreTakenAgainAndTheGridIsTheSame) {
  const ScanGrid uninterrupted = uninterrupted_cylinder("missed");
  Progress quiet;

  // A pulse the camera misses (an exposure overrun): the frame after it says so by its trigger counter,
  // and the column is taken again.
  ScanFixture g("calibration-cylinder", "missed", 64);
  sim::HeadFaultPlan missed;
  missed.missed_pulses = {10};
  g.session->simulator()->head().set_fault_plan(missed);
  const ScanResult m = run_scan(*g.session, g.request, quiet);
  ASSERT_EQ(m.retakes, 1);
  EXPECT_NE(m.retake_reasons[0].find("the camera missed 1 trigger pulse(s) before frame 9"),
            std::string::npos)
      << m.retake_reasons[0];
  expect_same_grid(load_scan(g.request.output), uninterrupted);

  // The turn's last pulse missed: no later frame shows it, the head's count of pulses does once the frame
  // wait runs out.
  ScanFixture h("calibration-cylinder", "missed-last", 64);
  sim::HeadFaultPlan last;
  last.missed_pulses = {64};
  h.session->simulator()->head().set_fault_plan(last);
  const ScanResult l = run_scan(*h.session, h.request, quiet);
  ASSERT_EQ(l.retakes, 1);
  EXPECT_NE(l.retake_reasons[0].find("the camera missed 1 trigger pulse(s) at the end of the turn"),
            std::string::npos)
      << l.retake_reasons[0];
  expect_same_grid(load_scan(h.request.output), uninterrupted);
}

TEST(Scan, AFrameLatchedOffItsComparePositionEndsTheScanSafeAndSaysWhereItWas) {
  ScanFixture f("calibration-cylinder", "skewed", 32);
  sim::HeadFaultPlan plan;
  plan.skewed_frames = {{12, 600}};  // 0.375 of a column (1600 counts at 32 columns)
  f.session->simulator()->head().set_fault_plan(plan);
  Progress quiet;
  try {
    (void)run_scan(*f.session, f.request, quiet);
    ADD_FAILURE() << "a frame latched between compare positions was taken";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), DeviceFault::protocol);
    EXPECT_NE(std::string(e.what()).find("frame 12 was latched at"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0.38 columns away from any compare position"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("--resume completes the scan"), std::string::npos) << e.what();
  }
  expect_safe_after_fault(*f.session);
}

/// The controller goes silent mid-turn (a pulled cable, a hung controller) and answers again later. The
/// client cannot make the machine safe while it is silent; its watchdog does, and the client must still
/// send the laser off and the stops, and report the controller's silence rather than only the head's.
TEST(Scan, AMotionControllerThatStopsAnsweringMidTurnEndsSafeAndTheResumedGridEqualsAnUninterruptedOne) {
  const ScanGrid uninterrupted = uninterrupted_cylinder("modbus");
  Progress quiet;

  ScanFixture f("calibration-cylinder", "modbus", 64);
  f.open("calibration-cylinder", 1);  // the machine at its own pace, so that the silence comes mid-turn
  sim::ScannerSim& sim = *f.session->simulator();
  std::atomic<bool> silenced{false};
  // Every request unanswered from the moment the first turn starts, for far longer than the scan waits.
  Progress observed([&](const ProgressState& state) {
    // (The stage begins before the turn's set-up; its first advance comes once the turntable turns.)
    if (silenced || state.stages.empty() || state.stages.back().name != "profiles" ||
        state.stages.back().detail.empty())
      return;
    sim::MotionFault silence;
    silence.kind = sim::MotionFaultKind::no_reply;
    silence.times = 1'000'000;
    sim.modbus_tcp().clear_writes();
    sim.motion().set_fault_plan({{silence}});
    silenced = true;
  });
  try {
    (void)run_scan(*f.session, f.request, observed);
    ADD_FAILURE() << "the scan went on without its controller";
  } catch (const DeviceError& e) {
    std::printf("  %s\n", e.what());
    EXPECT_EQ(e.fault(), DeviceFault::timeout) << e.what();
    EXPECT_NE(std::string(e.what()).find("motion controller"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--resume"), std::string::npos) << e.what();
  }
  ASSERT_TRUE(silenced);
  // What the client sent while nothing answered: the laser off, then a stop for every axis.
  const auto writes = sim.modbus_tcp().writes();
  const auto is = [](const sim::ModbusServer::Write& w, std::uint16_t address, std::uint16_t value) {
    return w.address == address && w.values == std::vector<std::uint16_t>{value};
  };
  const auto laser_off =
      std::find_if(writes.begin(), writes.end(), [&](const auto& w) { return is(w, 20, 0); });
  ASSERT_NE(laser_off, writes.end()) << "the client sent the laser off";
  for (const Axis axis : motion::all_axes) {
    const auto stop = static_cast<std::uint16_t>(motion::Command::stop);
    EXPECT_NE(std::find_if(laser_off, writes.end(),
                           [&](const auto& w) {
                             return is(w, motion::axis_register(axis, motion::axis_offset::command), stop);
                           }),
              writes.end())
        << "the client sent a stop to the " << motion::axis_name(axis);
  }
  // The cable back in: the machine was left safe by its watchdog, and the profiles before the silence kept.
  sim.motion().set_fault_plan({});
  expect_safe_after_fault(*f.session);
  EXPECT_TRUE(f.session->status().machine.watchdog_tripped) << "the controller's watchdog stopped the turn";
  const acquisition::JournalContents kept =
      acquisition::read_journal(acquisition::journal_path(f.request.output));
  std::printf("  %zu profiles kept\n", kept.profiles.size());
  EXPECT_LT(kept.profiles.size(), 64u) << "the watchdog stopped the turn before its end";
  f.open("calibration-cylinder");
  f.request.resume = true;
  (void)run_scan(*f.session, f.request, quiet);
  expect_same_grid(load_scan(f.request.output), uninterrupted);
}

/// A machine fault in the first turn: the scan ends with `fault` and a message naming `cause`.
void expect_machine_fault_ends_scan(sim::MotionFaultKind kind, DeviceFault fault, const std::string& cause) {
  ScanFixture f("calibration-cylinder", std::string("machine-") + sim::to_string(kind), 64);
  for (const Axis axis : motion::all_axes) f.session->home(axis);
  sim::MotionFault m;
  m.kind = kind;
  m.axis = motion::Axis::turntable;
  m.after_move_ms = 3000;  // machine time into the first turn
  f.session->simulator()->motion().set_fault_plan({{m}});
  Progress quiet;
  try {
    (void)run_scan(*f.session, f.request, quiet);
    ADD_FAILURE() << "the scan went on through " << sim::to_string(kind);
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), fault) << e.what();
    EXPECT_NE(std::string(e.what()).find(cause), std::string::npos) << e.what();
  }
  expect_safe_after_fault(*f.session);
  EXPECT_TRUE(fs::exists(acquisition::journal_path(f.request.output))) << "what was captured is kept";
}

TEST(Scan, AnEstopMidTurnEndsTheScanSafeAndSaysSo) {
  expect_machine_fault_ends_scan(sim::MotionFaultKind::estop, DeviceFault::safety, "the e-stop was pressed");
}

TEST(Scan, AStalledTurntableEndsTheScanSafeAndSaysSo) {
  expect_machine_fault_ends_scan(sim::MotionFaultKind::stall, DeviceFault::motion, "the turntable stalled");
}

}  // namespace
}  // namespace scanmesh::app

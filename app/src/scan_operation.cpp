#include "scanmesh/app/scan_operation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <system_error>
#include <thread>
#include <tuple>

#include "output_paths.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/acquisition/scan_journal.hpp"
#include "scanmesh/acquisition/triangulation.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/section_file.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/protocol/device_error.hpp"

namespace scanmesh::app {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using acquisition::CapturedProfile;
using acquisition::TextureView;

namespace {

/// The frame rate a head that does not state its own is taken to have (the CLS-20's camera).
constexpr double kAssumedFrameRate = 30;
/// The share of the camera's frame rate a profile turn's pulses come at.
constexpr double kFrameRateMargin = 0.97;
/// The turntable's usual speed (the controller's default), degrees per second.
constexpr double kTurntableSpeed = 90;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// What the controller says stopped the turn (an e-stop, the door, a stalled axis, its watchdog), as the
/// error to end the scan with; nothing when it names no cause. `symptom` is what the scan saw, e.g. "no
/// frame came from the head". A controller that does not answer either is the cause itself.
std::optional<DeviceError> machine_cause(drivers::MotionController& motion, const std::string& symptom) {
  std::string cause;
  DeviceFault fault = DeviceFault::safety;
  try {
    const drivers::MachineState m = motion.machine_state();
    const drivers::AxisStatus t = motion.status(Axis::turntable);
    if (m.estop)
      cause = "the e-stop was pressed during the scan: release it, then scanmesh device reset";
    else if (m.door_open)
      cause = "the door was opened during the scan: close it, then scanmesh device reset";
    else if (t.stalled)
      cause =
          "the turntable stalled during the scan: check that nothing blocks it, then scanmesh device reset",
      fault = DeviceFault::motion;
    else if (m.watchdog_tripped)
      cause = "the controller's watchdog stopped the machine during the scan", fault = DeviceFault::motion;
  } catch (const DeviceError& controller) {
    // The controller went silent: without its heartbeat its watchdog stopped the turn and the laser. Its
    // failure ends the scan whatever its kind (a garbled reply here is not a frame lost on the way).
    return DeviceError(
        controller.fault() == DeviceFault::timeout ? DeviceFault::timeout : DeviceFault::unreachable,
        fmt::format("{} (and {})", controller.what(), symptom));
  }
  if (cause.empty()) return std::nullopt;
  return DeviceError(fault, fmt::format("{} ({})", cause, symptom));
}

/// The next frame; when none comes, what the controller says stopped the turn rather than only that the
/// head went quiet.
drivers::HeadFrame next_frame(drivers::SensorHead& head, drivers::MotionController& motion) {
  try {
    // Waiting for a frame is the control loop's work, bounded by the head's frame timeout: the
    // controller's liveness is fed meanwhile, or a frame that takes seconds (the simulated camera's
    // first of a figure, on a slow machine) would let the watchdog stop a healthy scan.
    const ScannerSession::HostWork waiting(motion);
    return head.next_frame();
  } catch (const DeviceError& e) {
    if (e.fault() != DeviceFault::timeout) throw;
    if (auto cause = machine_cause(motion, "no frame came from the head")) throw *cause;
    throw;
  }
}

/// The calibration's creation time against a file's modification time, both as UTC seconds.
bool older_than(const std::string& created, const fs::path& file) {
  std::error_code ec;
  const auto written = fs::last_write_time(file, ec);
  if (ec) return false;
  const auto made = acquisition::parse_utc_timestamp(created);
  if (!made) return true;  // a calibration whose time cannot be read is not known to be newer
  // In seconds: a time past 2262 does not fit the file clock's nanoseconds.
  const auto changed = std::chrono::floor<std::chrono::seconds>(std::chrono::file_clock::to_sys(written));
  return *made + std::chrono::seconds(1) < changed;
}

}  // namespace

std::string head_identity_text(const head::Identity& identity) {
  return identity.model.empty() ? identity.serial : identity.model + " " + identity.serial;
}

void check_calibration_for(const acquisition::CalibrationFile& file, const fs::path& source,
                           const head::Identity& identity, const fs::path& device_config) {
  (void)acquisition::scanner_geometry(file, source);  // every stage is there
  const std::string head = head_identity_text(identity);
  if (file.device != head)
    throw FileError(source, fmt::format("this calibration was made on the head \"{}\", and this scanner's is "
                                        "\"{}\": calibrate this scanner (scanmesh calibrate all)",
                                        file.device, head));
  if (identity.sensor_width != file.camera->intrinsics.width ||
      identity.sensor_height != file.camera->intrinsics.height)
    throw FileError(source, fmt::format("the calibration is for a {}x{} camera, the head's is {}x{}",
                                        file.camera->intrinsics.width, file.camera->intrinsics.height,
                                        identity.sensor_width, identity.sensor_height));
  if (!device_config.empty() && older_than(file.created, device_config))
    throw FileError(source, fmt::format("the calibration ({}) is older than the device configuration {}: the "
                                        "configuration may name another machine now; calibrate again "
                                        "(scanmesh calibrate all)",
                                        file.created, device_config.string()));
}

ScanResult run_scan(ScannerSession& session, const ScanRequest& request, Progress& progress) {
  if (request.output.empty()) throw ArgumentError("the scan needs an output file (-o FILE.scan)");
  if (request.calibration.empty())
    throw ArgumentError(
        "the scan needs a calibration (--calibration FILE): run scanmesh calibrate all first");
  // Everything the scan will write, checked before anything moves.
  const fs::path journal_file = acquisition::journal_path(request.output);
  detail::check_output_file(
      request.output, "-o", ".scan",
      {{request.calibration, "the calibration"}, {request.device_config, "the device configuration"}});
  detail::check_output_file(journal_file, "the scan's journal", "", {});
  if (!fs::exists(request.calibration))
    throw FileError(
        request.calibration,
        "does not exist: calibrate the scanner first (scanmesh calibrate all), or give --calibration FILE");
  const acquisition::CalibrationFile calibration = acquisition::load_calibration(request.calibration);
  // The calibration as the journal knows it: its device and time, and a checksum of the file, so that a
  // resume with another calibration of the same head and second is refused too.
  const std::string calibration_text = read_file_text(request.calibration, 1 << 20);
  const std::string calibration_id =
      fmt::format("{} {} crc {:08x}", calibration.device, calibration.created,
                  crc32_of(std::span(reinterpret_cast<const std::uint8_t*>(calibration_text.data()),
                                     calibration_text.size())));
  drivers::SensorHead& head = session.head();
  const head::Identity identity = head.identity();
  check_calibration_for(calibration, request.calibration, identity, request.device_config);
  const acquisition::ScannerGeometry geometry =
      acquisition::scanner_geometry(calibration, request.calibration);

  ScannerStatus status = session.status();
  if (status.machine.estop)
    throw DeviceError(DeviceFault::safety, "the e-stop is pressed: release it, then scanmesh device reset");
  if (status.machine.door_open) throw DeviceError(DeviceFault::safety, "the door is open: close it to scan");
  drivers::MotionController& motion = session.motion();
  ScanResult result;
  result.plan = request.plan;
  try {
    (void)acquisition::view_band(geometry);
  } catch (const ArgumentError& e) {
    throw FileError(request.calibration,
                    fmt::format("geometry: {}: its laser plane cannot be this scanner's; calibrate the laser "
                                "again (scanmesh calibrate laser)",
                                e.what()));
  }
  if (result.plan.carriage_mm.empty())
    result.plan = acquisition::plan_passes(result.plan, geometry, motion.machine().carriage_travel_mm());
  const acquisition::ScanPlan& plan = result.plan;
  if (plan.texture_views < 1 || plan.n_angle % plan.texture_views != 0)
    throw ArgumentError(
        fmt::format("{} texture views do not divide the {} angles evenly", plan.texture_views, plan.n_angle));
  result.output = request.output;
  result.device = head_identity_text(identity);
  result.calibration = calibration.created;

  const double counts_per_degree = motion.counts_per_unit(Axis::turntable);
  const double counts_per_mm = motion.counts_per_unit(Axis::carriage);
  const double step_counts = counts_per_degree * 360.0 / plan.n_angle;
  if (std::abs(step_counts - std::round(step_counts)) > 1e-9)
    throw ArgumentError(
        fmt::format("{} angles do not fall on whole encoder counts of the turntable", plan.n_angle));

  // The journal: a new one, or the interrupted scan's, continued.
  acquisition::JournalHeader header{plan, result.device, calibration_id};
  std::vector<CapturedProfile> profiles;
  std::vector<TextureView> views;
  std::optional<acquisition::JournalWriter> journal;
  if (request.resume) {
    if (!fs::exists(journal_file))
      throw FileError(journal_file,
                      "does not exist, so there is nothing to resume (a scan that finished removes "
                      "it; scan again without --resume)");
    acquisition::JournalContents contents = acquisition::read_journal(journal_file);
    if (contents.header.device != header.device || contents.header.calibration != header.calibration)
      throw ArgumentError(fmt::format(
          "{}: the interrupted scan was made with the head \"{}\" and the calibration \"{}\"; this one has "
          "\"{}\" and \"{}\": resume with the same scanner and calibration, or remove the journal to start "
          "again",
          journal_file.string(), contents.header.device, contents.header.calibration, header.device,
          header.calibration));
    header.plan = contents.header.plan;  // the interrupted scan's plan, whatever this request asks
    result.plan = header.plan;
    profiles = std::move(contents.profiles);
    views = std::move(contents.views);
    journal.emplace(acquisition::JournalWriter::resume(journal_file, contents));
    result.resumed_profiles = profiles.size();
    result.resumed_views = views.size();
  } else {
    if (fs::exists(journal_file))
      throw ArgumentError(fmt::format(
          "{} holds an interrupted scan: add --resume to complete it, or remove the journal to start again",
          journal_file.string()));
    journal.emplace(acquisition::JournalWriter::create(journal_file, header));
  }
  const acquisition::ScanPlan& plan_run = result.plan;
  if (plan_run.texture_views < 1 || plan_run.n_angle % plan_run.texture_views != 0)
    throw ArgumentError(fmt::format("{} texture views do not divide the {} angles evenly",
                                    plan_run.texture_views, plan_run.n_angle));
  const auto passes = int(plan_run.carriage_mm.size());
  // What is there already, per pass and column (texture views by their own index).
  std::vector<std::vector<char>> have_profile(std::size_t(passes),
                                              std::vector<char>(std::size_t(plan_run.n_angle), 0));
  std::vector<std::vector<char>> have_view(std::size_t(passes),
                                           std::vector<char>(std::size_t(plan_run.texture_views), 0));
  for (const CapturedProfile& p : profiles)
    if (p.pass >= 0 && p.pass < passes && p.index >= 0 && p.index < plan_run.n_angle)
      have_profile[std::size_t(p.pass)][std::size_t(p.index)] = 1;
  for (const TextureView& v : views)
    if (v.pass >= 0 && v.pass < passes && v.index >= 0 && v.index < plan_run.texture_views)
      have_view[std::size_t(v.pass)][std::size_t(v.index)] = 1;

  // A pulse sooner than the camera's readout (or its exposure) after the last exposure is missed: the
  // profile turns go no faster than its frame rate allows, with a margin for the controller's speed
  // regulation. A texture turn's few frames allow the turntable's usual speed. `slower` is a retaken
  // turn's after missed pulses.
  result.frame_rate =
      identity.max_frame_rate_dfps > 0 ? identity.max_frame_rate_dfps / 10.0 : kAssumedFrameRate;
  const auto turn_speed = [&](int frames, std::uint32_t exposure_us, double slower) {
    const double rate = std::min(result.frame_rate, 1e6 / std::max<std::uint32_t>(exposure_us, 1));
    return slower * std::min(kTurntableSpeed, kFrameRateMargin * rate * 360.0 / frames);
  };

  const auto t_capture = Clock::now();
  const int turns = 2 * passes;
  std::size_t frames_left = 0;
  for (int pass = 0; pass < passes; ++pass) {
    for (const char h : have_profile[std::size_t(pass)]) frames_left += h == 0;
    for (const char h : have_view[std::size_t(pass)]) frames_left += h == 0;
  }
  try {
    session.interrupt_with(progress);
    for (const Axis axis : motion::all_axes)
      if (!session.status().axis(axis).homed) session.home(axis);
    head.set_gain(plan_run.gain_db);
    head.set_trigger_mode(head::TriggerMode::external);
    // The turntable only ever turns forwards, a whole turn from a multiple of 360 degrees for each turn
    // that has frames to take; each frame is triggered half a column after its column's angle, so that
    // the first never coincides with where the turn starts.
    double base_deg = std::ceil(session.status().turntable.position / 360.0 - 1e-9) * 360.0;
    Clock::time_point first_frame_at{};
    std::size_t captured = 0;
    bool retaking = false;
    // Ends a turn whose stream a lost frame stopped: the turntable brought to rest, the laser off, what
    // was captured synced; the next turn starts at the next whole turn ahead.
    const auto retake_after = [&](const DeviceError& e) {
      ++result.retakes;
      result.retake_reasons.emplace_back(e.what());
      motion.stop();
      for (int i = 0; i < 1000 && motion.status(Axis::turntable).moving; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      try {
        head.stop_streaming();
      } catch (const DeviceError&) {  // NOLINT(bugprone-empty-catch): the client stopped it already
      }
      head.set_laser(false);
      motion.set_laser(false);
      journal->flush();
      base_deg = std::ceil(motion.status(Axis::turntable).position / 360.0 + 1e-9) * 360.0;
      retaking = true;
    };
    for (int pass = 0; pass < passes; ++pass) {
      bool carriage_there = false;
      for (const bool laser : {true, false}) {
        const int turn = 2 * pass + (laser ? 0 : 1);
        const auto stage = progress.stage(laser ? "profiles" : "texture", turn + 1, turns);
        const int frames = laser ? plan_run.n_angle : plan_run.texture_views;
        const int every = plan_run.n_angle / frames;
        const std::vector<char>& have =
            laser ? have_profile[std::size_t(pass)] : have_view[std::size_t(pass)];
        // A frame lost on the way (dropped, or corrupt and refused) stops the head's stream; the turn is
        // stopped and taken again for the columns still missing, up to twice (a fifth slower after
        // pulses the camera missed).
        double slower = 1.0;
        for (int attempt = 0;; ++attempt) {
          int lo = frames, hi = -1;
          for (int k = 0; k < frames; ++k)
            if (!have[std::size_t(k)]) lo = std::min(lo, k), hi = std::max(hi, k);
          if (hi < 0) break;  // all captured (before an interruption, or by the turns so far)
          if (attempt > 2)
            throw DeviceError(
                DeviceFault::protocol,
                fmt::format("pass {}: columns {} to {} still missing after three turns: the head "
                            "loses frames; check its link",
                            pass + 1, lo, hi));
          if (!carriage_there) session.move(Axis::carriage, plan_run.carriage_mm[std::size_t(pass)], false);
          carriage_there = true;
          const double column_deg = 360.0 / plan_run.n_angle;
          const double first_deg = base_deg + column_deg * (0.5 + (laser ? 0 : every / 2) + lo * every);
          const int count = hi - lo + 1;
          // The first missing column's frame comes half a column after the turn starts, whichever column
          // it is: a resumed or retaken turn first goes there (the head waits a bounded time for a frame).
          if (lo > 0)
            session.move(Axis::turntable, base_deg + column_deg * (lo * every + (laser ? 0 : every / 2)),
                         false);
          motion.configure_trigger_degrees(first_deg, column_deg * every, std::uint32_t(count));
          motion.set_laser(laser);
          head.set_laser(laser);
          head.set_exposure(
              std::chrono::microseconds(laser ? plan_run.exposure_us : plan_run.texture_exposure_us));
          // Profiles in grey (the stripe's light in one plane); the texture in colour where the head has
          // it, else in grey. A head that does not know the request sends grey anyway, which each frame's
          // header shows (checked below).
          if (laser) {
            (void)head.set_pixel_format(head::pixel_format_grey8);
          } else {
            const bool colour = head.set_pixel_format(head::pixel_format_rgb8);
            result.colour_texture = colour;
            if (!colour) (void)head.set_pixel_format(head::pixel_format_grey8);
          }
          head.start_streaming();
          // Frames are matched to their pulses by the head's trigger counter: one that skips says the
          // camera missed a pulse, and its column is taken again.
          std::uint32_t last_trigger = head.status().triggers_seen;
          const std::uint32_t exposure_us = laser ? plan_run.exposure_us : plan_run.texture_exposure_us;
          TurnTiming timing{pass, laser, 0, turn_speed(frames, exposure_us, slower), 0, 0};
          const auto turn_started = Clock::now();
          std::uint64_t first_exposure_us = 0;
          drivers::MoveProfile speed;
          speed.velocity = timing.degrees_per_s;
          motion.start_move_absolute(Axis::turntable, base_deg + 360.0, speed);
          for (int i = 0; i < count; ++i) {
            // Frames per second since the first one came (homing and moves are not frames), and the time
            // the frames still to take need at that rate.
            const double elapsed = captured > 1 ? seconds_since(first_frame_at) : 0;
            const double rate = elapsed > 0 ? double(captured - 1) / elapsed : 0;
            const std::string what =
                fmt::format("{} {} of {}, pass {} of {}", laser ? "profile" : "texture view", lo + i + 1,
                            frames, pass + 1, passes);
            progress.advance(
                double(lo + i) / frames,
                rate > 0 ? fmt::format("{}, {:.1f} frames/s, {:.0f} s left", what, rate,
                                       double(frames_left > captured ? frames_left - captured : 0) / rate)
                         : what);
            drivers::HeadFrame frame;
            bool missed = false;
            try {
              try {
                frame = next_frame(head, motion);
              } catch (const DeviceError& e) {
                // Pulses missed at the end of a turn leave no later frame to show it: the head's count does.
                if (e.fault() != DeviceFault::timeout) throw;
                const std::uint32_t seen = head.status().triggers_seen;
                if (seen == last_trigger) throw;
                missed = true;
                throw DeviceError(
                    DeviceFault::protocol,
                    fmt::format("the camera missed {} trigger pulse(s) at the end of the turn (no "
                                "frame after pulse {}, the head saw {}): {}",
                                std::int64_t(seen) - std::int64_t(last_trigger), last_trigger, seen,
                                e.what()));
              }
              const std::uint32_t pulse = frame.header.trigger_counter;
              missed = pulse != last_trigger + 1;
              if (missed)
                throw DeviceError(
                    DeviceFault::protocol,
                    fmt::format("the camera missed {} trigger pulse(s) before frame {} (pulse {} after {}): "
                                "the turntable turned faster than its {:.0f} frames/s",
                                std::int64_t(pulse) - std::int64_t(last_trigger) - 1,
                                frame.header.frame_counter, pulse, last_trigger, result.frame_rate));
              last_trigger = pulse;
              if (frame.header.laser_on != laser) {
                // A profile without the laser is no profile: the interlock took the permit away (an
                // e-stop, the door, the watchdog), and what stopped the machine ends the scan. The frame is
                // not kept, so a resumed scan takes its column again.
                const std::string symptom =
                    fmt::format("frame {} came with the laser {}", frame.header.frame_counter,
                                frame.header.laser_on ? "on" : "off");
                if (laser)
                  if (auto cause = machine_cause(motion, symptom)) throw *cause;
                throw DeviceError(DeviceFault::protocol,
                                  fmt::format("{} in a {} turn", symptom, laser ? "profile" : "texture"));
              }
            } catch (const DeviceError& e) {
              if ((e.fault() != DeviceFault::corrupt && e.fault() != DeviceFault::protocol) || attempt >= 2)
                throw;
              result.turns.push_back(timing);
              if (missed) slower *= 0.8;
              retake_after(e);
              break;
            }
            if (timing.frames++ == 0) first_exposure_us = frame.header.timestamp_us;
            timing.exposure_span_s = double(frame.header.timestamp_us - first_exposure_us) * 1e-6;
            timing.wall_s = seconds_since(turn_started);
            motion.note_progress();
            ++result.frames;
            if (captured++ == 0) first_frame_at = Clock::now();
            const double degrees = frame.header.turntable_counts / counts_per_degree;
            const double carriage = frame.header.carriage_counts / counts_per_mm;
            const double radians = degrees * std::numbers::pi / 180;
            const auto index = int(std::lround((degrees - base_deg) / column_deg - 0.5));
            // The controller latches the encoder at the compare crossing: a frame latched between two
            // compare positions was not triggered by this turn's pulses (an encoder or sync fault), and
            // its profile would land in the wrong column.
            const double off_column = (degrees - base_deg) / column_deg - 0.5 - index;
            if (std::abs(off_column) > 0.25)
              throw DeviceError(
                  DeviceFault::protocol,
                  fmt::format("frame {} was latched at {:.3f} degrees, {:.2f} columns away from any compare "
                              "position of this turn: check the turntable encoder and the trigger line",
                              frame.header.frame_counter, degrees, std::abs(off_column)));
            const int column = ((index % plan_run.n_angle) + plan_run.n_angle) % plan_run.n_angle;
            if (frame.header.width != geometry.camera.width || frame.header.height != geometry.camera.height)
              throw DeviceError(DeviceFault::protocol,
                                fmt::format("the head sent a {}x{} frame; the calibrated camera is {}x{}",
                                            frame.header.width, frame.header.height, geometry.camera.width,
                                            geometry.camera.height));
            const std::uint8_t format = laser || !result.colour_texture.value_or(false)
                                            ? head::pixel_format_grey8
                                            : head::pixel_format_rgb8;
            if (frame.header.pixel_format != format)
              throw DeviceError(
                  DeviceFault::protocol,
                  fmt::format("the head sent a frame of pixel format {} in a {} turn, which asked "
                              "for {}",
                              frame.header.pixel_format, laser ? "profile" : "texture", format));
            if (laser) {
              if (have_profile[std::size_t(pass)][std::size_t(column)]) continue;
              const auto view =
                  acquisition::GreyView::of(frame.pixels, frame.header.width, frame.header.height);
              CapturedProfile p{pass, column, radians, carriage, {}};
              p.points = acquisition::triangulate(acquisition::find_peaks(view, nullptr), geometry, radians,
                                                  carriage);
              result.rows_found += p.points.size();
              journal->append(p);
              have_profile[std::size_t(pass)][std::size_t(column)] = 1;
              profiles.push_back(std::move(p));
            } else {
              const int v_index = column / every;
              if (have_view[std::size_t(pass)][std::size_t(v_index)]) continue;
              TextureView v =
                  acquisition::texture_view(frame.pixels, frame.header.width, frame.header.height,
                                            int(head::bytes_per_pixel(frame.header.pixel_format)));
              v.pass = pass, v.index = v_index;
              v.turntable_rad = radians, v.carriage_mm = carriage;
              journal->append(v);
              have_view[std::size_t(pass)][std::size_t(v_index)] = 1;
              views.push_back(std::move(v));
            }
          }
          if (retaking) {
            retaking = false;
            continue;
          }
          result.turns.push_back(timing);
          motion.wait_move(Axis::turntable);
          head.stop_streaming();
          head.set_laser(false);
          motion.set_laser(false);
          // Grey again, as the head starts: what another client expects.
          if (!laser) (void)head.set_pixel_format(head::pixel_format_grey8);
          journal->flush();
          base_deg += 360.0;
        }
      }
    }
  } catch (const Cancelled&) {
    session.safe_stop();
    journal.reset();
    throw Cancelled(
        fmt::format("scan cancelled with {} of {} profiles captured: laser off, both axes stopped; {}",
                    profiles.size(), std::size_t(passes) * std::size_t(plan_run.n_angle),
                    request.after_interruption.empty()
                        ? fmt::format("scanmesh scan -o {} --resume completes it", request.output.string())
                        : request.after_interruption));
  } catch (const DeviceError& e) {
    session.safe_stop();
    journal.reset();
    if (!request.after_interruption.empty())
      throw DeviceError(e.fault(), fmt::format("{}; {}", e.what(), request.after_interruption));
    throw DeviceError(e.fault(),
                      fmt::format("{}; the {} profiles captured are kept in {}: scanmesh scan -o {} "
                                  "--resume completes the scan",
                                  e.what(), profiles.size(), journal_file.string(), request.output.string()));
  } catch (...) {
    session.safe_stop();
    throw;
  }
  result.capture_s = seconds_since(t_capture);
  // The same grid whatever order the frames came in (a resumed scan's come in two runs).
  std::sort(profiles.begin(), profiles.end(), [](const CapturedProfile& a, const CapturedProfile& b) {
    return std::tie(a.pass, a.index) < std::tie(b.pass, b.index);
  });
  std::sort(views.begin(), views.end(), [](const TextureView& a, const TextureView& b) {
    return std::tie(a.pass, a.index) < std::tie(b.pass, b.index);
  });

  const auto busy = session.host_work();
  const auto t_build = Clock::now();
  ScanGrid grid;
  {
    const auto stage = progress.stage("grid", 1, 1);
    grid = acquisition::build_scan_grid(plan_run, geometry, profiles, views, {}, &result.grid);
  }
  GridMetadata& meta = grid.metadata();
  meta.device_id = result.device;
  meta.calibration_id = fmt::format("{} {}", calibration.device, calibration.created);
  meta.capture_time = acquisition::utc_timestamp();
  meta.notes = request.notes;
  result.build_ms = seconds_since(t_build) * 1000;
  const auto t_save = Clock::now();
  save_scan(grid, request.output);
  result.save_ms = seconds_since(t_save) * 1000;
  // The scan is on disk: its journal has served.
  journal.reset();
  std::error_code ec;
  fs::remove(journal_file, ec);
  return result;
}

}  // namespace scanmesh::app

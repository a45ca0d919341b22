#include "scanmesh/app/calibration_operation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <numbers>
#include <optional>
#include <system_error>
#include <utility>

#include "output_paths.hpp"
#include "scanmesh/acquisition/scan_journal.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/sim/appliance_scene.hpp"

namespace scanmesh::app {

namespace fs = std::filesystem;
using acquisition::GeometryView;
using acquisition::Verdict;

namespace {

constexpr double kDegree = std::numbers::pi / 180;
/// The carriage's height for the board's turns (the turntable and laser stages).
constexpr double kTurnsCarriageMm = 67;

Image grey_image(const std::vector<std::uint8_t>& pixels, int width, int height) {
  Image image(width, height);
  for (std::size_t i = 0; i < pixels.size(); ++i) image.pixels[i] = {pixels[i], pixels[i], pixels[i]};
  return image;
}

Verdict worse(Verdict a, Verdict b) { return std::max(a, b); }

/// Grabs one still frame: the head free-running just long enough for one exposure at rest.
class FrameGrabber {
 public:
  explicit FrameGrabber(ScannerSession& session) : session_(session), head_(session.head()) {
    head_.set_trigger_mode(head::TriggerMode::free_run);
    // Grey, whatever a scan before left the head in: the stages read the board and the stripe in it. A
    // head that does not know the request sends grey anyway; each frame's header says (checked below).
    (void)head_.set_pixel_format(head::pixel_format_grey8);
  }
  drivers::HeadFrame grab(bool laser, std::uint32_t exposure_us) {
    // The wait for the frame is bounded by the head's timeout and feeds the controller's liveness (a
    // board frame can take seconds to render on a slow machine).
    const ScannerSession::HostWork waiting(session_.motion());
    session_.motion().set_laser(laser);
    head_.set_laser(laser);
    head_.set_exposure(std::chrono::microseconds(exposure_us));
    head_.start_streaming();
    drivers::HeadFrame frame = head_.next_frame();
    // A frame exposed before the settings took is skipped: the laser state is in its header.
    for (int tries = 0; frame.header.laser_on != laser && tries < 3; ++tries) frame = head_.next_frame();
    head_.stop_streaming();
    session_.motion().note_progress();
    ++frames_;
    if (frame.header.laser_on != laser)
      throw DeviceError(DeviceFault::protocol,
                        fmt::format("the head kept sending frames with the laser {} after it was switched {}",
                                    laser ? "off" : "on", laser ? "on" : "off"));
    if (frame.header.pixel_format != head::pixel_format_grey8)
      throw DeviceError(DeviceFault::protocol,
                        fmt::format("the head sent a frame of pixel format {} after grey was asked for",
                                    frame.header.pixel_format));
    return frame;
  }
  std::size_t frames() const noexcept { return frames_; }

 private:
  ScannerSession& session_;
  drivers::SensorHead& head_;
  std::size_t frames_ = 0;
};

}  // namespace

ScannerCalibrationResult calibrate_scanner(ScannerSession& session, const ScannerCalibrationRequest& request,
                                           const OperatorStep& step, Progress& progress) {
  if (request.output.empty()) throw ArgumentError("the calibration needs an output file (-o FILE)");
  const CalibrationStages& run = request.stages;
  if (!run.carriage && !run.turntable && !run.laser && !run.camera)
    throw ArgumentError("no calibration stage chosen");
  if (run.camera && !run.all())
    throw ArgumentError(
        "the camera stage changes what every other stage measured through it: calibrate all stages "
        "(scanmesh calibrate all)");
  // What the run will write, checked before anything moves.
  detail::check_output_file(
      request.output, "-o", ".json",
      {{request.device_config, "the device configuration"}, {request.pictures, "the pictures folder"}});
  if (!request.pictures.empty()) {
    std::error_code ec;
    if (fs::exists(request.pictures, ec) && !fs::is_directory(request.pictures, ec))
      throw ArgumentError(fmt::format("--pictures {} is a file: give a folder", request.pictures.string()));
    detail::check_writable_folder(request.pictures, "the stage pictures");
  }
  if (request.camera_views < 6 || request.camera_views > 60)
    throw ArgumentError(fmt::format("{} camera views: use 6 to 60", request.camera_views));
  ScannerCalibrationResult result;
  drivers::SensorHead& head = session.head();
  const head::Identity identity = head.identity();
  result.device = head_identity_text(identity);
  const int width = identity.sensor_width, height = identity.sensor_height;

  // A partial run keeps the other stages of a whole calibration of this head.
  std::optional<acquisition::CalibrationFile> base;
  if (!run.all()) {
    result.base = request.base.empty() ? request.output : request.base;
    if (!fs::exists(result.base))
      throw FileError(
          result.base,
          "does not exist: a run of single stages keeps the others from a calibration of this "
          "scanner; calibrate all stages first (scanmesh calibrate all), or give --calibration FILE");
    base = acquisition::load_calibration(result.base);
    check_calibration_for(*base, result.base, identity, request.device_config);
    result.kept.emplace_back("camera");
    if (!run.carriage) result.kept.emplace_back("carriage");
    if (!run.turntable) result.kept.emplace_back("turntable");
    if (!run.laser) result.kept.emplace_back("laser");
  }
  sim::ApplianceScene* scene = session.simulated_scene();
  // `done`: how far the running stage is when the operator is asked.
  const auto ask = [&](const std::string& instruction, double done = 0) {
    progress.advance(done, instruction);
    if (step) step(instruction);
  };
  const ScannerStatus status = session.status();
  if (status.machine.estop)
    throw DeviceError(DeviceFault::safety, "the e-stop is pressed: release it, then scanmesh device reset");
  if (status.machine.door_open)
    throw DeviceError(DeviceFault::safety, "the door is open: close it to calibrate");

  // Each stage's picture, failed or not (drawn only when there is a folder for it).
  const auto picture = [&](const std::string& name, const std::function<Image()>& draw) {
    if (request.pictures.empty()) return;
    const auto busy = session.host_work();
    std::error_code ec;
    fs::create_directories(request.pictures, ec);
    if (ec) throw FileError(request.pictures, "cannot create the pictures folder: " + ec.message());
    const fs::path path = request.pictures / (name + ".png");
    write_png(draw(), path);
    result.pictures.push_back(path);
  };
  const int stages = int(run.camera) + int(run.carriage) + int(run.turntable) + int(run.laser);
  int stage_number = 0;
  try {
    session.interrupt_with(progress);
    for (const Axis axis : motion::all_axes)
      if (!session.status().axis(axis).homed) session.home(axis);
    FrameGrabber grabber(session);
    // A later stage stands on the earlier ones: a failed one ends the run with its reasons.
    const auto stop_if_failed = [&](Verdict verdict) {
      if (verdict != Verdict::failed) return false;
      result.frames = grabber.frames();
      session.safe_stop();
      return true;
    };

    // 1. The camera: the held board at poses spread over the image.
    acquisition::CameraCalibration camera_kept;
    if (run.camera) {
      std::vector<acquisition::NamedPhoto> photos;
      const auto stage = progress.stage("camera", ++stage_number, stages);
      std::vector<sim::BoardPose> poses;
      const sim::ChessboardTarget held{request.held_board.cols, request.held_board.rows,
                                       request.held_board.square_mm};
      if (scene) poses = sim::held_board_poses(scene->optics().camera, held, request.camera_views, 11);
      for (int k = 0; k < request.camera_views; ++k) {
        const std::string instruction = fmt::format(
            "hold the {}x{} board still before the camera, pose {} of {}: tilted a different way each time, "
            "reaching a different part of the picture",
            request.held_board.cols, request.held_board.rows, k + 1, request.camera_views);
        if (scene) scene->show_held_board(held, poses[std::size_t(k)]);
        ask(instruction);
        const drivers::HeadFrame f = grabber.grab(false, 2000);
        photos.push_back({fmt::format("pose{:02}", k + 1), grey_image(f.pixels, width, height)});
        progress.advance(double(k + 1) / request.camera_views, instruction);
      }
      const auto busy = session.host_work();
      result.camera = acquisition::calibrate_intrinsics(photos, request.held_board, &progress);
      picture("camera", [&] { return acquisition::intrinsics_picture(photos, result.camera); });
      if (stop_if_failed(result.camera.verdict)) return result;
      camera_kept = acquisition::camera_calibration(result.camera);
    } else {
      camera_kept = *base->camera;
      result.camera.camera = camera_kept.intrinsics;
      result.camera.rms_px = camera_kept.rms_px;
      result.camera.verdict = camera_kept.verdict;
      result.camera.views_used = camera_kept.views;
    }
    const acquisition::CameraIntrinsics& camera = camera_kept.intrinsics;

    // The stages kept, as the fits would have given them.
    acquisition::CarriageCalibration carriage;
    acquisition::TurntableCalibration turntable;
    acquisition::LaserCalibration laser;
    if (base) {
      const acquisition::GeometryCalibration& g = *base->geometry;
      // Only the product of direction and scale enters the geometry: kept whole, it is the base's exactly.
      carriage.direction = g.geometry.carriage_direction;
      carriage.scale = 1;
      carriage.report.verdict = g.carriage_verdict;
      turntable.report.verdict = g.turntable_verdict;
      laser.report.verdict = g.laser_verdict;
      carriage.report.residual_mm = g.carriage_residual_mm;
      turntable.axis_point = g.geometry.axis_point;
      turntable.axis_direction = g.geometry.axis_direction;
      turntable.report.residual_mm = g.turntable_residual_mm;
      laser.normal = g.geometry.laser_normal;
      laser.offset_mm = g.geometry.laser_offset_mm;
      laser.report.residual_mm = g.laser_residual_mm;
    }

    // 2..4. The board standing on the turntable: seen from five carriage heights, then turned through
    // 80 degrees with the laser off and on, then moved outwards for more of the sheet.
    sim::TurntableBoard placement;
    placement.board = {request.standing_board.pattern.cols, request.standing_board.pattern.rows,
                       request.standing_board.pattern.square_mm};
    const auto capture = [&](double angle_deg, double carriage_mm, bool with_laser) {
      session.move(Axis::turntable, angle_deg, false);
      session.move(Axis::carriage, carriage_mm, false);
      GeometryView v;
      v.name = fmt::format("{:.0f} deg, {:.0f} mm", angle_deg, carriage_mm);
      // With the laser, both frames at half the exposure, so that the stripe on the white squares stays
      // below the sensor's full well.
      const drivers::HeadFrame off = grabber.grab(false, with_laser ? 1000 : 2000);
      v.board = off.pixels;
      v.turntable_rad =
          off.header.turntable_counts / session.motion().counts_per_unit(Axis::turntable) * kDegree;
      v.carriage_mm = off.header.carriage_counts / session.motion().counts_per_unit(Axis::carriage);
      if (with_laser) v.laser_on = grabber.grab(true, 1000).pixels;
      v.corners = acquisition::find_board_corners(v.board, width, height, request.standing_board.pattern);
      return v;
    };
    // Asked in the first stage that needs the board standing.
    bool board_standing = false;
    const auto stand_board = [&] {
      if (std::exchange(board_standing, true)) return;
      if (scene) scene->show_standing_board(placement);
      ask(
          fmt::format("stand the {}x{} board upright on the turntable, its face {:.0f} mm from the axis, "
                      "facing the camera",
                      placement.board.cols, placement.board.rows, placement.radius_mm));
    };
    std::vector<GeometryView> lift, turns, sheet;
    if (run.carriage) {
      {
        const auto stage = progress.stage("carriage", ++stage_number, stages);
        stand_board();
        const std::vector<double> heights{55, 61, 67, 73, 79};
        for (std::size_t i = 0; i < heights.size(); ++i) {
          lift.push_back(capture(0, heights[i], false));
          progress.advance(double(i + 1) / double(heights.size()), lift.back().name);
        }
      }
      auto busy = session.host_work();
      carriage = acquisition::calibrate_carriage(lift, camera, request.standing_board);
      busy.reset();
      result.carriage = carriage.report;
      picture("carriage", [&] {
        return acquisition::stage_picture(result.carriage, lift, camera, request.standing_board, {&carriage});
      });
      if (stop_if_failed(result.carriage.verdict)) return result;
      // A kept axis was found at the turns' carriage height and carried down to the carriage at 0 with
      // the old carriage: carried with the new one instead, it stays where it was measured.
      if (base && !run.turntable)
        turntable.axis_point += kTurnsCarriageMm * (carriage.scale * carriage.direction -
                                                    base->geometry->geometry.carriage_direction);
    }
    std::optional<Progress::Scope> stage;
    if (run.turntable || run.laser) {
      // The turns serve both stages: the laser's views start with them.
      stage.emplace(progress.stage(run.turntable ? "turntable" : "laser", ++stage_number, stages));
      stand_board();
      for (int k = -4; k <= 4; ++k) {
        // The stripe only where the laser stage runs.
        turns.push_back(capture(k * 10.0, kTurnsCarriageMm, run.laser));
        progress.advance(double(k + 5) / (run.turntable ? 9 : 14), turns.back().name);
      }
      if (run.turntable) stage.reset();
    }
    if (run.turntable) {
      auto busy = session.host_work();
      turntable = acquisition::calibrate_turntable(turns, camera, request.standing_board, carriage);
      busy.reset();
      result.turntable = turntable.report;
      picture("turntable", [&] {
        return acquisition::stage_picture(result.turntable, turns, camera, request.standing_board,
                                          {&carriage, &turntable});
      });
      if (stop_if_failed(result.turntable.verdict)) return result;
    }
    if (run.laser) {
      {
        if (!stage) stage.emplace(progress.stage("laser", ++stage_number, stages));
        sheet = turns;
        sim::TurntableBoard outer = placement;
        outer.radius_mm = 75;
        if (scene) scene->show_standing_board(outer);
        ask(fmt::format("move the board outwards: its face {:.0f} mm from the axis", outer.radius_mm),
            run.turntable ? 0.0 : 9.0 / 14);
        for (int k = -4; k <= 0; ++k) {
          sheet.push_back(capture(k * 10.0, kTurnsCarriageMm, true));
          progress.advance(run.turntable ? double(k + 5) / 5 : double(k + 14) / 14, sheet.back().name);
        }
        stage.reset();
      }
      auto busy = session.host_work();
      laser = acquisition::calibrate_laser(sheet, camera, request.standing_board);
      busy.reset();
      result.laser = laser.report;
      picture("laser", [&] {
        return acquisition::stage_picture(result.laser, sheet, camera, request.standing_board,
                                          {nullptr, nullptr, &laser});
      });
      if (stop_if_failed(result.laser.verdict)) return result;
    }
    head.set_laser(false);
    session.motion().set_laser(false);
    if (scene) scene->show_figure();
    ask("take the board off the turntable");
    session.move(Axis::turntable, 0, false);
    result.frames = grabber.frames();

    const Verdict geometry_verdict =
        worse(carriage.report.verdict, worse(turntable.report.verdict, laser.report.verdict));
    result.verdict = worse(camera_kept.verdict, geometry_verdict);
    if (result.verdict == Verdict::failed) return result;
    acquisition::CalibrationFile file;
    file.device = result.device;
    file.created = acquisition::utc_timestamp();
    file.camera = camera_kept;
    file.geometry =
        acquisition::GeometryCalibration{acquisition::assemble_geometry(camera, carriage, turntable, laser),
                                         laser.report.residual_mm,
                                         turntable.report.residual_mm,
                                         carriage.report.residual_mm,
                                         geometry_verdict,
                                         laser.report.verdict,
                                         turntable.report.verdict,
                                         carriage.report.verdict};
    acquisition::save_calibration(file, request.output);
    result.output = request.output;
  } catch (const Cancelled&) {
    session.safe_stop();
    throw Cancelled("calibration cancelled: laser off, both axes stopped; no calibration written");
  } catch (...) {
    session.safe_stop();
    throw;
  }
  return result;
}

ValidationResult validate_calibration(ScannerSession& session, const ValidationRequest& request,
                                      const OperatorStep& step, Progress& progress) {
  if (request.references.empty()) throw ArgumentError("nothing to validate: name a reference object");
  if (request.columns < 32 || request.columns > 512 || 512 % request.columns != 0)
    throw ArgumentError(fmt::format("{} columns: use 32, 64, 128, 256 or 512", request.columns));
  std::vector<const acquisition::ReferenceObject*> objects;
  for (const std::string& name : request.references) objects.push_back(&acquisition::reference_object(name));
  std::error_code ec;
  if (fs::exists(request.folder, ec) && !fs::is_directory(request.folder, ec))
    throw ArgumentError(
        fmt::format("-o {} is a file: give a folder for the validation scans", request.folder.string()));
  // The calibration as each scan will check it, before the operator is asked to do anything.
  if (!fs::exists(request.calibration))
    throw FileError(
        request.calibration,
        "does not exist: calibrate the scanner first (scanmesh calibrate all), or give --calibration "
        "FILE");
  check_calibration_for(acquisition::load_calibration(request.calibration), request.calibration,
                        session.head().identity(), request.device_config);
  ValidationResult result;
  result.verdict = Verdict::good;
  sim::ApplianceScene* scene = session.simulated_scene();
  // The simulated turntable shows the figure again however the validation ends.
  struct FigureBack {
    sim::ApplianceScene* scene;
    ~FigureBack() {
      if (scene) scene->show_figure();
    }
  } figure_back{scene};
  const int count = int(objects.size());
  for (int k = 0; k < count; ++k) {
    const acquisition::ReferenceObject& object = *objects[std::size_t(k)];
    const auto stage = progress.stage(object.name, k + 1, count);
    const std::string instruction = "stand " + object.description;
    progress.advance(0, instruction);
    if (scene) scene->show_reference(object.name);
    if (step) step(instruction);
    fs::create_directories(request.folder, ec);
    if (ec) throw FileError(request.folder, "cannot create the folder: " + ec.message());
    ScanRequest scan;
    scan.output = request.folder / (object.name + ".scan");
    scan.calibration = request.calibration;
    scan.device_config = request.device_config;
    scan.plan.n_angle = request.columns;
    scan.plan.texture_views = std::max(1, request.columns / 32);
    scan.notes = "calibration validation: " + object.name;
    scan.after_interruption = "scanmesh calibrate validate measures the references again from the start";
    fs::remove(acquisition::journal_path(scan.output), ec);  // a validation starts over, it resumes nothing
    const ScanResult scanned = run_scan(session, scan, progress);
    ReferenceReport report;
    report.name = object.name;
    report.description = object.description;
    report.certified_mm = object.radius_mm;
    report.scan = scanned.output;
    result.device = scanned.device;
    result.calibration = scanned.calibration;
    try {
      report.fit = acquisition::fit_reference(load_scan(scanned.output), object, &scanned.grid.filled);
      const double rms = report.fit.rms_mm, max = report.fit.max_mm;
      report.verdict = rms < 0.1 && max < 0.3   ? Verdict::good
                       : rms < 0.2 && max < 0.6 ? Verdict::marginal
                                                : Verdict::failed;
      if (report.verdict != Verdict::good)
        report.reason = fmt::format(
            "{} measures {:.3f} mm rms, {:.3f} mm at worst against its certified {:.1f} mm radius (fitted "
            "{:.3f} mm; good is within 0.1 mm rms and 0.3 mm): check that it stands upright and clean, then "
            "run scanmesh calibrate all again",
            object.name, rms, max, object.radius_mm, report.fit.fitted_radius_mm);
    } catch (const ArgumentError& e) {
      report.verdict = Verdict::failed;
      report.reason = std::string(e.what()) + ": stand it on the turntable's centre and validate again";
    }
    result.verdict = worse(result.verdict, report.verdict);
    result.references.push_back(std::move(report));
  }
  if (step) step("put the figure back on the turntable");
  return result;
}

}  // namespace scanmesh::app

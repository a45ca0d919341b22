#include "scanmesh/app/calibration_operation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <numbers>
#include <system_error>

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
  // What the run will write, checked before anything moves.
  detail::check_output_file(
      request.output, "-o", ".json",
      {{request.device_config, "the device configuration"}, {request.pictures, "the pictures folder"}});
  if (!request.pictures.empty()) {
    std::error_code ec;
    if (fs::exists(request.pictures, ec) && !fs::is_directory(request.pictures, ec))
      throw ArgumentError(fmt::format("--pictures {} is a file: give a folder", request.pictures.string()));
  }
  if (request.camera_views < 6 || request.camera_views > 60)
    throw ArgumentError(fmt::format("{} camera views: use 6 to 60", request.camera_views));
  ScannerCalibrationResult result;
  drivers::SensorHead& head = session.head();
  const head::Identity identity = head.identity();
  result.device = head_identity_text(identity);
  const int width = identity.sensor_width, height = identity.sensor_height;
  sim::ApplianceScene* scene = session.simulated_scene();
  const auto ask = [&](const std::string& instruction) {
    progress.advance(0, instruction);
    if (step) step(instruction);
  };
  const ScannerStatus status = session.status();
  if (status.machine.estop)
    throw ArgumentError("the e-stop is pressed: release it, then scanmesh device reset");
  if (status.machine.door_open) throw ArgumentError("the door is open: close it to calibrate");

  constexpr int kStages = 4;
  try {
    session.interrupt_with(progress);
    for (const Axis axis : motion::all_axes)
      if (!session.status().axis(axis).homed) session.home(axis);
    FrameGrabber grabber(session);

    // 1. The camera: the held board at poses spread over the image.
    std::vector<acquisition::NamedPhoto> photos;
    {
      const auto stage = progress.stage("camera", 1, kStages);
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
      if (!request.pictures.empty()) {
        std::error_code ec;
        fs::create_directories(request.pictures, ec);
        if (ec) throw FileError(request.pictures, "cannot create the pictures folder: " + ec.message());
        const fs::path picture = request.pictures / "camera.png";
        write_png(acquisition::intrinsics_picture(photos, result.camera), picture);
        result.pictures.push_back(picture);
      }
      if (result.camera.verdict == Verdict::failed) {
        result.frames = grabber.frames();
        session.safe_stop();
        return result;
      }
    }
    const acquisition::CameraIntrinsics& camera = result.camera.camera;

    // 2..4. The board standing on the turntable: seen from five carriage heights, then turned through
    // 80 degrees with the laser off and on, then moved outwards for more of the sheet.
    sim::TurntableBoard placement;
    placement.board = {request.standing_board.pattern.cols, request.standing_board.pattern.rows,
                       request.standing_board.pattern.square_mm};
    const auto capture = [&](double angle_deg, double carriage_mm, bool laser) {
      session.move(Axis::turntable, angle_deg, false);
      session.move(Axis::carriage, carriage_mm, false);
      GeometryView v;
      v.name = fmt::format("{:.0f} deg, {:.0f} mm", angle_deg, carriage_mm);
      // With the laser, both frames at half the exposure, so that the stripe on the white squares stays
      // below the sensor's full well.
      const drivers::HeadFrame off = grabber.grab(false, laser ? 1000 : 2000);
      v.board = off.pixels;
      v.turntable_rad =
          off.header.turntable_counts / session.motion().counts_per_unit(Axis::turntable) * kDegree;
      v.carriage_mm = off.header.carriage_counts / session.motion().counts_per_unit(Axis::carriage);
      if (laser) v.laser_on = grabber.grab(true, 1000).pixels;
      v.corners = acquisition::find_board_corners(v.board, width, height, request.standing_board.pattern);
      return v;
    };
    std::vector<GeometryView> lift, turns, sheet;
    {
      const auto stage = progress.stage("carriage", 2, kStages);
      if (scene) scene->show_standing_board(placement);
      ask(
          fmt::format("stand the {}x{} board upright on the turntable, its face {:.0f} mm from the axis, "
                      "facing the camera",
                      placement.board.cols, placement.board.rows, placement.radius_mm));
      const std::vector<double> heights{55, 61, 67, 73, 79};
      for (std::size_t i = 0; i < heights.size(); ++i) {
        lift.push_back(capture(0, heights[i], false));
        progress.advance(double(i + 1) / double(heights.size()), lift.back().name);
      }
    }
    auto busy = session.host_work();
    const acquisition::CarriageCalibration carriage =
        acquisition::calibrate_carriage(lift, camera, request.standing_board);
    busy.reset();
    result.carriage = carriage.report;
    // A later stage stands on the earlier ones: a failed one ends the run with its reasons.
    const auto stop_if_failed = [&](const acquisition::StageReport& report) {
      if (report.verdict != Verdict::failed) return false;
      result.frames = grabber.frames();
      session.safe_stop();
      return true;
    };
    if (stop_if_failed(result.carriage)) return result;
    {
      const auto stage = progress.stage("turntable", 3, kStages);
      for (int k = -4; k <= 4; ++k) {
        turns.push_back(capture(k * 10.0, 67, true));
        progress.advance(double(k + 5) / 9, turns.back().name);
      }
    }
    busy = session.host_work();
    const acquisition::TurntableCalibration turntable =
        acquisition::calibrate_turntable(turns, camera, request.standing_board, carriage);
    busy.reset();
    result.turntable = turntable.report;
    if (stop_if_failed(result.turntable)) return result;
    {
      const auto stage = progress.stage("laser", 4, kStages);
      sheet = turns;
      sim::TurntableBoard outer = placement;
      outer.radius_mm = 75;
      if (scene) scene->show_standing_board(outer);
      ask(fmt::format("move the board outwards: its face {:.0f} mm from the axis", outer.radius_mm));
      for (int k = -4; k <= 0; ++k) {
        sheet.push_back(capture(k * 10.0, 67, true));
        progress.advance(double(k + 5) / 5, sheet.back().name);
      }
    }
    busy = session.host_work();
    const acquisition::LaserCalibration laser =
        acquisition::calibrate_laser(sheet, camera, request.standing_board);
    busy.reset();
    result.laser = laser.report;
    if (stop_if_failed(result.laser)) return result;
    head.set_laser(false);
    session.motion().set_laser(false);
    if (scene) scene->show_figure();
    ask("take the board off the turntable");
    session.move(Axis::turntable, 0, false);
    result.frames = grabber.frames();

    result.verdict =
        worse(result.camera.verdict,
              worse(result.carriage.verdict, worse(result.turntable.verdict, result.laser.verdict)));
    if (result.verdict == Verdict::failed) return result;
    acquisition::CalibrationFile file;
    file.device = result.device;
    file.created = acquisition::utc_timestamp();
    file.camera = acquisition::camera_calibration(result.camera);
    file.geometry = acquisition::GeometryCalibration{
        acquisition::assemble_geometry(camera, carriage, turntable, laser), result.laser.residual_mm,
        result.turntable.residual_mm, result.carriage.residual_mm,
        worse(result.carriage.verdict, worse(result.turntable.verdict, result.laser.verdict))};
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

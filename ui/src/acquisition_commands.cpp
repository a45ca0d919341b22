// `scanmesh peaks` (the laser stripe in a photo or frame), `scanmesh calibrate` (the calibration stages:
// the camera's intrinsics from photos of a chessboard, or every stage on the scanner) and `scanmesh scan`.
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <ostream>

#include <unistd.h>

#include <array>
#include <iostream>

#include "scanmesh/app/acquisition_operations.hpp"
#include "scanmesh/app/calibration_operation.hpp"
#include "scanmesh/app/device_operations.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/app/views.hpp"
#include "scanmesh/base/error.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

struct PeaksOptions {
  std::string image, off, channel = "auto", estimator = "com", overlay;
  int min_peak = acquisition::PeakOptions{}.min_peak;
  int max_width = acquisition::PeakOptions{}.max_width;
  bool json = false;
};

struct IntrinsicsOptions {
  std::string images, pattern, output = "camera-calibration.json", picture;
  double square_mm = 0;
  bool json = false;
};

void print_peaks(std::ostream& out, const app::PeaksResult& r) {
  const acquisition::PeakCounts& c = r.counts;
  out << fmt::format("{}: {} x {}, {} channel{}, {} estimator\n", r.image.string(), r.width, r.height,
                     r.channel, r.off.empty() ? "" : fmt::format(", minus {}", r.off.string()),
                     to_string(r.estimator));
  out << fmt::format("stripe found in {} of {} rows; rejected: {} wide, {} saturated, {} double, {} weak\n",
                     c.found, r.height, c.wide, c.saturated, c.double_peak, c.weak);
  float lo = 1e9f, hi = -1e9f;
  for (const auto& p : r.peaks)
    if (p.status == acquisition::PeakStatus::found) lo = std::min(lo, p.x), hi = std::max(hi, p.x);
  if (c.found > 0) out << fmt::format("centres from x = {:.2f} to {:.2f} px\n", lo, hi);
  if (!r.overlay.empty()) out << "wrote " << r.overlay.string() << "\n";
}

void print_intrinsics(std::ostream& out, const app::IntrinsicsResult& r) {
  const acquisition::IntrinsicsReport& rep = r.report;
  out << fmt::format("intrinsics from {} photos in {} ({} x {} inner corners, {:g} mm squares)\n",
                     rep.views.size(), r.images.string(), rep.pattern.cols, rep.pattern.rows,
                     rep.pattern.square_mm);
  for (const auto& v : rep.views) {
    if (v.used)
      out << fmt::format("  {:<24} {:6.3f} px{}\n", v.name, v.rms_px,
                         v.problem.empty() ? "" : "  " + v.problem);
    else
      out << fmt::format("  {:<24} not used: {}\n", v.name, v.problem);
  }
  if (rep.verdict != acquisition::Verdict::failed) {
    const auto& k = rep.camera;
    out << fmt::format(
        "camera {} x {}: fx {:.2f}  fy {:.2f}  cx {:.2f}  cy {:.2f}  (std {:.2f} {:.2f} {:.2f} {:.2f} px)\n",
        k.width, k.height, k.fx, k.fy, k.cx, k.cy, rep.std_px[0], rep.std_px[1], rep.std_px[2],
        rep.std_px[3]);
    out << fmt::format("distortion k1 {:.4f}  k2 {:.4f}  p1 {:.5f}  p2 {:.5f}  k3 {:.4f}\n", k.distortion[0],
                       k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]);
    out << fmt::format(
        "reprojection error {:.3f} px rms over {} views; the boards covered {:.0f} % of the image\n",
        rep.rms_px, rep.views_used, 100 * rep.coverage);
  }
  out << "verdict: " << to_string(rep.verdict) << "\n";
  for (const auto& reason : rep.reasons) out << "  - " << reason << "\n";
  if (!r.output.empty()) out << "wrote " << r.output.string() << "\n";
  if (!r.picture.empty()) out << "wrote " << r.picture.string() << "\n";
}

void print_stage(std::ostream& out, const acquisition::StageReport& r) {
  out << fmt::format("  {:<10} {:<8} residual {:.4f} mm, {} of {} views\n", r.stage, to_string(r.verdict),
                     r.residual_mm, r.views_used, r.views);
  for (const auto& reason : r.reasons) out << "    - " << reason << "\n";
  for (std::size_t i = 0; i < r.view_problems.size(); ++i)
    if (!r.view_problems[i].empty()) out << "    view " << i + 1 << ": " << r.view_problems[i] << "\n";
}

void print_scanner_calibration(std::ostream& out, const app::ScannerCalibrationResult& r) {
  out << fmt::format("calibration of {} from {} frames\n", r.device, r.frames);
  if (!r.kept.empty()) {
    std::string kept;
    for (const auto& k : r.kept) kept += (kept.empty() ? "" : ", ") + k;
    out << fmt::format("  kept from {}: {} (camera reprojection {:.3f} px)\n", r.base.string(), kept,
                       r.camera.rms_px);
  } else {
    out << fmt::format(
        "  {:<10} {:<8} reprojection {:.3f} px, {} of {} views, fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f}\n",
        "camera", to_string(r.camera.verdict), r.camera.rms_px, r.camera.views_used, r.camera.views.size(),
        r.camera.camera.fx, r.camera.camera.fy, r.camera.camera.cx, r.camera.camera.cy);
    for (const auto& reason : r.camera.reasons) out << "    - " << reason << "\n";
  }
  if (r.camera.verdict != acquisition::Verdict::failed)
    for (const auto* s : {&r.carriage, &r.turntable, &r.laser})
      if (!s->stage.empty()) print_stage(out, *s);
  out << "verdict: " << to_string(r.verdict) << "\n";
  if (!r.output.empty()) out << "wrote " << r.output.string() << "\n";
  for (const auto& p : r.pictures) out << "wrote " << p.string() << "\n";
}

void print_scan(std::ostream& out, const app::ScanResult& r) {
  const acquisition::GridReport& g = r.grid;
  std::string heights;
  for (const double c : r.plan.carriage_mm)
    heights += fmt::format("{}{:.1f} mm", heights.empty() ? "" : ", ", c);
  out << fmt::format("scanned {} angles x {} rows in {} carriage passes ({}), {} frames in {:.1f} s\n",
                     r.plan.n_angle, r.plan.n_height, r.plan.carriage_mm.size(), heights, r.frames,
                     r.capture_s);
  for (const app::TurnTiming& t : r.turns)
    if (t.laser && t.frames > 1)
      out << fmt::format(
          "  pass {} profiles: {} frames at {:.1f} degrees/s, {:.2f} s of exposures ({:.1f} "
          "frames/s; the camera takes {:.0f})\n",
          t.pass + 1, t.frames, t.degrees_per_s, t.exposure_span_s,
          double(t.frames - 1) / std::max(t.exposure_span_s, 1e-9), r.frame_rate);
  if (r.colour_texture)
    out << (*r.colour_texture
                ? "  texture in colour\n"
                : "  texture in grey: the sensor head sends no colour frames (it refused RGB)\n");
  for (const auto& reason : r.retake_reasons) out << "  a turn was taken again: " << reason << "\n";
  if (r.resumed_profiles + r.resumed_views > 0)
    out << fmt::format("resumed: {} profiles and {} texture views from the journal of the interrupted scan\n",
                       r.resumed_profiles, r.resumed_views);
  out << fmt::format(
      "grid: {} cells valid ({:.1f} %), {} void; {} small voids filled, {} left (largest {} cells)\n",
      g.valid_cells,
      100.0 * double(g.valid_cells) / double(std::max<std::size_t>(g.valid_cells + g.void_cells, 1)),
      g.void_cells, g.filled_cells, g.large_voids, g.largest_void);
  for (const auto& note : g.notes) out << "  " << note << "\n";
  out << fmt::format("device {}, calibration of {}\n", r.device, r.calibration);
  out << "wrote " << r.output.string() << "\n";
}

void print_validation(std::ostream& out, const app::ValidationResult& r) {
  for (const app::ReferenceReport& ref : r.references) {
    out << fmt::format(
        "{}: {} cells, radius error {:.3f} mm rms, {:.3f} mm max (fitted {:.3f} mm, certified "
        "{:.1f}; centre {:.2f}, {:.2f} mm from the axis): {}\n",
        ref.name, ref.fit.cells, ref.fit.rms_mm, ref.fit.max_mm, ref.fit.fitted_radius_mm, ref.certified_mm,
        ref.fit.centre_x_mm, ref.fit.centre_y_mm, acquisition::to_string(ref.verdict));
    if (!ref.reason.empty()) out << "  " << ref.reason << "\n";
    out << "  wrote " << ref.scan.string() << "\n";
  }
  out << fmt::format("validation: {} (device {}, calibration of {})\n", acquisition::to_string(r.verdict),
                     r.device, r.calibration);
}

/// The operator at this terminal: the instruction on `out` (stdout, or stderr when stdout carries JSON),
/// then Enter when it is done.
app::OperatorStep terminal_operator(std::ostream& out, bool simulated) {
  if (simulated)
    return [&out](const std::string& instruction) {
      out << "  (the simulated operator) " << instruction << "\n";
    };
  if (::isatty(STDIN_FILENO) != 1)
    throw ArgumentError(
        "an operator places the boards and the reference objects, and standard input is not a terminal: run "
        "it at one");
  return [&out](const std::string& instruction) {
    out << instruction << "; then press Enter" << std::endl;
    std::string line;
    if (!std::getline(std::cin, line))
      throw Cancelled("calibration cancelled at the operator's step: laser off, both axes stopped");
  };
}

}  // namespace

void add_acquisition_commands(CLI::App& app, Action& action) {
  {
    auto* cmd =
        app.add_subcommand("peaks", "Find the laser stripe's centre in every row of a photo or frame");
    auto o = std::make_shared<PeaksOptions>();
    cmd->add_option("IMAGE", o->image, "A PNG or JPEG photo or camera frame with the laser on")->required();
    CLI::Option* off_given = cmd->add_option(
        "--off", o->off, "The same view with the laser off, subtracted first (ambient light removed)");
    cmd->add_option("--channel", o->channel, "The laser's colour channel on a colour photo (auto picks it)")
        ->check(CLI::IsMember({"red", "green", "auto"}));
    cmd->add_option("--estimator", o->estimator, "The subpixel estimator")
        ->check(CLI::IsMember({"com", "gaussian", "blais-rioux"}));
    cmd->add_option("--min-peak", o->min_peak, "The weakest accepted peak above its background, grey levels")
        ->check(CLI::Range(1, 255));
    cmd->add_option("--max-width", o->max_width, "The widest accepted stripe, pixels at half its peak")
        ->check(CLI::Range(1, 255));
    cmd->add_option("-o,--output", o->overlay,
                    "The picture of what was found (PNG; default IMAGE's name with -peaks.png, here)");
    cmd->add_flag("--json", o->json, "Print the centre or the rejection of every row as JSON");
    cmd->callback([&action, o, off_given] {
      action = [o, off_given](CommandContext& ctx) {
        if (o->image.empty()) throw ArgumentError("IMAGE is an empty path");
        if (off_given->count() > 0 && o->off.empty()) throw ArgumentError("--off is an empty path");
        app::PeaksRequest request;
        request.image = o->image;
        request.off = o->off;
        request.channel = acquisition::parse_channel(o->channel);
        request.options.estimator = acquisition::parse_estimator(o->estimator);
        request.options.min_peak = o->min_peak;
        request.options.max_width = o->max_width;
        request.overlay = o->overlay.empty()
                              ? std::filesystem::path(request.image.stem().string() + "-peaks.png")
                              : std::filesystem::path(o->overlay);
        const app::PeaksResult r = app::find_photo_peaks(request);
        if (o->json)
          ctx.out << app::to_json(r).dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
        else
          print_peaks(ctx.out, r);
      };
    });
  }
  {
    auto* calibrate = app.add_subcommand(
        "calibrate", "Calibrate the scanner (its camera, carriage, turntable and laser) and check it");
    calibrate->require_subcommand(1);
    auto* cmd = calibrate->add_subcommand(
        "intrinsics",
        "The camera's focal lengths, principal point and distortion from photos of a chessboard");
    auto o = std::make_shared<IntrinsicsOptions>();
    cmd->add_option("--images", o->images, "A folder of PNG or JPEG photos of the board")->required();
    cmd->add_option("--pattern", o->pattern, "The board's inner corners as COLSxROWS, e.g. 9x6")->required();
    cmd->add_option("--square", o->square_mm, "The side of one printed square, mm")
        ->required()
        ->check(finite_in(0.5, 1000.0));
    cmd->add_option("-o,--output", o->output, "The calibration file written when the verdict is not failed")
        ->capture_default_str();
    CLI::Option* picture_given =
        cmd->add_option("--picture", o->picture,
                        "The contact sheet of detected corners (PNG; default the output's name with .png)");
    cmd->add_flag("--json", o->json, "Print the camera, each view's error and the verdict as JSON");
    cmd->callback([&action, o, picture_given] {
      action = [o, picture_given](CommandContext& ctx) {
        if (o->output.empty()) throw ArgumentError("--output is an empty path");
        if (picture_given->count() > 0 && o->picture.empty())
          throw ArgumentError("--picture is an empty path");
        if (o->images.empty()) throw ArgumentError("--images is an empty path");
        ctx.listen_for_interrupt();
        if (o->json) ctx.keep_stdout_for_json();
        app::IntrinsicsRequest request;
        request.images = o->images;
        request.pattern = acquisition::ChessboardPattern::parse(o->pattern, o->square_mm);
        request.output = o->output;
        request.picture = o->picture.empty() ? std::filesystem::path(o->output).replace_extension(".png")
                                             : std::filesystem::path(o->picture);
        const app::IntrinsicsResult r = app::calibrate_intrinsics_from_photos(request, &ctx.progress);
        if (o->json)
          ctx.out << app::to_json(r).dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
        else
          print_intrinsics(ctx.out, r);
        if (r.report.verdict == acquisition::Verdict::failed)
          throw FileError(request.images, "the photos do not calibrate: " + r.report.reasons.front());
      };
    });
    // The stages on the scanner: every one, or one geometry stage with the others kept from a calibration.
    struct StageVerb {
      const char* name;
      const char* help;
      app::CalibrationStages stages;
    };
    const std::array<StageVerb, 4> verbs{{
        {"all",
         "Every stage on the scanner: the camera, the carriage, the turntable's axis and the laser plane",
         {}},
        {"carriage",
         "The carriage's direction and scale again, the other stages kept from the calibration",
         {false, true, false, false}},
        {"turntable",
         "The turntable's axis again, the other stages kept from the calibration",
         {false, false, true, false}},
        {"laser",
         "The laser plane again, the other stages kept from the calibration",
         {false, false, false, true}},
    }};
    for (const StageVerb& verb : verbs) {
      auto* cmd_stage = calibrate->add_subcommand(verb.name, verb.help);
      auto config = add_config_option(cmd_stage);
      auto output = std::make_shared<std::string>("calibration.json");
      auto base = std::make_shared<std::string>();
      auto pictures = std::make_shared<std::string>();
      auto json = std::make_shared<bool>(false);
      const bool partial = !verb.stages.all();
      cmd_stage
          ->add_option("-o,--output", *output,
                       partial ? "The calibration file written unless the stage fails (by default it is also "
                                 "the one whose other stages are kept)"
                               : "The calibration file written unless a stage fails")
          ->capture_default_str();
      CLI::Option* base_option = nullptr;
      if (partial)
        base_option = cmd_stage->add_option(
            "--calibration", *base,
            "The calibration whose camera and other stages are kept (default: the output)");
      cmd_stage->add_option("--pictures", *pictures,
                            "A folder for the stage pictures (default: beside the output)");
      cmd_stage->add_flag("--json", *json, "Print every stage's residuals and verdict as JSON");
      const app::CalibrationStages stages = verb.stages;
      cmd_stage->callback([&action, config, output, base, base_option, pictures, json, stages] {
        // Given empty (an unset variable in a script), it must not silently become the output file.
        if (base_option != nullptr && base_option->count() > 0 && base->empty())
          throw CLI::ValidationError("--calibration", "an empty path names no calibration");
        action = [config, output, base, pictures, json, stages](CommandContext& ctx) {
          if (output->empty()) throw ArgumentError("--output is an empty path");
          ctx.listen_for_interrupt(true);
          if (*json) ctx.keep_stdout_for_json();
          const auto session = app::ScannerSession::open(app::device_config(*config));
          app::ScannerCalibrationRequest request;
          request.output = *output;
          request.device_config = *config;
          request.stages = stages;
          request.base = *base;
          request.pictures = pictures->empty()
                                 ? std::filesystem::path(*output).parent_path() /
                                       (std::filesystem::path(*output).stem().string() + "-pictures")
                                 : std::filesystem::path(*pictures);
          const app::ScannerCalibrationResult r = app::calibrate_scanner(
              *session, request, terminal_operator(*json ? ctx.err : ctx.out, session->simulated()),
              ctx.progress);
          if (*json)
            ctx.out << app::to_json(r).dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
          else
            print_scanner_calibration(ctx.out, r);
          if (r.verdict == acquisition::Verdict::failed)
            throw DeviceError(DeviceFault::refused,
                              "the scanner did not calibrate: see the failed stage's reasons above");
        };
      });
    }
    {
      auto* validate = calibrate->add_subcommand(
          "validate",
          "Scan the reference cylinder and sphere and measure them against their certified radii");
      auto config = add_config_option(validate);
      auto request = std::make_shared<app::ValidationRequest>();
      auto calibration = std::make_shared<std::string>(request->calibration.string());
      auto folder = std::make_shared<std::string>(request->folder.string());
      auto json = std::make_shared<bool>(false);
      validate->add_option("--calibration", *calibration, "The calibration to check (scanmesh calibrate all)")
          ->capture_default_str();
      validate->add_option("-o,--output", *folder, "A folder for the reference scans")->capture_default_str();
      validate->add_option("--reference", request->references,
                           "calibration-cylinder or calibration-sphere (repeatable; default both)");
      validate->add_option("--columns", request->columns, "Columns of each reference scan: 32 to 512")
          ->capture_default_str();
      validate->add_flag("--json", *json, "Print each reference's fit and verdict as JSON");
      validate->callback([&action, config, request, calibration, folder, json] {
        action = [config, request, calibration, folder, json](CommandContext& ctx) {
          if (calibration->empty()) throw ArgumentError("--calibration is an empty path");
          if (folder->empty()) throw ArgumentError("--output is an empty path");
          ctx.listen_for_interrupt(true);
          if (*json) ctx.keep_stdout_for_json();
          const auto session = app::ScannerSession::open(app::device_config(*config));
          request->calibration = *calibration;
          request->folder = *folder;
          request->device_config = *config;
          const app::ValidationResult r = app::validate_calibration(
              *session, *request, terminal_operator(*json ? ctx.err : ctx.out, session->simulated()),
              ctx.progress);
          if (*json)
            ctx.out << app::to_json(r).dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
          else
            print_validation(ctx.out, r);
          if (r.verdict == acquisition::Verdict::failed)
            throw DeviceError(DeviceFault::refused,
                              "the calibration does not measure the references: see the reasons above");
        };
      });
    }
  }
  {
    auto* cmd =
        app.add_subcommand("scan", "Scan the figure on the turntable into a 512 x 512 cylindrical grid");
    auto config = add_config_option(cmd);
    auto output = std::make_shared<std::string>();
    auto calibration = std::make_shared<std::string>("calibration.json");
    auto json = std::make_shared<bool>(false);
    auto resume = std::make_shared<bool>(false);
    cmd->add_option("-o,--output", *output, "The scan written at the end (.scan)")->required();
    cmd->add_flag("--resume", *resume,
                  "Complete the scan an interruption left (its journal, OUTPUT.journal), with its plan");
    cmd->add_option("--calibration", *calibration, "The scanner's calibration (scanmesh calibrate all)")
        ->capture_default_str();
    cmd->add_flag("--json", *json, "Print the scan's summary as JSON");
    cmd->callback([&action, config, output, calibration, json, resume] {
      action = [config, output, calibration, json, resume](CommandContext& ctx) {
        if (output->empty()) throw ArgumentError("--output is an empty path");
        if (calibration->empty()) throw ArgumentError("--calibration is an empty path");
        ctx.listen_for_interrupt(true);
        if (*json) ctx.keep_stdout_for_json();
        const auto session = app::ScannerSession::open(app::device_config(*config));
        app::ScanRequest request;
        request.output = *output;
        request.calibration = *calibration;
        request.device_config = *config;
        request.resume = *resume;
        const app::ScanResult r = app::run_scan(*session, request, ctx.progress);
        if (*json)
          ctx.out << app::to_json(r).dump(1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
        else
          print_scan(ctx.out, r);
      };
    });
  }
}

}  // namespace scanmesh::ui

// `scanmesh peaks` (the laser stripe in a photo or frame) and `scanmesh calibrate` (the calibration
// stages; today the camera's intrinsics from photos of a chessboard).
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/acquisition_operations.hpp"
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
    auto* calibrate = app.add_subcommand("calibrate", "Calibrate the scanner's camera");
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
  }
}

}  // namespace scanmesh::ui

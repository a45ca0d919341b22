#include "scanmesh/acquisition/calibration_file.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/json_fields.hpp"

namespace scanmesh::acquisition {

namespace {

using json_fields::fail;
using json_fields::member;
using json_fields::reject_unknown_keys;

constexpr std::string_view format_name = "scanmesh-calibration";

double number(const nlohmann::json& obj, const char* key, const std::filesystem::path& src,
              const std::string& where, double lo, double hi) {
  const nlohmann::json& v = member(obj, key, src, where);
  if (!v.is_number()) fail(src, where + "." + key, "must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < lo || d > hi)
    fail(src, where + "." + key, fmt::format("{} is outside {}..{}", d, lo, hi));
  return d;
}

int integer(const nlohmann::json& obj, const char* key, const std::filesystem::path& src,
            const std::string& where, int lo, int hi) {
  const nlohmann::json& v = member(obj, key, src, where);
  if (!v.is_number_integer()) fail(src, where + "." + key, "must be a whole number");
  const auto i = v.get<std::int64_t>();
  if (i < lo || i > hi) fail(src, where + "." + key, fmt::format("{} is outside {}..{}", i, lo, hi));
  return int(i);
}

std::string text(const nlohmann::json& obj, const char* key, const std::filesystem::path& src,
                 const std::string& where) {
  const nlohmann::json& v = member(obj, key, src, where);
  if (!v.is_string()) fail(src, where + "." + key, "must be a string");
  auto s = v.get<std::string>();
  if (s.size() > 256) fail(src, where + "." + key, "is longer than 256 characters");
  return s;
}

nlohmann::json vector_json(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector3d vector_at(const nlohmann::json& obj, const char* key, const std::filesystem::path& src,
                          const std::string& where, bool unit) {
  const nlohmann::json& v = member(obj, key, src, where);
  const std::string at = where + "." + key;
  if (!v.is_array() || v.size() != 3) fail(src, at, "must be 3 numbers");
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    const nlohmann::json& e = v[std::size_t(i)];
    if (!e.is_number() || !std::isfinite(e.get<double>()) || std::abs(e.get<double>()) > 1e5)
      fail(src, fmt::format("{}[{}]", at, i), "must be a number of magnitude at most 1e5");
    out[i] = e.get<double>();
  }
  if (unit && std::abs(out.norm() - 1) > 1e-6) fail(src, at, "must be a unit vector");
  if (!unit && out.norm() < 1e-6) fail(src, at, "must not be zero");
  return out;
}

Verdict verdict_at(const nlohmann::json& obj, const char* key, const std::filesystem::path& src,
                   const std::string& where) {
  const std::string verdict = text(obj, key, src, where);
  if (verdict == "good") return Verdict::good;
  if (verdict == "marginal") return Verdict::marginal;
  fail(src, where + "." + key, fmt::format("\"{}\" is not good or marginal", verdict));
}

}  // namespace

ScannerGeometry scanner_geometry(const CalibrationFile& file, const std::filesystem::path& source) {
  if (!file.camera)
    throw FileError(source, "the calibration has no camera stage: run scanmesh calibrate all");
  if (!file.geometry)
    throw FileError(source,
                    "the calibration has the camera only, not the laser, turntable and carriage: run "
                    "scanmesh calibrate all");
  ScannerGeometry g = file.geometry->geometry;
  g.camera = file.camera->intrinsics;
  return g;
}

std::string utc_timestamp() {
  return fmt::format("{:%Y-%m-%dT%H:%M:%SZ}",
                     std::chrono::floor<std::chrono::seconds>(std::chrono::system_clock::now()));
}

std::optional<std::chrono::sys_seconds> parse_utc_timestamp(std::string_view text) {
  // YYYY-MM-DDTHH:MM:SSZ exactly, digit by digit (std::chrono::parse is not in this standard library yet).
  constexpr std::string_view form = "dddd-dd-ddTdd:dd:ddZ";
  if (text.size() != form.size()) return std::nullopt;
  for (std::size_t i = 0; i < form.size(); ++i)
    if (form[i] == 'd' ? !std::isdigit(static_cast<unsigned char>(text[i])) : text[i] != form[i])
      return std::nullopt;
  const auto at = [&](std::size_t from, std::size_t n) {
    int v = 0;
    for (std::size_t i = from; i < from + n; ++i) v = v * 10 + (text[i] - '0');
    return v;
  };
  const std::chrono::year_month_day day{std::chrono::year(at(0, 4)), std::chrono::month(unsigned(at(5, 2))),
                                        std::chrono::day(unsigned(at(8, 2)))};
  const int hour = at(11, 2), minute = at(14, 2), second = at(17, 2);
  // A leap second is the last of a day (23:59:60); the scanner was made after 1970.
  if (!day.ok() || day.year() < std::chrono::year(1970) || hour > 23 || minute > 59 || second > 60 ||
      (second == 60 && (hour != 23 || minute != 59)))
    return std::nullopt;
  return std::chrono::sys_days(day) + std::chrono::hours(hour) + std::chrono::minutes(minute) +
         std::chrono::seconds(second);
}

CameraCalibration camera_calibration(const IntrinsicsReport& report) {
  if (report.verdict == Verdict::failed) throw ArgumentError("a failed intrinsics calibration is not kept");
  return {report.camera, report.rms_px, report.views_used, report.pattern, report.verdict};
}

void save_calibration(const CalibrationFile& file, const std::filesystem::path& path) {
  nlohmann::json doc;
  doc["format"] = format_name;
  doc["version"] = CalibrationFile::current_version;
  doc["device"] = file.device;
  doc["created"] = file.created;
  if (file.camera) {
    const CameraCalibration& c = *file.camera;
    const CameraIntrinsics& k = c.intrinsics;
    doc["camera"] = {
        {"width", k.width},
        {"height", k.height},
        {"fx", k.fx},
        {"fy", k.fy},
        {"cx", k.cx},
        {"cy", k.cy},
        {"distortion", k.distortion},
        {"rms_px", c.rms_px},
        {"views", c.views},
        {"pattern", {{"cols", c.pattern.cols}, {"rows", c.pattern.rows}, {"square_mm", c.pattern.square_mm}}},
        {"verdict", to_string(c.verdict)}};
  }
  if (file.geometry) {
    const GeometryCalibration& c = *file.geometry;
    const ScannerGeometry& g = c.geometry;
    doc["geometry"] = {{"laser_normal", vector_json(g.laser_normal)},
                       {"laser_offset_mm", g.laser_offset_mm},
                       {"axis_point", vector_json(g.axis_point)},
                       {"axis_direction", vector_json(g.axis_direction)},
                       {"angle_zero", vector_json(g.angle_zero)},
                       {"carriage_direction", vector_json(g.carriage_direction)},
                       {"laser_residual_mm", c.laser_residual_mm},
                       {"turntable_residual_mm", c.turntable_residual_mm},
                       {"carriage_residual_mm", c.carriage_residual_mm},
                       {"verdict", to_string(c.verdict)},
                       {"laser_verdict", to_string(c.laser_verdict)},
                       {"turntable_verdict", to_string(c.turntable_verdict)},
                       {"carriage_verdict", to_string(c.carriage_verdict)}};
  }
  atomic_write_file(path, doc.dump(2) + "\n");
}

CalibrationFile parse_calibration(std::string_view contents, const std::filesystem::path& src) {
  const nlohmann::json doc = json_fields::parse_object(contents, src);
  reject_unknown_keys(doc, {"format", "version", "device", "created", "camera", "geometry"}, src, "");
  if (text(doc, "format", src, "") != format_name)
    fail(src, "format", fmt::format("is not \"{}\": not a calibration file", format_name));
  CalibrationFile file;
  file.version = integer(doc, "version", src, "", 1, 1 << 20);
  if (file.version > CalibrationFile::current_version)
    fail(src, "version",
         fmt::format("{} is newer than this scanmesh reads ({}): update scanmesh", file.version,
                     CalibrationFile::current_version));
  file.device = text(doc, "device", src, "");
  file.created = text(doc, "created", src, "");
  if (!parse_utc_timestamp(file.created)) {
    // Echoed only when it is short and plain: a control character or a long string would break the
    // one-line error (or the terminal).
    const bool plain = file.created.size() <= 40 && std::all_of(file.created.begin(), file.created.end(),
                                                                [](char c) { return c >= 0x20 && c < 0x7f; });
    fail(src, "created",
         plain ? fmt::format("\"{}\" is not a UTC time as the scanner writes it (2026-12-24T16:05:09Z)",
                             file.created)
               : "is not a UTC time as the scanner writes it (2026-12-24T16:05:09Z)");
  }
  if (const auto it = doc.find("camera"); it != doc.end()) {
    const nlohmann::json& c = *it;
    if (!c.is_object()) fail(src, "camera", "must be an object");
    reject_unknown_keys(
        c, {"width", "height", "fx", "fy", "cx", "cy", "distortion", "rms_px", "views", "pattern", "verdict"},
        src, "camera");
    CameraCalibration cam;
    CameraIntrinsics& k = cam.intrinsics;
    k.width = integer(c, "width", src, "camera", 1, 65535);
    k.height = integer(c, "height", src, "camera", 1, 65535);
    k.fx = number(c, "fx", src, "camera", 1, 1e6);
    k.fy = number(c, "fy", src, "camera", 1, 1e6);
    k.cx = number(c, "cx", src, "camera", -k.width, 2.0 * k.width);
    k.cy = number(c, "cy", src, "camera", -k.height, 2.0 * k.height);
    const nlohmann::json& d = member(c, "distortion", src, "camera");
    if (!d.is_array() || d.size() != 5)
      fail(src, "camera.distortion", "must be 5 numbers: k1, k2, p1, p2, k3");
    for (std::size_t i = 0; i < 5; ++i) {
      if (!d[i].is_number() || !std::isfinite(d[i].get<double>()) || std::abs(d[i].get<double>()) > 1e4)
        fail(src, fmt::format("camera.distortion[{}]", i), "must be a number of magnitude at most 1e4");
      k.distortion[i] = d[i].get<double>();
    }
    cam.rms_px = number(c, "rms_px", src, "camera", 0, 1e3);
    cam.views = integer(c, "views", src, "camera", 1, 100000);
    const nlohmann::json& p = member(c, "pattern", src, "camera");
    if (!p.is_object()) fail(src, "camera.pattern", "must be an object");
    reject_unknown_keys(p, {"cols", "rows", "square_mm"}, src, "camera.pattern");
    cam.pattern.cols = integer(p, "cols", src, "camera.pattern", 2, 64);
    cam.pattern.rows = integer(p, "rows", src, "camera.pattern", 2, 64);
    cam.pattern.square_mm = number(p, "square_mm", src, "camera.pattern", 1e-3, 1000);
    const std::string verdict = text(c, "verdict", src, "camera");
    if (verdict == "good")
      cam.verdict = Verdict::good;
    else if (verdict == "marginal")
      cam.verdict = Verdict::marginal;
    else
      fail(src, "camera.verdict", fmt::format("\"{}\" is not good or marginal", verdict));
    file.camera = cam;
  }
  if (const auto it = doc.find("geometry"); it != doc.end()) {
    const nlohmann::json& c = *it;
    if (!c.is_object()) fail(src, "geometry", "must be an object");
    reject_unknown_keys(
        c,
        {"laser_normal", "laser_offset_mm", "axis_point", "axis_direction", "angle_zero",
         "carriage_direction", "laser_residual_mm", "turntable_residual_mm", "carriage_residual_mm",
         "verdict", "laser_verdict", "turntable_verdict", "carriage_verdict"},
        src, "geometry");
    GeometryCalibration cal;
    ScannerGeometry& g = cal.geometry;
    g.laser_normal = vector_at(c, "laser_normal", src, "geometry", true);
    g.laser_offset_mm = number(c, "laser_offset_mm", src, "geometry", -1e5, 1e5);
    // The sheet's distance from the camera's centre is the triangulation's base: a sheet through the
    // centre is seen edge on, and no pixel gives a depth.
    if (std::abs(g.laser_offset_mm) < 1)
      fail(src, "geometry.laser_offset_mm",
           fmt::format("{} mm: the laser plane passes through the camera's centre, which then sees the sheet "
                       "edge on and measures nothing; calibrate the scanner again (scanmesh calibrate all)",
                       g.laser_offset_mm));
    g.axis_point = vector_at(c, "axis_point", src, "geometry", false);
    g.axis_direction = vector_at(c, "axis_direction", src, "geometry", true);
    g.angle_zero = vector_at(c, "angle_zero", src, "geometry", true);
    // Its length is the carriage's scale: near 1, never 0.
    g.carriage_direction = vector_at(c, "carriage_direction", src, "geometry", false);
    if (const double n = g.carriage_direction.norm(); n < 0.5 || n > 2)
      fail(src, "geometry.carriage_direction",
           fmt::format("has length {} (the carriage's scale): not 0.5..2", n));
    if (std::abs(g.angle_zero.dot(g.axis_direction)) > 1e-3)
      fail(src, "geometry.angle_zero", "must be across the axis (perpendicular to axis_direction)");
    cal.laser_residual_mm = number(c, "laser_residual_mm", src, "geometry", 0, 1e3);
    cal.turntable_residual_mm = number(c, "turntable_residual_mm", src, "geometry", 0, 1e3);
    cal.carriage_residual_mm = number(c, "carriage_residual_mm", src, "geometry", 0, 1e3);
    cal.verdict = verdict_at(c, "verdict", src, "geometry");
    // Each stage's verdict where the file has it (files before it have the geometry's only), none better
    // than the geometry's.
    const auto stage_verdict = [&](const char* key) {
      if (!c.contains(key)) return cal.verdict;
      const Verdict v = verdict_at(c, key, src, "geometry");
      if (v > cal.verdict)
        fail(src, std::string("geometry.") + key, "is worse than the geometry's verdict, which is the worst");
      return v;
    };
    cal.laser_verdict = stage_verdict("laser_verdict");
    cal.turntable_verdict = stage_verdict("turntable_verdict");
    cal.carriage_verdict = stage_verdict("carriage_verdict");
    if (std::max({cal.laser_verdict, cal.turntable_verdict, cal.carriage_verdict}) != cal.verdict)
      fail(src, "geometry.verdict", "is not the worst of the stages' verdicts");
    file.geometry = cal;
  }
  return file;
}

CalibrationFile load_calibration(const std::filesystem::path& path) {
  return parse_calibration(read_file_text(path, 1 << 20), path);
}

}  // namespace scanmesh::acquisition

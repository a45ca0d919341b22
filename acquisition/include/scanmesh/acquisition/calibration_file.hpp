#pragma once
// The calibration file: what the calibration stages found, versioned and tied to the device it belongs
// to, so that a scan can refuse a calibration that is missing, of another head or older than the format.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/acquisition/triangulation.hpp"

namespace scanmesh::acquisition {

/// The camera stage as it is kept.
struct CameraCalibration {
  CameraIntrinsics intrinsics;
  double rms_px = 0;
  int views = 0;
  ChessboardPattern pattern;
  Verdict verdict = Verdict::good;
};

/// The geometry stages as they are kept: laser plane, turntable axis and carriage, in the camera's frame
/// (ScannerGeometry without its camera, which is the camera stage's).
struct GeometryCalibration {
  ScannerGeometry geometry;  ///< its `camera` is not kept here; scanner_geometry() joins the two
  double laser_residual_mm = 0, turntable_residual_mm = 0, carriage_residual_mm = 0;
  Verdict verdict = Verdict::good;  ///< the worst of the three stages'
  /// Each stage's own, so that a stage run again is judged apart from the ones kept (a file without
  /// them gives each stage the geometry's verdict).
  Verdict laser_verdict = Verdict::good, turntable_verdict = Verdict::good, carriage_verdict = Verdict::good;
};

struct CalibrationFile {
  /// The format written; a file of a later version is refused rather than half read.
  static constexpr int current_version = 1;
  int version = current_version;
  /// The sensor head's identity (vendor, product and serial as the head reports them) the calibration
  /// was made on; empty for a camera calibrated from photographs of an unknown device.
  std::string device;
  std::string created;  ///< UTC, ISO 8601
  std::optional<CameraCalibration> camera;
  std::optional<GeometryCalibration> geometry;
};

/// The geometry a scan triangulates with. Throws FileError naming what is missing (`source` names the
/// file) when the file lacks the camera or the geometry stages.
ScannerGeometry scanner_geometry(const CalibrationFile& file, const std::filesystem::path& source);

/// The current time as the file keeps it, e.g. "2026-12-24T16:05:09Z".
std::string utc_timestamp();
/// The time a timestamp in utc_timestamp()'s form names; nullopt for anything else (another form, a day
/// the month does not have, an hour past 23).
std::optional<std::chrono::sys_seconds> parse_utc_timestamp(std::string_view text);

/// Writes the file atomically. Throws FileError when it cannot be written.
void save_calibration(const CalibrationFile& file, const std::filesystem::path& path);
/// Reads a calibration file strictly: every missing, unknown or out-of-range field is a FileError naming
/// the file and the JSON location; a later version is refused with the version it has.
CalibrationFile load_calibration(const std::filesystem::path& path);
/// The same from text; `source` names it in errors.
CalibrationFile parse_calibration(std::string_view text, const std::filesystem::path& source);

/// The stage's result as the file keeps it. Throws ArgumentError for a failed report.
CameraCalibration camera_calibration(const IntrinsicsReport& report);

}  // namespace scanmesh::acquisition

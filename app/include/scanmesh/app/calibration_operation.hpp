#pragma once
// The calibration run on the scanner (DESIGN §5): the camera from a board held before it at several
// poses, then the carriage, the turntable axis and the laser plane from a board standing on the turntable,
// every view captured by the scanner itself (the axes moved, the laser switched, the frame grabbed), and
// the result kept as the calibration file a scan requires.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/acquisition/geometry_calibration.hpp"
#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/acquisition/reference_objects.hpp"
#include "scanmesh/app/scanner_session.hpp"
#include "scanmesh/base/progress.hpp"

namespace scanmesh::app {

/// What the run asks of the operator, e.g. "stand the board on the turntable, 40 mm from the axis, facing
/// the camera". Returns once it is done; throws (Cancelled) to stop. A simulated appliance's operator does
/// it at once and this is only told.
using OperatorStep = std::function<void(const std::string& instruction)>;

/// The stages a run takes. A run of some of the geometry stages keeps the others, and the camera, from a
/// base calibration of the same head (the operator recalibrates only what changed: a laser refitted, the
/// turntable levelled). The camera stage runs only with all of them, since every other stage measures
/// through it.
struct CalibrationStages {
  bool camera = true, carriage = true, turntable = true, laser = true;
  bool all() const noexcept { return camera && carriage && turntable && laser; }
};

struct ScannerCalibrationRequest {
  std::filesystem::path output = "calibration.json";
  /// The stage pictures (corners found, the laser points on the board) go here; empty: none.
  std::filesystem::path pictures;
  /// The device configuration file the session was opened from, if any: never overwritten.
  std::filesystem::path device_config;
  /// The appliance's two boards: the one held before the camera and the one standing on the turntable.
  acquisition::ChessboardPattern held_board{9, 6, 12};
  acquisition::StandingBoard standing_board;
  int camera_views = 15;
  CalibrationStages stages;
  /// The calibration whose other stages a partial run keeps; empty: the output file.
  std::filesystem::path base;
};

struct ScannerCalibrationResult {
  acquisition::IntrinsicsReport camera;
  acquisition::StageReport carriage, turntable, laser;
  acquisition::Verdict verdict = acquisition::Verdict::failed;  ///< the worst stage's
  std::string device;                                           ///< the head's identity
  std::filesystem::path output;                                 ///< written unless the verdict is failed
  std::vector<std::filesystem::path> pictures;
  std::size_t frames = 0;
  /// The stages kept from `base` (a partial run): "camera", "carriage", "turntable", "laser".
  std::vector<std::string> kept;
  std::filesystem::path base;
};

/// Runs the request's stages (every one by default). Progress: one stage per calibration stage, advanced
/// per view. A stage that fails stops the run with its report (the verdict failed, no file written);
/// Cancelled ends it with the laser off and the axes stopped. DeviceError when a device fails. A partial
/// run: ArgumentError for the camera without every other stage, FileError when its base does not exist,
/// ArgumentError when the base is not a whole calibration of this head (as a scan checks it).
ScannerCalibrationResult calibrate_scanner(ScannerSession& session, const ScannerCalibrationRequest& request,
                                           const OperatorStep& step, Progress& progress);

struct ValidationRequest {
  std::filesystem::path calibration = "calibration.json";  ///< the calibration to check
  std::filesystem::path device_config;                     ///< as ScanRequest's
  /// Where each reference's scan is kept (NAME.scan); it must not be the calibration's file.
  std::filesystem::path folder = "validation";
  /// By acquisition::reference_object's names; default both of the appliance's.
  std::vector<std::string> references{"calibration-cylinder", "calibration-sphere"};
  /// Columns of each scan: fewer than a figure's 512 measure a reference as well, in a quarter of the time.
  int columns = 128;
};

struct ReferenceReport {
  std::string name, description;
  double certified_mm = 0;  ///< the reference's radius
  acquisition::ReferenceFit fit;
  acquisition::Verdict verdict = acquisition::Verdict::failed;
  std::string reason;  ///< why, when not good, with what to do
  std::filesystem::path scan;
};

struct ValidationResult {
  std::vector<ReferenceReport> references;
  acquisition::Verdict verdict = acquisition::Verdict::failed;  ///< the worst reference's
  std::string device, calibration;
};

/// Scans each reference object with the calibration and measures it against its certified radius (the
/// centre fitted): good within 0.1 mm rms and 0.3 mm max (DESIGN's accuracy), marginal within twice
/// that, failed beyond. The operator stands each reference on the turntable, then puts the figure back.
/// Throws as run_scan does (ArgumentError for a missing or stale calibration, DeviceError, Cancelled).
ValidationResult validate_calibration(ScannerSession& session, const ValidationRequest& request,
                                      const OperatorStep& step, Progress& progress);

}  // namespace scanmesh::app

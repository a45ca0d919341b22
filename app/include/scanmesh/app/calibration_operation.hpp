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
#include "scanmesh/app/scanner_session.hpp"
#include "scanmesh/base/progress.hpp"

namespace scanmesh::app {

/// What the run asks of the operator, e.g. "stand the board on the turntable, 40 mm from the axis, facing
/// the camera". Returns once it is done; throws (Cancelled) to stop. A simulated appliance's operator does
/// it at once and this is only told.
using OperatorStep = std::function<void(const std::string& instruction)>;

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
};

struct ScannerCalibrationResult {
  acquisition::IntrinsicsReport camera;
  acquisition::StageReport carriage, turntable, laser;
  acquisition::Verdict verdict = acquisition::Verdict::failed;  ///< the worst stage's
  std::string device;                                           ///< the head's identity
  std::filesystem::path output;                                 ///< written unless the verdict is failed
  std::vector<std::filesystem::path> pictures;
  std::size_t frames = 0;
};

/// Runs every stage. Progress: one stage per calibration stage, advanced per view. A stage that fails
/// stops the run with its report (the verdict failed, no file written); Cancelled ends it with the laser
/// off and the axes stopped. DeviceError when a device fails.
ScannerCalibrationResult calibrate_scanner(ScannerSession& session, const ScannerCalibrationRequest& request,
                                           const OperatorStep& step, Progress& progress);

}  // namespace scanmesh::app

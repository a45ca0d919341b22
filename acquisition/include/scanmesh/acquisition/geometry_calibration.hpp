#pragma once
// The scanner's geometry stages (DESIGN §5), after the camera's intrinsics: the carriage's direction and
// scale (the board seen from several carriage heights), the turntable's axis (the board at several
// turntable angles: each corner runs on a circle about the axis) and the laser plane (the stripe on the
// board at several poses: its points lie on the plane). Each stage takes frames with their axis readings,
// prints nothing, and says with a verdict whether it worked and, if not, what to do.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/acquisition/triangulation.hpp"

namespace scanmesh::acquisition {

/// One frame of a geometry stage: the board (laser off), optionally the same pose with the laser on, and
/// where the axes were.
struct GeometryView {
  std::string name;
  std::vector<std::uint8_t> board;     ///< grey, width x height of the camera, laser off
  std::vector<std::uint8_t> laser_on;  ///< the same view with the laser on; empty when not taken
  double turntable_rad = 0;
  double carriage_mm = 0;
  /// The board's inner corners in `board` when already found (find_board_corners), so that stages sharing
  /// frames find them once; found by the stage when empty.
  std::vector<std::array<float, 2>> corners;
};

/// The board's inner corners in a grey frame (OpenCV's findChessboardCornersSB), row by row from the
/// top-left one as the board stands; empty when the board is not found or the frame is not
/// width x height.
std::vector<std::array<float, 2>> find_board_corners(std::span<const std::uint8_t> frame, int width,
                                                     int height, const ChessboardPattern& pattern);

/// The board standing on the turntable: its pattern, and the height of its last row of inner corners
/// above the turntable (it rests on its lower edge).
struct StandingBoard {
  ChessboardPattern pattern{9, 6, 15};
  double stand_height_mm = 30;
};

struct StageReport {
  std::string stage;  ///< "carriage", "turntable" or "laser"
  Verdict verdict = Verdict::failed;
  std::vector<std::string> reasons;
  int views_used = 0, views = 0;
  /// The fit's residual: rms distance of the measurements from the fitted line, circles or plane, mm.
  double residual_mm = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> view_problems;  ///< per view: empty, or why it was not used
};

struct CarriageCalibration {
  StageReport report;
  Eigen::Vector3d direction{0, 0, 1};  ///< unit, camera frame: the head's motion as the carriage rises
  double scale = 1;                    ///< measured mm per mm the controller reports
};
/// Views of the board at one turntable angle and several carriage heights (at least 3, spanning 10 mm).
CarriageCalibration calibrate_carriage(std::span<const GeometryView> views, const CameraIntrinsics& camera,
                                       const StandingBoard& board);

struct TurntableCalibration {
  StageReport report;
  Eigen::Vector3d axis_point{0, 0, 0};  ///< camera frame, carriage at 0: the axis at the turntable's surface
  Eigen::Vector3d axis_direction{0, 0, 1};  ///< unit, up: the turntable turns counter-clockwise about it
  /// The turn between views measured against the encoder's, rms, degrees.
  double angle_error_deg = std::numeric_limits<double>::quiet_NaN();
};
/// Views of the board standing on the turntable at several angles (at least 3, spanning 30 degrees).
TurntableCalibration calibrate_turntable(std::span<const GeometryView> views, const CameraIntrinsics& camera,
                                         const StandingBoard& board, const CarriageCalibration& carriage);

struct LaserCalibration {
  StageReport report;
  Eigen::Vector3d normal{0, 1, 0};  ///< camera frame, carriage at 0: normal . p = offset_mm
  double offset_mm = 0;
  int points = 0, inliers = 0;
  std::vector<Eigen::Vector3d> laser_points;  ///< every point found on the board, camera frame, mm
};
/// Views of the board with the laser off and on, at several turntable angles or heights (at least 2 with
/// the stripe on the board, crossing it at different places). The sheet travels with the head, so the
/// carriage's height does not enter.
LaserCalibration calibrate_laser(std::span<const GeometryView> views, const CameraIntrinsics& camera,
                                 const StandingBoard& board, const PeakOptions& peaks = {});

/// What a stage found, for its picture: the stage's own result, and for the turntable's the carriage's
/// (the axis is kept with the carriage at 0).
struct StageFit {
  const CarriageCalibration* carriage = nullptr;
  const TurntableCalibration* turntable = nullptr;
  const LaserCalibration* laser = nullptr;
};

/// The picture a geometry stage writes, failed or not, for the operator to look at: one view at half
/// size with what the stage fitted drawn over it, every view below as a thumbnail with the board's
/// corners found (crossed out and marked "not used" where no board was found), and the verdict, the
/// residual and the first reason.
///  - carriage (fit.carriage only): the board's four outer corners at every height, joined height by
///    height over the first view: the tracks along which the carriage moves the camera;
///  - turntable (fit.turntable and fit.carriage): the circles the four outer corners run on about the
///    fitted axis, through the corners found at every angle;
///  - laser (fit.laser): every laser point found on the board over a laser view, green within 0.1 mm of
///    the fitted plane, amber within 0.3 mm, red beyond.
/// Throws ArgumentError when the camera has no size.
Image stage_picture(const StageReport& report, std::span<const GeometryView> views,
                    const CameraIntrinsics& camera, const StandingBoard& board, const StageFit& fit);

/// The geometry the stages found, for triangulation. The angle origin is the laser's half plane on the
/// camera's side of the axis.
ScannerGeometry assemble_geometry(const CameraIntrinsics& camera, const CarriageCalibration& carriage,
                                  const TurntableCalibration& turntable, const LaserCalibration& laser);

}  // namespace scanmesh::acquisition

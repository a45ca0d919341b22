#pragma once
// The sensor head's optics as the simulator builds them: the camera (pinhole with Brown distortion) and
// the laser sheet, placed on the carriage, plus the images the camera makes of a chessboard. This is the
// simulator's ground truth: tests compare calibration results with it; the acquisition code never sees it.
//
// The Brown model is written out here rather than taken from OpenCV, so that the calibration under test
// (which uses OpenCV) is measured against an independent implementation of the same equations.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

#include "scanmesh/sim/camera_sensor.hpp"

namespace scanmesh::sim {

/// A pinhole camera with Brown distortion; pixel i's centre at coordinate i (OpenCV's convention).
struct CameraModel {
  int width = 1280, height = 1024;
  double fx = 2300, fy = 2300, cx = 645.5, cy = 508.0;
  std::array<double, 5> distortion{-0.09, 0.12, 0.0004, -0.0003, 0.0};  ///< k1, k2, p1, p2, k3
  /// Where the camera is: camera = rotation * (head - position). The camera looks along its +z; image x
  /// runs along its +x, image y along its +y.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();

  /// The pixel a point in the camera's own frame images to (z > 0), distortion applied.
  Eigen::Vector2d project_camera(const Eigen::Vector3d& p) const;
  /// The normalised, undistorted direction (x, y, 1) of the ray through pixel (u, v), in the camera frame.
  Eigen::Vector3d ray_camera(double u, double v) const;
  /// The same in the frame the camera is placed in (the head's), unit length.
  Eigen::Vector3d ray(double u, double v) const {
    return (rotation.transpose() * ray_camera(u, v)).normalized();
  }
  Eigen::Vector3d to_camera(const Eigen::Vector3d& p) const { return rotation * (p - position); }
};

/// The head on the carriage, in the head frame: origin on the turntable axis at the carriage's height,
/// z up the axis, x towards the laser. The laser sheet is the plane y = 0 through the axis; the camera
/// looks at the axis from `camera_distance_mm` at `triangulation_deg` from the laser (docs/hardware.md).
struct HeadOptics {
  CameraModel camera;
  Eigen::Vector3d laser_origin{420, 0, 0};  ///< the laser's exit, mm
  Eigen::Vector3d laser_normal{0, 1, 0};    ///< the sheet's normal
  double laser_thickness_mm = 0.5;          ///< the sheet's 1/e^2 half thickness at the figure
  double max_frame_rate = 30;               ///< the camera's fastest triggered frames, per second
  /// The CLS-20's head: camera 420 mm from the axis at 30 degrees from the laser, looking at the axis,
  /// rows along the axis; a little off the nominal pose, as an assembled head is.
  static HeadOptics cls20();
};

/// A printed chessboard: inner corners at (c * square, r * square, 0) for c < cols, r < rows in its own
/// frame, squares alternating from a black one at the first corner's lower left, one square of white
/// border around them.
struct ChessboardTarget {
  int cols = 9, rows = 6;
  double square_mm = 12;
};

/// A pose of the board in the camera's frame: camera = rotation * board + translation.
struct BoardPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation{0, 0, 400};
};

/// `count` poses of the board held before the camera the way a calibration guide asks: tilted up to about
/// 40 degrees in varied directions, at 320 to 520 mm, spread so that together they reach the image's
/// corners, each wholly in view. Deterministic in `seed`.
std::vector<BoardPose> held_board_poses(const CameraModel& camera, const ChessboardTarget& board, int count,
                                        std::uint64_t seed);

/// The laser sheet as it lights a board: the plane in the camera's frame (normal . p = offset).
struct SheetLight {
  Eigen::Vector3d normal{0, 1, 0};
  double offset_mm = 0;
  double sigma_mm = 0.25;  ///< the sheet's Gaussian profile across it
  double peak_e = 6000;    ///< electrons at its centre on white at normal incidence
  double speckle_contrast = 0.04;
};

/// The frame the camera makes of the board at `pose` in ambient light, with the laser sheet over it when
/// `laser` is given: each pixel the mean of its corners (more samples where the sheet crosses it), the
/// background a dim room, then the sensor (`expose_pixels`). `exposure` scales all light (1: white paper
/// at 72 % of the full well).
std::vector<std::uint8_t> render_chessboard(const CameraModel& camera, const ChessboardTarget& board,
                                            const BoardPose& pose, const SensorModel& sensor, double gain_db,
                                            std::uint64_t seed, const SheetLight* laser = nullptr,
                                            double exposure = 1.0);

/// The board standing on the turntable, as the geometry stages use it: upright, rows level, its face
/// `radius_mm` from the axis looking outwards at `facing_rad` (at turntable reading 0), resting on its
/// lower edge, so that its last row of inner corners is 2 squares above the turntable.
struct TurntableBoard {
  ChessboardTarget board{9, 6, 15};
  double radius_mm = 40;
  double facing_rad = 0.5235987755982988;  ///< towards the camera at reading 0 (30 degrees)
  double stand_height_mm() const { return 2 * board.square_mm; }
};

/// The board's pose in the head camera's frame with the turntable at `turntable_rad` and the carriage at
/// `carriage_mm`.
BoardPose board_on_turntable(const HeadOptics& optics, const TurntableBoard& board, double turntable_rad,
                             double carriage_mm);

/// The laser sheet of `optics` in its camera's frame.
SheetLight sheet_in_camera(const HeadOptics& optics);

}  // namespace scanmesh::sim

#pragma once
// From a profile's stripe centres to points on the figure (DESIGN §5): each centre's camera ray meets the
// laser plane; the point is placed on the turntable by the axis and the carriage, and given in the
// scan's cylindrical coordinates (angle on the figure, height above the turntable, radius from the axis).
#include <Eigen/Core>
#include <span>
#include <vector>

#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/acquisition/peaks.hpp"

namespace scanmesh::acquisition {

/// The scanner's geometry as the calibration stages find it, all in the camera's frame with the carriage
/// at 0 mm.
struct ScannerGeometry {
  CameraIntrinsics camera;
  Eigen::Vector3d laser_normal{0, 1, 0};  ///< the laser plane: laser_normal . p = laser_offset_mm
  double laser_offset_mm = 0;
  Eigen::Vector3d axis_point{0, 0, 0};      ///< a point of the turntable axis, on the turntable's surface
  Eigen::Vector3d axis_direction{0, 0, 1};  ///< unit, pointing up
  Eigen::Vector3d angle_zero{1, 0, 0};  ///< unit, across the axis: where angle 0 is at turntable reading 0
  Eigen::Vector3d carriage_direction{0, 0, 1};  ///< unit: the head moves along it as the carriage rises
};

/// One triangulated stripe centre.
struct ProfilePoint {
  int row = 0;            ///< the image row it came from
  double angle_rad = 0;   ///< on the figure, in [0, 2 pi)
  double z_mm = 0;        ///< above the turntable
  double r_mm = 0;        ///< from the axis
  Eigen::Vector3d point;  ///< the same in the figure's frame (the turntable's at reading 0), mm
};

/// The point of image row `row` at `point` (the figure's frame), with its cylindrical coordinates: what
/// triangulate gives, and what a scan's journal reads back from the row and the point alone.
ProfilePoint profile_point(int row, const Eigen::Vector3d& point);

/// Triangulates every found row of a profile taken at turntable angle `turntable_rad` (counter-clockwise
/// seen from above) and carriage height `carriage_mm`. Undistortion is OpenCV's (iterated to 1e-10).
/// Rows whose ray runs (nearly) parallel to the laser plane are left out.
std::vector<ProfilePoint> triangulate(std::span<const RowPeak> peaks, const ScannerGeometry& geometry,
                                      double turntable_rad, double carriage_mm);

}  // namespace scanmesh::acquisition

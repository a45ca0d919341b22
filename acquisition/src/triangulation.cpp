#include "scanmesh/acquisition/triangulation.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>

namespace scanmesh::acquisition {

ProfilePoint profile_point(int row, const Eigen::Vector3d& point) {
  ProfilePoint p;
  p.row = row;
  p.point = point;
  p.z_mm = point.z();
  p.r_mm = std::hypot(point.x(), point.y());
  double a = std::atan2(point.y(), point.x());
  if (a < 0) a += 2 * std::numbers::pi;
  p.angle_rad = a;
  return p;
}

std::vector<ProfilePoint> triangulate(std::span<const RowPeak> peaks, const ScannerGeometry& g,
                                      double turntable_rad, double carriage_mm) {
  std::vector<cv::Point2d> pixels;
  std::vector<int> rows;
  for (std::size_t y = 0; y < peaks.size(); ++y)
    if (peaks[y].status == PeakStatus::found) {
      pixels.emplace_back(peaks[y].x, double(y));
      rows.push_back(int(y));
    }
  std::vector<ProfilePoint> out;
  if (pixels.empty()) return out;
  const CameraIntrinsics& c = g.camera;
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const cv::Vec<double, 5> dist(c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3],
                                c.distortion[4]);
  std::vector<cv::Point2d> normalised;
  cv::undistortPoints(pixels, normalised, k, dist, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-10));
  const Eigen::Vector3d up = g.axis_direction.normalized();
  const Eigen::Vector3d e1 = (g.angle_zero - g.angle_zero.dot(up) * up).normalized();
  const Eigen::Vector3d e2 = up.cross(e1);
  const Eigen::Vector3d lift = carriage_mm * g.carriage_direction;
  const Eigen::Matrix3d unturn =
      Eigen::AngleAxisd(-turntable_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.reserve(pixels.size());
  for (std::size_t i = 0; i < normalised.size(); ++i) {
    const Eigen::Vector3d ray(normalised[i].x, normalised[i].y, 1.0);
    const double along = g.laser_normal.dot(ray);
    if (std::abs(along) < 1e-6) continue;
    const double t = g.laser_offset_mm / along;
    if (!(t > 0)) continue;
    const Eigen::Vector3d q = t * ray + lift - g.axis_point;  // camera frame, carriage at 0
    const double z = q.dot(up);
    const Eigen::Vector3d turntable(q.dot(e1), q.dot(e2), z);  // the turntable frame at this reading
    out.push_back(profile_point(rows[i], unturn * turntable));
  }
  return out;
}

}  // namespace scanmesh::acquisition

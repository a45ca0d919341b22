#include "scanmesh/acquisition/geometry_calibration.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>

#include "board_corners.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::acquisition {

namespace {

constexpr double deg = 180 / std::numbers::pi;

struct BoardPoseFound {
  Eigen::Matrix3d rotation;  ///< camera = rotation * board + translation
  Eigen::Vector3d translation;
  std::vector<cv::Point2f> corners;
};

cv::Matx33d camera_matrix(const CameraIntrinsics& c) { return {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}; }
cv::Vec<double, 5> distortion_of(const CameraIntrinsics& c) {
  return {c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3], c.distortion[4]};
}

/// The board's pose in one view, from its corners (found here unless the view has them).
std::optional<BoardPoseFound> find_board(const GeometryView& view, const CameraIntrinsics& camera,
                                         const ChessboardPattern& pattern) {
  const std::vector<std::array<float, 2>> found =
      view.corners.empty() ? find_board_corners(view.board, camera.width, camera.height, pattern)
                           : view.corners;
  if (found.size() != std::size_t(pattern.cols) * std::size_t(pattern.rows)) return std::nullopt;
  std::vector<cv::Point2f> corners;
  corners.reserve(found.size());
  for (const auto& c : found) corners.emplace_back(c[0], c[1]);
  std::vector<cv::Point3d> object;
  for (int r = 0; r < pattern.rows; ++r)
    for (int c = 0; c < pattern.cols; ++c)
      object.emplace_back(c * pattern.square_mm, r * pattern.square_mm, 0);
  std::vector<cv::Point2d> image(corners.begin(), corners.end());
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, image, camera_matrix(camera), distortion_of(camera), rvec, tvec, false,
                    cv::SOLVEPNP_IPPE))
    return std::nullopt;
  cv::solvePnPRefineLM(object, image, camera_matrix(camera), distortion_of(camera), rvec, tvec);
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  BoardPoseFound pose;
  cv::cv2eigen(r, pose.rotation);
  cv::cv2eigen(tvec, pose.translation);
  pose.corners = std::move(corners);
  return pose;
}

Eigen::Vector3d corner_in_camera(const BoardPoseFound& pose, const ChessboardPattern& p, int index) {
  const int r = index / p.cols, c = index % p.cols;
  return pose.rotation * Eigen::Vector3d(c * p.square_mm, r * p.square_mm, 0) + pose.translation;
}

/// Best-fit plane through points: {unit normal, a point on it, rms distance}.
struct Plane {
  Eigen::Vector3d normal, centre;
  double rms = 0;
};
Plane fit_plane(const std::vector<Eigen::Vector3d>& points) {
  Plane p;
  p.centre = Eigen::Vector3d::Zero();
  for (const auto& q : points) p.centre += q;
  p.centre /= double(points.size());
  Eigen::MatrixXd a(points.size(), 3);
  for (std::size_t i = 0; i < points.size(); ++i) a.row(Eigen::Index(i)) = (points[i] - p.centre).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinV);
  p.normal = svd.matrixV().col(2);
  double sum = 0;
  for (const auto& q : points) sum += std::pow(p.normal.dot(q - p.centre), 2);
  p.rms = std::sqrt(sum / double(points.size()));
  return p;
}

/// A reason that makes a good stage marginal (a failed one stays failed).
void mark_marginal(StageReport& r, std::string reason) {
  if (r.verdict == Verdict::good) r.verdict = Verdict::marginal;
  r.reasons.push_back(std::move(reason));
}

void judge(StageReport& r, double good_mm, double fail_mm, const std::string& advice) {
  if (!std::isfinite(r.residual_mm)) return;
  if (r.residual_mm > fail_mm) {
    r.verdict = Verdict::failed;
    r.reasons.push_back(fmt::format("the fit's residual is {:.3f} mm (at most {} mm is usable): {}",
                                    r.residual_mm, fail_mm, advice));
  } else if (r.residual_mm > good_mm) {
    mark_marginal(r, fmt::format("the fit's residual is {:.3f} mm (good is {} mm or less): {}", r.residual_mm,
                                 good_mm, advice));
  }
}

/// Finds the board in every view; notes why it was not found where it was not.
std::vector<std::optional<BoardPoseFound>> find_boards(std::span<const GeometryView> views,
                                                       const CameraIntrinsics& camera,
                                                       const StandingBoard& board, StageReport& report) {
  std::vector<std::optional<BoardPoseFound>> poses;
  report.views = int(views.size());
  for (const GeometryView& v : views) {
    poses.push_back(find_board(v, camera, board.pattern));
    if (!poses.back())
      report.view_problems.push_back(
          v.board.size() != std::size_t(camera.width) * std::size_t(camera.height)
              ? fmt::format("the frame is not {} x {} as the camera is", camera.width, camera.height)
              : fmt::format("no {} x {} board found: show the whole board to the camera, lit evenly",
                            board.pattern.cols, board.pattern.rows));
    else
      report.view_problems.emplace_back();
    report.views_used += poses.back() ? 1 : 0;
  }
  return poses;
}

}  // namespace

std::vector<std::array<float, 2>> find_board_corners(std::span<const std::uint8_t> frame, int width,
                                                     int height, const ChessboardPattern& pattern) {
  if (width <= 0 || height <= 0 || frame.size() != std::size_t(width) * std::size_t(height)) return {};
  const cv::Mat grey(height, width, CV_8UC1, const_cast<std::uint8_t*>(frame.data()));
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCornersSB(grey, {pattern.cols, pattern.rows}, corners,
                                   cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY) ||
      corners.size() != std::size_t(pattern.cols) * std::size_t(pattern.rows))
    return {};
  detail::refine_corners(grey, corners, pattern.cols);
  // The detector may start from either end of the board; the stages follow each corner across views.
  if (corners.front().y + corners.front().x > corners.back().y + corners.back().x)
    std::reverse(corners.begin(), corners.end());
  std::vector<std::array<float, 2>> out;
  out.reserve(corners.size());
  for (const auto& c : corners) out.push_back({c.x, c.y});
  return out;
}

CarriageCalibration calibrate_carriage(std::span<const GeometryView> views, const CameraIntrinsics& camera,
                                       const StandingBoard& board) {
  CarriageCalibration out;
  StageReport& r = out.report;
  r.stage = "carriage";
  const auto poses = find_boards(views, camera, board, r);
  std::vector<double> heights;
  std::vector<Eigen::Vector3d> centroids;
  const int n = board.pattern.cols * board.pattern.rows;
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (!poses[i]) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int j = 0; j < n; ++j) c += corner_in_camera(*poses[i], board.pattern, j);
    centroids.push_back(c / n);
    heights.push_back(views[i].carriage_mm);
  }
  const double span = heights.empty() ? 0
                                      : *std::max_element(heights.begin(), heights.end()) -
                                            *std::min_element(heights.begin(), heights.end());
  if (heights.size() < 3 || span < 10) {
    r.reasons.push_back(
        fmt::format("the board was seen at {} carriage heights spanning {:.1f} mm: at least 3 "
                    "spanning 10 mm are needed; move the carriage between views and keep the "
                    "board in view",
                    heights.size(), span));
    return out;
  }
  // The board stands still while the camera rises by c: its points move by -c * v in the camera's frame.
  double mean_c = 0;
  Eigen::Vector3d mean_x = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < heights.size(); ++i) mean_c += heights[i], mean_x += centroids[i];
  mean_c /= double(heights.size());
  mean_x /= double(heights.size());
  double sxx = 0;
  Eigen::Vector3d sxy = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < heights.size(); ++i) {
    sxx += std::pow(heights[i] - mean_c, 2);
    sxy += (heights[i] - mean_c) * (centroids[i] - mean_x);
  }
  const Eigen::Vector3d v = -sxy / sxx;
  out.scale = v.norm();
  out.direction = v / out.scale;
  double sum = 0;
  int count = 0;
  std::vector<Eigen::Vector3d> anchors(std::size_t(n), Eigen::Vector3d::Zero());
  for (std::size_t i = 0, k = 0; i < views.size(); ++i) {
    if (!poses[i]) continue;
    for (int j = 0; j < n; ++j)
      anchors[std::size_t(j)] += corner_in_camera(*poses[i], board.pattern, j) + heights[k] * v;
    ++k;
  }
  for (auto& a : anchors) a /= double(heights.size());
  for (std::size_t i = 0, k = 0; i < views.size(); ++i) {
    if (!poses[i]) continue;
    for (int j = 0; j < n; ++j) {
      sum += (corner_in_camera(*poses[i], board.pattern, j) + heights[k] * v - anchors[std::size_t(j)])
                 .squaredNorm();
      ++count;
    }
    ++k;
  }
  r.residual_mm = std::sqrt(sum / count);
  r.verdict = Verdict::good;
  judge(r, 0.1, 1.0, "keep the board still on the turntable while the carriage moves");
  if (std::abs(out.scale - 1) > 0.01) {
    mark_marginal(r,
                  fmt::format("the head moved {:.2f} % {} than the controller reports: check the carriage's "
                              "counts per mm",
                              100 * std::abs(out.scale - 1), out.scale > 1 ? "more" : "less"));
  }
  return out;
}

TurntableCalibration calibrate_turntable(std::span<const GeometryView> views, const CameraIntrinsics& camera,
                                         const StandingBoard& board, const CarriageCalibration& carriage) {
  TurntableCalibration out;
  StageReport& r = out.report;
  r.stage = "turntable";
  const auto poses = find_boards(views, camera, board, r);
  const int n = board.pattern.cols * board.pattern.rows;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < views.size(); ++i)
    if (poses[i]) used.push_back(i);
  double lo = 1e9, hi = -1e9;
  for (std::size_t i : used)
    lo = std::min(lo, views[i].turntable_rad), hi = std::max(hi, views[i].turntable_rad);
  if (used.size() < 3 || (hi - lo) * deg < 30) {
    r.reasons.push_back(
        fmt::format("the board was seen at {} turntable angles spanning {:.0f} degrees: at least 3 "
                    "spanning 30 degrees are needed; turn the board less between views so the "
                    "camera still sees it",
                    used.size(), used.empty() ? 0.0 : (hi - lo) * deg));
    return out;
  }
  // Every corner in the camera's frame with the carriage at 0.
  const auto at = [&](std::size_t i, int j) -> Eigen::Vector3d {
    return corner_in_camera(*poses[i], board.pattern, j) +
           views[i].carriage_mm * carriage.scale * carriage.direction;
  };
  // The board turns rigidly about the axis: between the first view and each other one, the rigid motion
  // of its corners (Umeyama's least-squares fit, no scale) is a rotation about the axis, by the turn the
  // encoder counted.
  const std::size_t first = used.front();
  Eigen::Matrix3Xd from(3, n);
  for (int j = 0; j < n; ++j) from.col(j) = at(first, j);
  std::vector<Eigen::Matrix3d> turns_q;
  std::vector<Eigen::Vector3d> turns_t;
  std::vector<double> encoder_turns;
  Eigen::Vector3d axis_sum = Eigen::Vector3d::Zero();
  for (std::size_t k = 1; k < used.size(); ++k) {
    Eigen::Matrix3Xd to(3, n);
    for (int j = 0; j < n; ++j) to.col(j) = at(used[k], j);
    const Eigen::Matrix4d motion = Eigen::umeyama(from, to, false);
    const Eigen::Matrix3d q = motion.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = motion.topRightCorner<3, 1>();
    const double encoder = views[used[k]].turntable_rad - views[first].turntable_rad;
    const Eigen::AngleAxisd turn(q);
    // Counter-clockwise about an upward axis as the encoder counts up.
    axis_sum += (encoder >= 0 ? 1.0 : -1.0) * turn.angle() * turn.axis();
    turns_q.push_back(q);
    turns_t.push_back(t);
    encoder_turns.push_back(encoder);
  }
  Eigen::Vector3d axis = axis_sum.normalized();
  // A first axis point: the point every turn leaves in place, (I - Q) a = t in the least-squares sense,
  // its height along the axis pinned to the boards' own.
  Eigen::Matrix3d lhs = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < turns_q.size(); ++k) {
    const Eigen::Matrix3d m = Eigen::Matrix3d::Identity() - turns_q[k];
    lhs += m.transpose() * m;
    rhs += m.transpose() * turns_t[k];
  }
  const double board_height = from.rowwise().mean().dot(axis);
  lhs += axis * axis.transpose();
  rhs += board_height * axis;
  Eigen::Vector3d on_axis = lhs.ldlt().solve(rhs);
  // Refined with the encoder's angles, which the position-compare counts exactly: the axis (its
  // direction and its place across itself, four numbers) that best turns every view's corners onto one
  // common board, by Gauss-Newton on the corners' residuals. Given an axis, the common board is the mean
  // of the views turned back.
  const auto residuals = [&](const Eigen::Vector3d& dir, const Eigen::Vector3d& point) {
    Eigen::VectorXd res(Eigen::Index(3 * std::size_t(n) * used.size()));
    std::vector<Eigen::Matrix3d> back(used.size());
    for (std::size_t k = 0; k < used.size(); ++k)
      back[k] = Eigen::AngleAxisd(-(views[used[k]].turntable_rad - views[first].turntable_rad), dir)
                    .toRotationMatrix();
    for (int j = 0; j < n; ++j) {
      Eigen::Vector3d common = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < used.size(); ++k) common += back[k] * (at(used[k], j) - point);
      common /= double(used.size());
      for (std::size_t k = 0; k < used.size(); ++k)
        res.segment<3>(Eigen::Index(3 * (std::size_t(j) * used.size() + k))) =
            back[k] * (at(used[k], j) - point) - common;
    }
    return res;
  };
  for (int iteration = 0; iteration < 8; ++iteration) {
    const Eigen::Vector3d u = axis.unitOrthogonal(), w = axis.cross(u);
    const auto shifted = [&](const Eigen::Vector4d& x) {
      return residuals((axis + x(0) * u + x(1) * w).normalized(), on_axis + x(2) * u + x(3) * w);
    };
    const Eigen::VectorXd base = shifted(Eigen::Vector4d::Zero());
    Eigen::MatrixXd jac(base.size(), 4);
    for (int p = 0; p < 4; ++p) {
      Eigen::Vector4d step = Eigen::Vector4d::Zero();
      step(p) = p < 2 ? 1e-6 : 1e-4;
      jac.col(p) = (shifted(step) - base) / step(p);
    }
    const Eigen::Vector4d delta = (jac.transpose() * jac).ldlt().solve(-jac.transpose() * base);
    axis = (axis + delta(0) * u + delta(1) * w).normalized();
    on_axis += delta(2) * u + delta(3) * w;
    if (delta.head<2>().norm() < 1e-10 && delta.tail<2>().norm() < 1e-7) break;
  }
  r.residual_mm = std::sqrt(residuals(axis, on_axis).squaredNorm() / double(std::size_t(n) * used.size()));
  // Then in the image, where the measurements are: one board turning about the axis by the encoder's
  // angles, its corners projected into every view against the corners found there. A pose from one view
  // is poorly determined along the camera's line of sight, and the 3D fit above weights that error as
  // much as the well-determined directions; the reprojection error weights each as the camera saw it.
  // Ten unknowns: the axis (four) and the board's pose at the first view (six), from the 3D fit.
  Eigen::Matrix3Xd flat(3, n), common(3, n);
  for (int j = 0; j < n; ++j) {
    const int row = j / board.pattern.cols, col = j % board.pattern.cols;
    flat.col(j) = Eigen::Vector3d(col * board.pattern.square_mm, row * board.pattern.square_mm, 0);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i : used)
      sum += Eigen::AngleAxisd(-(views[i].turntable_rad - views[first].turntable_rad), axis) *
             (at(i, j) - on_axis);
    common.col(j) = sum / double(used.size()) + on_axis;
  }
  const Eigen::Matrix4d board_pose = Eigen::umeyama(flat, common, false);
  Eigen::Matrix3d board_rotation = board_pose.topLeftCorner<3, 3>();
  Eigen::Vector3d board_translation = board_pose.topRightCorner<3, 1>();
  const cv::Matx33d k_matrix = camera_matrix(camera);
  const cv::Vec<double, 5> dist = distortion_of(camera);
  using Vector10d = Eigen::Matrix<double, 10, 1>;
  const auto reprojection = [&](const Vector10d& x) {
    const Eigen::Vector3d u = axis.unitOrthogonal(), w = axis.cross(u);
    const Eigen::Vector3d dir = (axis + x(0) * u + x(1) * w).normalized();
    const Eigen::Vector3d point = on_axis + x(2) * u + x(3) * w;
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(Eigen::Vector3d(x(4), x(5), x(6)).norm(),
                                                  Eigen::Vector3d(x(4), x(5), x(6)).norm() > 0
                                                      ? Eigen::Vector3d(x(4), x(5), x(6)).normalized()
                                                      : Eigen::Vector3d::UnitZ())
                                    .toRotationMatrix() *
                                board_rotation;
    const Eigen::Vector3d trans = board_translation + Eigen::Vector3d(x(7), x(8), x(9));
    Eigen::VectorXd res(Eigen::Index(2 * std::size_t(n) * used.size()));
    std::vector<cv::Point3d> object(static_cast<std::size_t>(n));
    std::vector<cv::Point2d> image;
    for (std::size_t k = 0; k < used.size(); ++k) {
      const std::size_t i = used[k];
      const Eigen::Matrix3d turn =
          Eigen::AngleAxisd(views[i].turntable_rad - views[first].turntable_rad, dir).toRotationMatrix();
      const Eigen::Vector3d lift = views[i].carriage_mm * carriage.scale * carriage.direction;
      for (int j = 0; j < n; ++j) {
        const Eigen::Vector3d c = turn * (rot * flat.col(j) + trans - point) + point - lift;
        object[std::size_t(j)] = {c.x(), c.y(), c.z()};
      }
      cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k_matrix, dist, image);
      for (int j = 0; j < n; ++j) {
        const cv::Point2f& seen = poses[i]->corners[std::size_t(j)];
        res(Eigen::Index(2 * (k * std::size_t(n) + std::size_t(j)))) = image[std::size_t(j)].x - seen.x;
        res(Eigen::Index(2 * (k * std::size_t(n) + std::size_t(j)) + 1)) = image[std::size_t(j)].y - seen.y;
      }
    }
    return res;
  };
  for (int iteration = 0; iteration < 10; ++iteration) {
    const Eigen::VectorXd base = reprojection(Vector10d::Zero());
    Eigen::MatrixXd jac(base.size(), 10);
    for (int p = 0; p < 10; ++p) {
      Vector10d step = Vector10d::Zero();
      step(p) = (p < 2 || (p >= 4 && p < 7)) ? 1e-6 : 1e-4;
      jac.col(p) = (reprojection(step) - base) / step(p);
    }
    const Vector10d delta = (jac.transpose() * jac).ldlt().solve(-jac.transpose() * base);
    if (!delta.allFinite()) break;
    const Eigen::Vector3d u = axis.unitOrthogonal(), w = axis.cross(u);
    axis = (axis + delta(0) * u + delta(1) * w).normalized();
    on_axis += delta(2) * u + delta(3) * w;
    const Eigen::Vector3d spin(delta(4), delta(5), delta(6));
    if (spin.norm() > 0) board_rotation = Eigen::AngleAxisd(spin.norm(), spin.normalized()) * board_rotation;
    board_translation += delta.tail<3>();
    if (delta.head<2>().norm() < 1e-10 && delta.segment<2>(2).norm() < 1e-7) break;
  }
  // The height origin from the last row, which stands stand_height above the turntable.
  double last_row = 0;
  for (int c = 0; c < board.pattern.cols; ++c) {
    const int j = (board.pattern.rows - 1) * board.pattern.cols + c;
    last_row += (board_rotation * flat.col(j) + board_translation).dot(axis);
  }
  last_row /= board.pattern.cols;
  out.axis_direction = axis;
  out.axis_point = on_axis + (last_row - board.stand_height_mm - on_axis.dot(axis)) * axis;
  // The turns the camera saw against the encoder's.
  double angle_sum = 0;
  for (std::size_t k = 0; k < turns_q.size(); ++k) {
    const Eigen::AngleAxisd turn(turns_q[k]);
    const double measured = turn.angle() * (turn.axis().dot(axis) >= 0 ? 1 : -1);
    angle_sum += std::pow((measured - encoder_turns[k]) * deg, 2);
  }
  out.angle_error_deg = std::sqrt(angle_sum / double(turns_q.size()));
  r.verdict = Verdict::good;
  judge(r, 0.1, 1.0, "the board must stand still on the turntable while it turns; fix it in place");
  if (out.angle_error_deg > 0.1) {
    mark_marginal(r, fmt::format("the turns the camera saw differ from the encoder's by {:.3f} degrees rms: "
                                 "check the turntable's counts per revolution",
                                 out.angle_error_deg));
  }
  return out;
}

LaserCalibration calibrate_laser(std::span<const GeometryView> views, const CameraIntrinsics& camera,
                                 const StandingBoard& board, const PeakOptions& peak_options) {
  LaserCalibration out;
  StageReport& r = out.report;
  r.stage = "laser";
  const auto poses = find_boards(views, camera, board, r);
  r.views_used = 0;
  std::vector<Eigen::Vector3d> points;
  const ChessboardPattern& p = board.pattern;
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (!poses[i]) continue;
    if (views[i].laser_on.size() != views[i].board.size()) {
      r.view_problems[i] = "no laser-on frame of this view";
      continue;
    }
    // The stripe where it crosses the checkered area (inset by half a square from its edge).
    const auto on = GreyView::of(views[i].laser_on, camera.width, camera.height);
    const auto off = GreyView::of(views[i].board, camera.width, camera.height);
    const auto peaks = find_peaks(on, &off, peak_options);
    std::vector<cv::Point3d> outline3;
    for (const auto& [c, rr] : std::vector<std::pair<double, double>>{
             {-0.5, -0.5}, {p.cols - 0.5, -0.5}, {p.cols - 0.5, p.rows - 0.5}, {-0.5, p.rows - 0.5}})
      outline3.emplace_back(c * p.square_mm, rr * p.square_mm, 0);
    cv::Mat rvec, r_mat;
    cv::eigen2cv(poses[i]->rotation, r_mat);
    cv::Rodrigues(r_mat, rvec);
    cv::Mat tvec;
    cv::eigen2cv(poses[i]->translation, tvec);
    std::vector<cv::Point2d> outline;
    cv::projectPoints(outline3, rvec, tvec, camera_matrix(camera), distortion_of(camera), outline);
    std::vector<cv::Point2f> polygon(outline.begin(), outline.end());
    std::vector<cv::Point2d> pixels;
    for (std::size_t y = 0; y < peaks.size(); ++y)
      if (peaks[y].status == PeakStatus::found &&
          cv::pointPolygonTest(polygon, cv::Point2f(peaks[y].x, float(y)), false) > 0)
        pixels.emplace_back(peaks[y].x, double(y));
    if (pixels.size() < 50) {
      r.view_problems[i] = fmt::format(
          "the stripe crosses the board in {} rows: turn the board so the laser "
          "crosses it, and check the exposure",
          pixels.size());
      continue;
    }
    std::vector<cv::Point2d> normalised;
    cv::undistortPoints(pixels, normalised, camera_matrix(camera), distortion_of(camera), cv::noArray(),
                        cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-10));
    const Eigen::Vector3d n = poses[i]->rotation.col(2);
    const double d = n.dot(poses[i]->translation);
    // The sheet travels with the head, so its points stay where the camera saw them, whatever the
    // carriage's height.
    for (const auto& q : normalised) {
      const Eigen::Vector3d ray(q.x, q.y, 1);
      const double t = d / n.dot(ray);
      if (t > 0) points.push_back(t * ray);
    }
    ++r.views_used;
  }
  out.points = int(points.size());
  out.laser_points = points;
  if (r.views_used < 2 || points.size() < 200) {
    r.reasons.push_back(
        fmt::format("laser points from {} views ({} points): at least 2 views with the stripe across "
                    "the board are needed; turn the board between them",
                    r.views_used, points.size()));
    return out;
  }
  // Robust fit: the plane of three random points that most points agree with (within 0.15 mm), then a
  // least-squares fit to those. A fixed seed keeps the stage repeatable.
  std::mt19937 rng(20261224);
  std::uniform_int_distribution<std::size_t> pick(0, points.size() - 1);
  std::size_t best = 0;
  Eigen::Vector3d best_n(0, 1, 0), best_c = points.front();
  for (int iteration = 0; iteration < 300; ++iteration) {
    const Eigen::Vector3d a = points[pick(rng)], b = points[pick(rng)], c = points[pick(rng)];
    Eigen::Vector3d nn = (b - a).cross(c - a);
    if (nn.norm() < 1e-6) continue;
    nn.normalize();
    std::size_t agree = 0;
    for (const auto& q : points) agree += std::abs(nn.dot(q - a)) < 0.15;
    if (agree > best) best = agree, best_n = nn, best_c = a;
  }
  std::vector<Eigen::Vector3d> inliers;
  for (const auto& q : points)
    if (std::abs(best_n.dot(q - best_c)) < 0.15) inliers.push_back(q);
  const Plane plane = fit_plane(inliers);
  out.inliers = int(inliers.size());
  out.normal = plane.normal;
  out.offset_mm = plane.normal.dot(plane.centre);
  if (out.offset_mm < 0) out.normal = -out.normal, out.offset_mm = -out.offset_mm;
  r.residual_mm = plane.rms;
  r.verdict = Verdict::good;
  judge(r, 0.1, 0.5, "the stripe is blurred or the board not flat: check the laser's focus and the board");
  const double share = double(inliers.size()) / double(points.size());
  if (share < 0.8) {
    mark_marginal(r, fmt::format("only {:.0f} % of the laser points lie on one plane: reflections or stray "
                                 "light; darken the room",
                                 100 * share));
  }
  return out;
}

ScannerGeometry assemble_geometry(const CameraIntrinsics& camera, const CarriageCalibration& carriage,
                                  const TurntableCalibration& turntable, const LaserCalibration& laser) {
  ScannerGeometry g;
  g.camera = camera;
  g.laser_normal = laser.normal;
  g.laser_offset_mm = laser.offset_mm;
  g.axis_point = turntable.axis_point;
  g.axis_direction = turntable.axis_direction;
  g.carriage_direction = carriage.direction * carriage.scale;
  // Angle 0 is the laser's half plane on the camera's side: the direction in the plane, across the
  // axis, towards the camera.
  const Eigen::Vector3d up = turntable.axis_direction;
  Eigen::Vector3d towards = -turntable.axis_point;
  towards -= towards.dot(laser.normal) * laser.normal;
  towards -= towards.dot(up) * up;
  g.angle_zero = towards.normalized();
  return g;
}

namespace {

cv::Scalar verdict_bgr(Verdict v) {
  return v == Verdict::good       ? cv::Scalar(80, 255, 80)
         : v == Verdict::marginal ? cv::Scalar(0, 200, 255)
                                  : cv::Scalar(60, 60, 255);
}

/// A grey frame of the camera's size as a colour picture to draw on (a dark panel when it is not one).
cv::Mat bgr_frame(std::span<const std::uint8_t> grey, int width, int height) {
  if (grey.size() != std::size_t(width) * std::size_t(height))
    return {height, width, CV_8UC3, cv::Scalar(32, 32, 32)};
  const cv::Mat wrapped(height, width, CV_8UC1, const_cast<std::uint8_t*>(grey.data()));  // read only
  cv::Mat bgr;
  cv::cvtColor(wrapped, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

/// Points in the camera's frame to pixels (those in front of it).
std::vector<cv::Point2f> to_pixels(const std::vector<Eigen::Vector3d>& points,
                                   const CameraIntrinsics& camera) {
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : points)
    if (p.z() > 1) object.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> image;
  if (!object.empty())
    cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), camera_matrix(camera),
                      distortion_of(camera), image);
  return {image.begin(), image.end()};
}

/// A colour per view, around the hue circle.
cv::Scalar view_colour(std::size_t i, std::size_t n) {
  const cv::Mat hsv(1, 1, CV_8UC3,
                    cv::Scalar(double(i) * 170.0 / double(std::max<std::size_t>(n, 1)), 220, 255));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const auto c = bgr.at<cv::Vec3b>(0, 0);
  return {double(c[0]), double(c[1]), double(c[2])};
}

}  // namespace

Image stage_picture(const StageReport& report, std::span<const GeometryView> views,
                    const CameraIntrinsics& camera, const StandingBoard& board, const StageFit& fit) {
  const int w = camera.width, h = camera.height;
  if (w <= 0 || h <= 0) throw ArgumentError("stage_picture: the camera has no size");
  const ChessboardPattern& pattern = board.pattern;
  const int n_corners = pattern.cols * pattern.rows;
  const std::array<int, 4> outer{0, pattern.cols - 1, n_corners - pattern.cols, n_corners - 1};
  std::vector<std::optional<BoardPoseFound>> poses;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < views.size(); ++i) {
    poses.push_back(find_board(views[i], camera, pattern));
    if (poses.back()) used.push_back(i);
  }
  const bool laser_stage = fit.laser != nullptr;
  const bool turntable_stage = !laser_stage && fit.turntable != nullptr;

  // The main view: the first (carriage) or middle (turntable) one used; for the laser, a view with the
  // stripe.
  std::optional<std::size_t> main;
  if (laser_stage) {
    for (std::size_t i = 0; i < views.size() && !main; ++i)
      if (!views[i].laser_on.empty()) main = i;
  } else if (!used.empty()) {
    main = turntable_stage ? used[used.size() / 2] : used.front();
  }
  cv::Mat panel =
      main ? bgr_frame(laser_stage ? views[*main].laser_on : views[*main].board, w, h) : bgr_frame({}, w, h);
  const int thick = std::max(2, w / 400);
  if (laser_stage) {
    std::vector<cv::Point2f> pixels = to_pixels(fit.laser->laser_points, camera);
    std::size_t k = 0;
    for (const Eigen::Vector3d& p : fit.laser->laser_points) {
      if (p.z() <= 1) continue;
      const double off = std::abs(fit.laser->normal.dot(p) - fit.laser->offset_mm);
      const cv::Scalar c = off < 0.1   ? cv::Scalar(80, 230, 80)
                           : off < 0.3 ? cv::Scalar(0, 190, 255)
                                       : cv::Scalar(60, 60, 255);
      cv::circle(panel, pixels[k++], thick, c, cv::FILLED, cv::LINE_AA);
    }
  } else if (turntable_stage && main && fit.carriage) {
    // The axis in the main view's camera frame: the camera rose with the carriage.
    const Eigen::Vector3d axis = fit.turntable->axis_direction.normalized();
    const Eigen::Vector3d origin =
        fit.turntable->axis_point - views[*main].carriage_mm * fit.carriage->scale * fit.carriage->direction;
    for (const int j : outer) {
      const Eigen::Vector3d p = corner_in_camera(*poses[*main], pattern, j);
      std::vector<Eigen::Vector3d> circle;
      for (int a = -70; a <= 70; ++a)
        circle.push_back(origin + Eigen::AngleAxisd(a / deg, axis) * (p - origin));
      std::vector<cv::Point> line;
      for (const cv::Point2f& q : to_pixels(circle, camera)) line.emplace_back(int(q.x), int(q.y));
      cv::polylines(panel, line, false, {255, 200, 0}, thick, cv::LINE_AA);
    }
  }
  if (!laser_stage) {
    // The outer corners found in every used view, coloured by view; along the carriage, joined.
    for (const int j : outer) {
      std::vector<cv::Point> track;
      for (std::size_t k = 0; k < used.size(); ++k) {
        const cv::Point2f& c = poses[used[k]]->corners[std::size_t(j)];
        cv::circle(panel, c, 3 * thick, view_colour(k, used.size()), thick, cv::LINE_AA);
        track.emplace_back(int(c.x), int(c.y));
      }
      if (!turntable_stage && track.size() > 1)
        cv::polylines(panel, track, false, {255, 200, 0}, thick, cv::LINE_AA);
    }
  }

  constexpr int panel_w = 640, thumb_w = 160, columns = 4, strip = 70;
  const int panel_h = std::max(1, int(std::lround(panel_w * double(h) / w)));
  const int thumb_h = std::max(1, int(std::lround(thumb_w * double(h) / w)));
  const int rows = int((views.size() + columns - 1) / columns);
  cv::Mat sheet(panel_h + rows * thumb_h + strip, panel_w, CV_8UC3, cv::Scalar(32, 32, 32));
  cv::resize(panel, sheet(cv::Rect(0, 0, panel_w, panel_h)), {panel_w, panel_h}, 0, 0, cv::INTER_AREA);
  for (std::size_t i = 0; i < views.size(); ++i) {
    cv::Mat view = bgr_frame(views[i].board, w, h);
    if (poses[i]) cv::drawChessboardCorners(view, {pattern.cols, pattern.rows}, poses[i]->corners, true);
    cv::Mat thumb;
    cv::resize(view, thumb, {thumb_w, thumb_h}, 0, 0, cv::INTER_AREA);
    if (!poses[i]) {
      cv::line(thumb, {0, 0}, {thumb_w - 1, thumb_h - 1}, {40, 40, 230}, 2);
      cv::line(thumb, {thumb_w - 1, 0}, {0, thumb_h - 1}, {40, 40, 230}, 2);
    }
    cv::rectangle(thumb, {0, 0}, {thumb_w, 16}, {0, 0, 0}, cv::FILLED);
    cv::putText(thumb, poses[i] ? views[i].name : views[i].name + ", not used", {3, 12},
                cv::FONT_HERSHEY_SIMPLEX, 0.36, poses[i] ? cv::Scalar(80, 255, 80) : cv::Scalar(60, 60, 255),
                1, cv::LINE_AA);
    const int col = int(i % columns), row = int(i / columns);
    thumb.copyTo(sheet(cv::Rect(col * thumb_w, panel_h + row * thumb_h, thumb_w, thumb_h)));
  }
  const int y0 = panel_h + rows * thumb_h;
  const std::string stage = report.stage.empty() ? std::string("stage") : report.stage;
  cv::putText(sheet,
              fmt::format("{} {}: {} of {} views, residual {:.4f} mm", stage, to_string(report.verdict),
                          report.views_used, report.views, report.residual_mm),
              {8, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, verdict_bgr(report.verdict), 1, cv::LINE_AA);
  std::string detail;
  if (laser_stage)
    detail = fmt::format("{} of {} laser points on the plane (green < 0.1 mm, amber < 0.3 mm, red beyond)",
                         fit.laser->inliers, fit.laser->points);
  else if (turntable_stage)
    detail = fmt::format("axis through ({:.1f}, {:.1f}, {:.1f}) mm; turns against the encoder {:.3f} deg rms",
                         fit.turntable->axis_point.x(), fit.turntable->axis_point.y(),
                         fit.turntable->axis_point.z(), fit.turntable->angle_error_deg);
  else if (fit.carriage)
    detail = fmt::format("direction ({:.4f}, {:.4f}, {:.4f}), scale {:.5f}", fit.carriage->direction.x(),
                         fit.carriage->direction.y(), fit.carriage->direction.z(), fit.carriage->scale);
  cv::putText(sheet, detail, {8, y0 + 40}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {220, 220, 220}, 1, cv::LINE_AA);
  if (!report.reasons.empty()) {
    std::string reason = report.reasons.front();
    if (reason.size() > 100) reason = reason.substr(0, 97) + "...";
    cv::putText(sheet, reason, {8, y0 + 60}, cv::FONT_HERSHEY_SIMPLEX, 0.38, verdict_bgr(report.verdict), 1,
                cv::LINE_AA);
  }
  Image out(sheet.cols, sheet.rows);
  for (int y = 0; y < sheet.rows; ++y) {
    const auto* row = sheet.ptr<cv::Vec3b>(y);
    for (int x = 0; x < sheet.cols; ++x) out.at(x, y) = {row[x][2], row[x][1], row[x][0]};
  }
  return out;
}

}  // namespace scanmesh::acquisition

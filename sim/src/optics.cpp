#include "scanmesh/sim/optics.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <mutex>
#include <numbers>
#include <random>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"

namespace scanmesh::sim {

namespace {

constexpr double deg = std::numbers::pi / 180;

Eigen::Vector2d distort(const CameraModel& c, double x, double y) {
  const auto& [k1, k2, p1, p2, k3] = c.distortion;
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {xd, yd};
}

/// The rays through every pixel corner of a camera, made once per camera model: every board frame of a
/// calibration is rendered with the same camera, and undistorting is most of a frame's cost.
std::shared_ptr<const std::vector<Eigen::Vector3d>> corner_rays(const CameraModel& camera) {
  static std::mutex mutex;
  static CameraModel cached_camera;
  static std::shared_ptr<const std::vector<Eigen::Vector3d>> cached;
  const auto same = [](const CameraModel& a, const CameraModel& b) {
    return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx &&
           a.cy == b.cy && a.distortion == b.distortion;
  };
  std::lock_guard lock(mutex);
  if (cached && same(cached_camera, camera)) return cached;
  const int lw = camera.width + 1, lh = camera.height + 1;
  auto rays = std::make_shared<std::vector<Eigen::Vector3d>>(std::size_t(lw) * std::size_t(lh));
  std::vector<std::function<void()>> tasks;
  for (int v0 = 0; v0 < lh; v0 += 64)
    tasks.emplace_back([&, v0] {
      for (int v = v0; v < std::min(v0 + 64, lh); ++v)
        for (int u = 0; u < lw; ++u) (*rays)[std::size_t(v) * lw + u] = camera.ray_camera(u - 0.5, v - 0.5);
    });
  run_tasks(tasks);
  cached_camera = camera;
  cached = std::move(rays);
  return cached;
}

}  // namespace

Eigen::Vector2d CameraModel::project_camera(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d d = distort(*this, p.x() / p.z(), p.y() / p.z());
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector3d CameraModel::ray_camera(double u, double v) const {
  // The undistorted point is the fixed point of p = target - (distort(p) - p), started at the distorted
  // point: the distortion is a small correction over the image, so each step gains about two digits and
  // a dozen reach double precision (cheaper than Newton with its Jacobian, which rendering feels).
  const Eigen::Vector2d target((u - cx) / fx, (v - cy) / fy);
  Eigen::Vector2d p = target;
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector2d next = p + (target - distort(*this, p.x(), p.y()));
    const double change = (next - p).squaredNorm();
    p = next;
    if (change < 1e-30) break;
  }
  return {p.x(), p.y(), 1.0};
}

HeadOptics HeadOptics::cls20() {
  HeadOptics o;
  const double a = 30 * deg;
  CameraModel& c = o.camera;
  c.position = Eigen::Vector3d(420 * std::cos(a), 420 * std::sin(a), 0) + Eigen::Vector3d(0.8, -0.6, 1.1);
  // Looking at the axis, image rows down the axis: camera z towards the axis, y down, x = y cross z.
  const Eigen::Vector3d z = Eigen::Vector3d(-std::cos(a), -std::sin(a), 0);
  const Eigen::Vector3d y(0, 0, -1);
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d nominal;
  nominal.row(0) = x;
  nominal.row(1) = y;
  nominal.row(2) = z;
  // As assembled: a few tenths of a degree off the nominal aim.
  c.rotation = (Eigen::AngleAxisd(0.25 * deg, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(-0.4 * deg, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(0.15 * deg, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix() *
               nominal;
  // The sheet: 0.3 mm beside the axis and 0.2 degrees off vertical, as mounted.
  o.laser_normal = Eigen::AngleAxisd(0.2 * deg, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitY();
  o.laser_origin = Eigen::Vector3d(420, 0, 0) + 0.3 * o.laser_normal;
  return o;
}

std::vector<BoardPose> held_board_poses(const CameraModel& camera, const ChessboardTarget& board, int count,
                                        std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  const double sq = board.square_mm;
  const Eigen::Vector3d centre((board.cols - 1) * sq / 2, (board.rows - 1) * sq / 2, 0);
  const std::array<Eigen::Vector3d, 4> outline = {
      Eigen::Vector3d(-2 * sq, -2 * sq, 0), Eigen::Vector3d(board.cols * sq + sq, -2 * sq, 0),
      Eigen::Vector3d(-2 * sq, board.rows * sq + sq, 0),
      Eigen::Vector3d(board.cols * sq + sq, board.rows * sq + sq, 0)};
  std::vector<BoardPose> poses;
  for (int k = 0; k < count; ++k) {
    // Aim at a cell of a 3 x 3 grid over the image in turn, so that the views reach its corners.
    const double cell_u = (k % 3 + 0.5) / 3, cell_v = ((k / 3) % 3 + 0.5) / 3;
    for (int attempt = 0; attempt < 400; ++attempt) {
      const double shrink = 1 - attempt / 400.0;  // towards the centre when the board does not fit
      const double u = camera.width * (0.5 + (cell_u - 0.5) * shrink + 0.06 * (unit(rng) - 0.5));
      const double v = camera.height * (0.5 + (cell_v - 0.5) * shrink + 0.06 * (unit(rng) - 0.5));
      const double depth = 320 + 200 * unit(rng);
      const double tilt = (15 + 25 * unit(rng)) * deg, axis_angle = 2 * std::numbers::pi * unit(rng);
      const Eigen::Vector3d axis(std::cos(axis_angle), std::sin(axis_angle), 0);
      BoardPose pose;
      pose.rotation = (Eigen::AngleAxisd(tilt, axis) *
                       Eigen::AngleAxisd((unit(rng) - 0.5) * 40 * deg, Eigen::Vector3d::UnitZ()))
                          .toRotationMatrix();
      pose.translation = depth * camera.ray_camera(u, v) - pose.rotation * centre;
      bool inside = true;
      for (const auto& corner : outline) {
        const Eigen::Vector3d p = pose.rotation * corner + pose.translation;
        const Eigen::Vector2d px = camera.project_camera(p);
        inside = inside && p.z() > 50 && px.x() > 8 && px.y() > 8 && px.x() < camera.width - 9 &&
                 px.y() < camera.height - 9;
      }
      if (inside) {
        poses.push_back(pose);
        break;
      }
    }
    if (int(poses.size()) != k + 1)
      throw ArgumentError("held_board_poses: the board does not fit in the camera's view at 320 to 520 mm");
  }
  return poses;
}

BoardPose board_on_turntable(const HeadOptics& optics, const TurntableBoard& placement, double turntable_rad,
                             double carriage_mm) {
  const double phi = placement.facing_rad + turntable_rad;
  const Eigen::Vector3d out(std::cos(phi), std::sin(phi), 0);
  const Eigen::Vector3d right(-std::sin(phi), std::cos(phi), 0), down(0, 0, -1);
  const ChessboardTarget& b = placement.board;
  const double sq = b.square_mm;
  // The first inner corner, in the turntable's frame: rows run down from it, columns to the right.
  const Eigen::Vector3d first = placement.radius_mm * out - right * ((b.cols - 1) * sq / 2) +
                                Eigen::Vector3d(0, 0, placement.stand_height_mm() + (b.rows - 1) * sq);
  Eigen::Matrix3d axes;  // board -> turntable frame
  axes.col(0) = right;
  axes.col(1) = down;
  axes.col(2) = right.cross(down);
  // Turntable frame -> head frame: down by the carriage's height; head -> camera.
  const CameraModel& c = optics.camera;
  BoardPose pose;
  pose.rotation = c.rotation * axes;
  pose.translation = c.rotation * (first - Eigen::Vector3d(0, 0, carriage_mm) - c.position);
  return pose;
}

SheetLight sheet_in_camera(const HeadOptics& optics) {
  SheetLight s;
  const Eigen::Vector3d n = optics.laser_normal.normalized();
  s.normal = optics.camera.rotation * n;
  s.offset_mm = n.dot(optics.laser_origin - optics.camera.position);
  s.sigma_mm = optics.laser_thickness_mm / 2;
  return s;
}

std::vector<std::uint8_t> render_chessboard(const CameraModel& camera, const ChessboardTarget& board,
                                            const BoardPose& pose, const SensorModel& sensor, double gain_db,
                                            std::uint64_t seed, const SheetLight* laser, double exposure) {
  const std::size_t n = std::size_t(camera.width) * std::size_t(camera.height);
  std::vector<float> electrons(n);
  const Eigen::Vector3d normal = pose.rotation.col(2);
  const double plane = normal.dot(pose.translation);
  const Eigen::Matrix3d to_board = pose.rotation.transpose();
  const double sq = board.square_mm;
  const double white = 0.72 * sensor.full_well_e, black = 0.05 * sensor.full_well_e;
  // Each pixel is the mean of its four corners, so one ray per pixel corner serves four pixels.
  const int lw = camera.width + 1;
  // The laser's light at a ray's landing point on the board (0 off the board).
  const auto laser_at = [&](const Eigen::Vector3d& d) {
    const double along = normal.dot(d);
    if (laser == nullptr || std::abs(along) < 1e-9) return 0.0;
    const double t = plane / along;
    if (t <= 0) return 0.0;
    const Eigen::Vector3d p = t * d;
    const Eigen::Vector3d b = to_board * (p - pose.translation);
    const double a = b.x() / sq, c = b.y() / sq;
    if (!(a > -2 && a < board.cols + 1 && c > -2 && c < board.rows + 1)) return 0.0;
    const bool in_pattern = a > -1 && a < board.cols && c > -1 && c < board.rows;
    const bool dark = in_pattern && ((int(std::floor(a)) + int(std::floor(c))) & 1) == 0;
    const double off_sheet = laser->normal.dot(p) - laser->offset_mm;
    const double cosine = std::abs(laser->normal.cross(normal).norm());  // the sheet's incidence on the board
    return laser->peak_e * (dark ? 0.07 : 0.72) * cosine *
           std::exp(-off_sheet * off_sheet / (2 * laser->sigma_mm * laser->sigma_mm));
  };
  const auto light_at = [&](const Eigen::Vector3d& d, double su, double sv) {
    const double along = normal.dot(d);
    // The room behind the board: dim, with a little structure.
    double value = sensor.full_well_e * (0.12 + 0.04 * std::sin(0.013 * su) * std::cos(0.017 * sv));
    if (std::abs(along) > 1e-9) {
      const double t = plane / along;
      if (t > 0) {
        const Eigen::Vector3d b = to_board * (t * d - pose.translation);
        const double a = b.x() / sq, c = b.y() / sq;
        if (a > -2 && a < board.cols + 1 && c > -2 && c < board.rows + 1) {
          const double light = 0.9 + 0.1 * (a / (board.cols + 1));  // paper lit a little unevenly
          const bool in_pattern = a > -1 && a < board.cols && c > -1 && c < board.rows;
          const bool dark = in_pattern && ((int(std::floor(a)) + int(std::floor(c))) & 1) == 0;
          value = (dark ? black : white) * light;
        }
      }
    }
    return value;
  };
  const auto ray_table = corner_rays(camera);
  const std::vector<Eigen::Vector3d>& rays = *ray_table;
  std::vector<double> corners(std::size_t(lw) * std::size_t(camera.height + 1));
  std::vector<std::function<void()>> tasks;
  constexpr int band = 64;
  for (int v0 = 0; v0 <= camera.height; v0 += band)
    tasks.emplace_back([&, v0] {
      for (int v = v0; v < std::min(v0 + band, camera.height + 1); ++v)
        for (int u = 0; u < lw; ++u)
          corners[std::size_t(v) * lw + u] = light_at(rays[std::size_t(v) * lw + u], u - 0.5, v - 0.5);
    });
  run_tasks(tasks);
  // A pixel its corners see alike (within 1 % of the full well: the paper's and the room's shading vary
  // far less from pixel to pixel) is uniform; one an edge crosses is integrated on an 8 x 8 grid, so that
  // an edge's image moves with the edge by any fraction of a pixel (the corners alone would hold it still
  // for a whole pixel, and bias the corners the calibration finds by up to half of one).
  std::vector<std::function<void()>> pixel_tasks;
  for (int v0 = 0; v0 < camera.height; v0 += band)
    pixel_tasks.emplace_back([&, v0] {
      for (int v = v0; v < std::min(v0 + band, camera.height); ++v)
        for (int u = 0; u < camera.width; ++u) {
          const std::size_t i = std::size_t(v) * lw + u;
          const double a = corners[i], b = corners[i + 1], c = corners[i + lw], d = corners[i + lw + 1];
          double value = (a + b + c + d) / 4;
          if (std::max({a, b, c, d}) - std::min({a, b, c, d}) > 0.01 * sensor.full_well_e) {
            constexpr int kSub = 8;
            double sum = 0;
            for (int sy = 0; sy < kSub; ++sy)
              for (int sx = 0; sx < kSub; ++sx) {
                const double tx = (sx + 0.5) / kSub, ty = (sy + 0.5) / kSub;
                const Eigen::Vector3d ray = (1 - ty) * ((1 - tx) * rays[i] + tx * rays[i + 1]) +
                                            ty * ((1 - tx) * rays[i + lw] + tx * rays[i + lw + 1]);
                sum += light_at(ray, u - 0.5 + tx, v - 0.5 + ty);
              }
            value = sum / (kSub * kSub);
          }
          electrons[std::size_t(v) * camera.width + u] = static_cast<float>(value);
        }
    });
  run_tasks(pixel_tasks);
  if (laser != nullptr) {
    // The sheet is a fraction of a pixel thick: each pixel near it is integrated on a 6 x 6 grid. Which
    // pixels are near: those whose corner rays land within 6 sigma of the plane, or on both sides of it.
    const auto signed_distance = [&](const Eigen::Vector3d& d) {
      const double along = normal.dot(d);
      if (std::abs(along) < 1e-9) return 1e9;
      const double t = plane / along;
      return t > 0 ? laser->normal.dot(t * d) - laser->offset_mm : 1e9;
    };
    std::vector<double> side(corners.size());
    for (int v = 0; v <= camera.height; ++v)
      for (int u = 0; u < lw; ++u)
        side[std::size_t(v) * lw + u] = signed_distance(rays[std::size_t(v) * lw + u]);
    const double near = 6 * laser->sigma_mm;
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u) {
        const std::size_t i = std::size_t(v) * lw + u;
        const double a = side[i], b = side[i + 1], c = side[i + lw], d = side[i + lw + 1];
        const double lo = std::min({a, b, c, d}), hi = std::max({a, b, c, d});
        if (lo > near || hi < -near || hi > 1e8) continue;
        // Rays inside the pixel, interpolated between its corners' (the distortion is smooth at this scale).
        double sum = 0;
        for (int sy = 0; sy < 6; ++sy)
          for (int sx = 0; sx < 6; ++sx) {
            const double tx = (sx + 0.5) / 6, ty = (sy + 0.5) / 6;
            sum += laser_at((1 - ty) * ((1 - tx) * rays[i] + tx * rays[i + 1]) +
                            ty * ((1 - tx) * rays[i + lw] + tx * rays[i + lw + 1]));
          }
        const double speckle = 1 + laser->speckle_contrast * normal_noise(seed ^ 0x77, i);
        electrons[std::size_t(v) * camera.width + u] += static_cast<float>(std::max(0.0, sum / 36 * speckle));
      }
  }
  for (float& e : electrons) e = static_cast<float>(e * exposure);
  std::vector<std::uint8_t> out(n);
  expose_pixels(electrons, sensor, gain_db, seed, out);
  return out;
}

}  // namespace scanmesh::sim

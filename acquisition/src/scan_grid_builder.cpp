#include "scanmesh/acquisition/scan_grid_builder.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <opencv2/calib3d.hpp>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"

namespace scanmesh::acquisition {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

cv::Matx33d camera_matrix(const CameraIntrinsics& c) { return {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}; }
cv::Vec<double, 5> distortion(const CameraIntrinsics& c) {
  return {c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3], c.distortion[4]};
}

/// The turntable's frame in the camera's (triangulate's), and the way back.
struct Frames {
  Eigen::Vector3d up, e1, e2;
  explicit Frames(const ScannerGeometry& g) {
    up = g.axis_direction.normalized();
    e1 = (g.angle_zero - g.angle_zero.dot(up) * up).normalized();
    e2 = up.cross(e1);
  }
  /// A point of the figure's frame, seen by the camera at this turntable angle and carriage height.
  Eigen::Vector3d to_camera(const ScannerGeometry& g, const Eigen::Vector3d& figure, double turntable_rad,
                            double carriage_mm) const {
    const Eigen::Vector3d t = Eigen::AngleAxisd(turntable_rad, Eigen::Vector3d::UnitZ()) * figure;
    return t.x() * e1 + t.y() * e2 + t.z() * up + g.axis_point - carriage_mm * g.carriage_direction;
  }
  /// to_camera at one turntable angle and carriage height as a rotation and a shift, for many points.
  struct View {
    Eigen::Matrix3d rotation;
    Eigen::Vector3d shift;
    Eigen::Vector3d operator()(const Eigen::Vector3d& figure) const { return rotation * figure + shift; }
  };
  View view(const ScannerGeometry& g, double turntable_rad, double carriage_mm) const {
    Eigen::Matrix3d frame;
    frame << e1, e2, up;
    return {frame * Eigen::AngleAxisd(turntable_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
            g.axis_point - carriage_mm * g.carriage_direction};
  }
  /// Where the camera is, in the figure's frame.
  Eigen::Vector3d camera_in_figure(const ScannerGeometry& g, double turntable_rad, double carriage_mm) const {
    const Eigen::Vector3d q = carriage_mm * g.carriage_direction - g.axis_point;
    const Eigen::Vector3d t(q.dot(e1), q.dot(e2), q.dot(up));
    return Eigen::AngleAxisd(-turntable_rad, Eigen::Vector3d::UnitZ()) * t;
  }
};

double wrap_angle(double a) {
  a = std::fmod(a, 2 * std::numbers::pi);
  return a < 0 ? a + 2 * std::numbers::pi : a;
}

/// One profile's crossing of a grid row.
struct RowSample {
  double angle = nan, r = nan;
  int profile = -1;  ///< its column index in the pass
};

/// The grid's points from a table of each column's direction (ScanGrid::point's cosine and sine, once).
class GridPoints {
 public:
  explicit GridPoints(const ScanGrid& grid) : grid_(grid) {
    for (int u = 0; u < grid.n_angle(); ++u)
      column_.emplace_back(std::cos(grid.angle_at(u)), std::sin(grid.angle_at(u)));
  }
  Eigen::Vector3d operator()(int u, int v, double r) const {
    const auto& [c, s] = column_[std::size_t(u)];
    return {r * c, r * s, grid_.height_at(v)};
  }
  Eigen::Vector3d radial(int u) const {
    return {column_[std::size_t(u)].first, column_[std::size_t(u)].second, 0};
  }
  /// The cell's outward surface normal from its neighbours' points (radial where they are void).
  Eigen::Vector3d normal(int u, int v, double r) const {
    const int nh = grid_.n_height();
    const auto at = [&](int uu, int vv, Eigen::Vector3d& q) {
      uu = grid_.wrap_u(uu);
      if (vv < 0 || vv >= nh || !grid_.valid(uu, vv)) return false;
      q = (*this)(uu, vv, grid_.radius(uu, vv));
      return true;
    };
    const Eigen::Vector3d here = (*this)(u, v, r);
    Eigen::Vector3d a, b, c, d;
    const Eigen::Vector3d du =
        at(u + 1, v, a) && at(u - 1, v, b) ? Eigen::Vector3d(a - b) : Eigen::Vector3d::Zero();
    Eigen::Vector3d dv = Eigen::Vector3d::Zero();
    if (at(u, v + 1, c) && at(u, v - 1, d))
      dv = c - d;
    else if (at(u, v + 1, c))
      dv = c - here;
    else if (at(u, v - 1, d))
      dv = here - d;
    Eigen::Vector3d n = du.cross(dv);
    if (!(n.norm() > 1e-9)) return radial(u);
    n.normalize();
    return n.dot(radial(u)) < 0 ? Eigen::Vector3d(-n) : n;
  }

 private:
  const ScanGrid& grid_;
  std::vector<std::pair<double, double>> column_;
};

void texture_grid(ScanGrid& grid, const ScannerGeometry& g, const ScanPlan& plan,
                  std::span<const TextureView> views) {
  for (const TextureView& view : views)
    if ((view.channels != 1 && view.channels != 3) ||
        view.pixels.size() != std::size_t(std::max(view.width, 0)) * std::size_t(std::max(view.height, 0)) *
                                  std::size_t(std::max(view.channels, 0)))
      throw ArgumentError(fmt::format("texture view {} of pass {}: {} x {} pixels of {} channels in {} bytes",
                                      view.index, view.pass + 1, view.width, view.height, view.channels,
                                      view.pixels.size()));
  const int na = grid.n_angle(), nh = grid.n_height();
  const Frames f(g);
  const GridPoints point(grid);
  struct Facing {
    double azimuth, height;
    Eigen::Vector3d centre;
    Frames::View to_camera;
  };
  std::vector<Facing> facing;
  facing.reserve(views.size());
  for (const TextureView& view : views) {
    const Eigen::Vector3d c = f.camera_in_figure(g, view.turntable_rad, view.carriage_mm);
    facing.push_back(
        {wrap_angle(std::atan2(c.y(), c.x())), c.z(), c, f.view(g, view.turntable_rad, view.carriage_mm)});
  }
  // The tents' half widths: the spacing of the views around a pass, and of the passes' camera heights.
  const int per_pass = std::max(1, plan.texture_views);
  const double azimuth_step = 2 * std::numbers::pi / per_pass;
  std::vector<double> heights(facing.size());
  std::transform(facing.begin(), facing.end(), heights.begin(), [](const Facing& x) { return x.height; });
  std::sort(heights.begin(), heights.end());
  heights.erase(
      std::unique(heights.begin(), heights.end(), [](double a, double b) { return std::abs(a - b) < 1.0; }),
      heights.end());
  double height_step = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < heights.size(); ++i)
    height_step = std::min(height_step, heights[i] - heights[i - 1]);

  // What each view sees: a depth map of the grid's surface from its camera, a quarter of the camera's
  // resolution, pinhole (the lens's distortion moves a point by under a pixel here). Each quad between
  // four valid samples fills the pixels its corners span with its nearest depth, so the map has no gaps
  // between cells however far apart they project. A cell further from the camera than the surface its
  // pixel sees is hidden from that view (the nose before a cheek, an ear's rim before its bowl): blended
  // in, it would ghost the occluder's colours.
  const CameraIntrinsics& cam = g.camera;
  constexpr int kDepthScale = 4;
  constexpr float kHiddenMm = 3;         // behind the seen surface by more than this: hidden
  constexpr double kLargestQuadPx = 64;  // a quad wider than this in the map grazes the view: left out
  const int depth_w = std::max(1, cam.width / kDepthScale), depth_h = std::max(1, cam.height / kDepthScale);
  struct Pixel {
    double x = 0, y = 0;  ///< in the depth map's pixels
    float z = 0;
    bool ok = false;
  };
  const auto project = [&](const Eigen::Vector3d& pc) {
    Pixel p;
    if (!(pc.z() > 1e-3)) return p;
    p.x = (cam.fx * pc.x() / pc.z() + cam.cx) / kDepthScale;
    p.y = (cam.fy * pc.y() / pc.z() + cam.cy) / kDepthScale;
    p.z = float(pc.z());
    p.ok = std::abs(p.x) < 1e6 && std::abs(p.y) < 1e6;
    return p;
  };
  std::vector<std::vector<float>> depth(views.size());
  {
    std::vector<std::function<void()>> tasks;
    for (std::size_t i = 0; i < views.size(); ++i)
      tasks.emplace_back([&, i] {
        std::vector<float>& z = depth[i];
        z.assign(std::size_t(depth_w) * std::size_t(depth_h), std::numeric_limits<float>::infinity());
        const auto column = [&](int u, std::vector<Pixel>& out) {
          out.assign(std::size_t(nh), Pixel{});
          for (int v = 0; v < nh; ++v)
            if (grid.valid(u, v))
              out[std::size_t(v)] = project(facing[i].to_camera(point(u, v, grid.radius(u, v))));
        };
        std::vector<Pixel> here, next;
        for (int u = 0; u < na; ++u) {
          double da = std::abs(facing[i].azimuth - grid.angle_at(u));
          // What can hide a cell from a view within its tent (up to azimuth_step off) lies nearer the
          // view's azimuth than the cell, or a little beyond it.
          if (std::min(da, 2 * std::numbers::pi - da) > azimuth_step + 0.5) continue;
          column(u, here);
          column(grid.wrap_u(u + 1), next);
          for (int v = 0; v + 1 < nh; ++v) {
            const std::array<const Pixel*, 4> corner = {&here[std::size_t(v)], &here[std::size_t(v) + 1],
                                                        &next[std::size_t(v)], &next[std::size_t(v) + 1]};
            if (!std::all_of(corner.begin(), corner.end(), [](const Pixel* c) { return c->ok; })) continue;
            double x0 = corner[0]->x, x1 = x0, y0 = corner[0]->y, y1 = y0;
            float nearest = corner[0]->z;
            for (const Pixel* c : corner) {
              x0 = std::min(x0, c->x), x1 = std::max(x1, c->x), y0 = std::min(y0, c->y),
              y1 = std::max(y1, c->y);
              nearest = std::min(nearest, c->z);
            }
            if (x1 - x0 > kLargestQuadPx || y1 - y0 > kLargestQuadPx) continue;
            const int px0 = std::max(0, int(std::floor(x0))),
                      px1 = std::min(depth_w - 1, int(std::floor(x1)));
            const int py0 = std::max(0, int(std::floor(y0))),
                      py1 = std::min(depth_h - 1, int(std::floor(y1)));
            for (int yy = py0; yy <= py1; ++yy)
              for (int xx = px0; xx <= px1; ++xx) {
                float& at = z[std::size_t(yy) * std::size_t(depth_w) + std::size_t(xx)];
                at = std::min(at, nearest);
              }
          }
        }
      });
    run_tasks(tasks, 2);
  }
  const auto seen_by = [&](std::size_t i, const Eigen::Vector3d& pc) {
    const Pixel p = project(pc);
    if (!p.ok || p.x < 0 || p.y < 0 || p.x >= depth_w || p.y >= depth_h) return false;
    return p.z <= depth[i][std::size_t(p.y) * std::size_t(depth_w) + std::size_t(p.x)] + kHiddenMm;
  };

  // Per column, the views whose azimuth tent reaches it (two a pass between views, one at a view) and
  // every view's angle from it: a cell weighs a handful of views, not every one.
  struct Candidate {
    std::size_t view;
    double weight;
  };
  const auto columns = std::size_t(na);
  std::vector<std::vector<Candidate>> by_column(columns);
  std::vector<double> apart(std::size_t(na) * views.size());
  for (int u = 0; u < na; ++u)
    for (std::size_t i = 0; i < views.size(); ++i) {
      double da = std::abs(facing[i].azimuth - grid.angle_at(u));
      da = std::min(da, 2 * std::numbers::pi - da);
      apart[std::size_t(u) * views.size() + i] = da;
      if (const double w = 1 - da / azimuth_step; w > 0) by_column[std::size_t(u)].push_back({i, w});
    }

  const cv::Matx33d k = camera_matrix(g.camera);
  const cv::Vec<double, 5> d = distortion(g.camera);
  constexpr double kFeather = 24;  // half-resolution pixels: about 8 mm on the figure
  // Rows are independent: each of the cores takes every other row (the result is the same either way).
  const auto rows = [&](int first_row, int row_step) {
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    struct Use {
      int u;
      std::size_t view;
      double weight;
    };
    std::vector<Use> uses;
    std::vector<std::array<double, 4>> sum(columns);  // R, G, B and the weight, per column
    std::vector<double> height_weight(views.size());
    for (int v = first_row; v < nh; v += row_step) {
      double fallback = nan;
      for (int u = 0; u < na && !std::isfinite(fallback); ++u)
        if (grid.valid(u, v)) fallback = grid.radius(u, v);
      if (!std::isfinite(fallback)) continue;
      const double z = std::clamp(grid.height_at(v), heights.front(), heights.back());
      for (std::size_t i = 0; i < views.size(); ++i)
        height_weight[i] =
            std::isfinite(height_step) ? 1 - std::abs(facing[i].height - z) / height_step : 1.0;
      object.clear();
      uses.clear();
      for (int u = 0; u < na; ++u) {
        if (grid.valid(u, v)) fallback = grid.radius(u, v);
        const Eigen::Vector3d p = point(u, v, fallback);
        const Eigen::Vector3d n = point.normal(u, v, fallback);
        const std::size_t first = uses.size();
        for (const Candidate& c : by_column[std::size_t(u)]) {
          if (height_weight[c.view] <= 0) continue;
          const double square = n.dot((facing[c.view].centre - p).normalized());
          if (square <= 0.05) continue;
          if (!seen_by(c.view, facing[c.view].to_camera(p))) continue;
          uses.push_back({u, c.view, c.weight * height_weight[c.view] * square});
        }
        // A cell no view faces squarely (its surface turned away from every camera position) takes the
        // view nearest its azimuth, as a texture with holes would be worse to draw on.
        if (uses.size() == first) {
          std::size_t nearest = 0;
          double nearest_cost = std::numeric_limits<double>::infinity();
          for (std::size_t i = 0; i < views.size(); ++i)
            if (const double cost =
                    apart[std::size_t(u) * views.size() + i] + 0.002 * std::abs(facing[i].height - z);
                cost < nearest_cost)
              nearest_cost = cost, nearest = i;
          uses.push_back({u, nearest, 1.0});
        }
        for (std::size_t j = first; j < uses.size(); ++j) {
          const Eigen::Vector3d pc = facing[uses[j].view].to_camera(p);
          object.emplace_back(pc.x(), pc.y(), pc.z());
        }
      }
      if (object.empty()) continue;
      cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d, image);
      for (auto& s : sum) s = {0, 0, 0, 0};
      for (std::size_t i = 0; i < image.size(); ++i) {
        if (!(object[i].z > 0)) continue;
        const TextureView& view = views[uses[i].view];
        // Full-resolution pixel centres to the half-resolution view's.
        const double x = (image[i].x - 0.5) / 2, y = (image[i].y - 0.5) / 2;
        const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
        if (x0 < 0 || y0 < 0 || x0 + 1 >= view.width || y0 + 1 >= view.height) continue;
        const double tx = x - x0, ty = y - y0;
        const auto channels = std::size_t(view.channels);
        auto& s = sum[std::size_t(uses[i].u)];
        // Feathered towards the frame's edges: where one view's frame ends, its share fades out over
        // kFeather pixels instead of dropping at once (a seam across the grid where the other pass's frame
        // ends, as its light differs).
        const double edge = std::min({x, y, view.width - 1 - x, view.height - 1 - y});
        const double weight = uses[i].weight * std::clamp(edge / kFeather, 0.02, 1.0);
        for (std::size_t c = 0; c < 3; ++c) {
          const std::size_t ch = std::min(c, channels - 1);
          const auto at = [&](int xx, int yy) {
            return double(view.pixels[(std::size_t(yy) * view.width + xx) * channels + ch]);
          };
          s[c] += weight * ((1 - ty) * ((1 - tx) * at(x0, y0) + tx * at(x0 + 1, y0)) +
                            ty * ((1 - tx) * at(x0, y0 + 1) + tx * at(x0 + 1, y0 + 1)));
        }
        s[3] += weight;
      }
      for (int u = 0; u < na; ++u) {
        const auto& s = sum[std::size_t(u)];
        if (!(s[3] > 0)) continue;
        const auto level = [&](int c) {
          return std::uint8_t(std::clamp(std::lround(s[std::size_t(c)] / s[3]), 0L, 255L));
        };
        grid.set_texture(u, v, {level(0), level(1), level(2)});
      }
    }
  };
  run_tasks({[&] { rows(0, 2); }, [&] { rows(1, 2); }}, 2);
}

}  // namespace

ViewBand view_band(const ScannerGeometry& g, double max_radius_mm) {
  const CameraIntrinsics& c = g.camera;
  std::vector<cv::Point2d> pixels;
  for (int y = 0; y < c.height; y += 4)
    for (int x = 0; x < c.width; x += 4) pixels.emplace_back(x, y);
  std::vector<cv::Point2d> normalised;
  cv::undistortPoints(pixels, normalised, camera_matrix(c), distortion(c));
  const Frames f(g);
  // Per radius (5 mm bins), the lowest and highest height seen; the band is what every radius sees.
  const int bins = std::max(1, int((max_radius_mm - 20) / 5));
  std::vector<double> low(std::size_t(bins), std::numeric_limits<double>::infinity());
  std::vector<double> high(std::size_t(bins), -std::numeric_limits<double>::infinity());
  for (const cv::Point2d& n : normalised) {
    const Eigen::Vector3d ray(n.x, n.y, 1);
    const double along = g.laser_normal.dot(ray);
    if (std::abs(along) < 1e-6) continue;
    const double t = g.laser_offset_mm / along;
    if (!(t > 0)) continue;
    const Eigen::Vector3d q = t * ray - g.axis_point;
    const double z = q.dot(f.up);
    const double r = (q - z * f.up).norm();
    if (r < 20 || r > max_radius_mm || q.dot(f.e1) < 0) continue;  // the half plane the camera faces
    const auto bin = std::min(bins - 1, int((r - 20) / 5));
    low[std::size_t(bin)] = std::min(low[std::size_t(bin)], z);
    high[std::size_t(bin)] = std::max(high[std::size_t(bin)], z);
  }
  ViewBand band{-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (std::size_t b = 0; b < low.size(); ++b)
    if (low[b] <= high[b])
      band.low_mm = std::max(band.low_mm, low[b]), band.high_mm = std::min(band.high_mm, high[b]);
  // No radius seen at all (the sheet behind the camera, or beyond the working volume) leaves the band
  // unbounded: as unusable as an empty one.
  if (!std::isfinite(band.low_mm) || !std::isfinite(band.high_mm) || !(band.high_mm > band.low_mm))
    throw ArgumentError("the calibrated camera does not see the laser sheet in the working volume");
  const double margin = 0.02 * (band.high_mm - band.low_mm);
  band.low_mm += margin;
  band.high_mm -= margin;
  return band;
}

ScanPlan plan_passes(ScanPlan plan, const ScannerGeometry& geometry, double travel_mm) {
  if (plan.n_angle < 3 || plan.n_height < 2 || !(plan.height_step_mm > 0))
    throw ArgumentError("the scan's grid needs at least 3 columns, 2 rows and a positive row step");
  const ViewBand band = view_band(geometry);
  const double span = band.high_mm - band.low_mm;
  // The band is what every radius of the working volume sees, so a few millimetres of overlap suffice.
  const double overlap = std::min(5.0, 0.25 * span);
  const double first = std::max(0.0, plan.height_origin_mm - band.low_mm);
  const double last = plan.top_mm() - band.high_mm;
  if (last > travel_mm)
    throw ArgumentError(fmt::format(
        "the grid's top row at {:.1f} mm is above what the camera sees with the carriage at the top of its "
        "travel ({:.1f} mm): lower the grid's rows",
        plan.top_mm(), travel_mm + band.high_mm));
  plan.carriage_mm.clear();
  if (last <= first) {
    plan.carriage_mm.push_back(std::clamp((first + last) / 2, 0.0, travel_mm));
    return plan;
  }
  const int passes = 1 + int(std::ceil((last - first) / (span - overlap)));
  for (int i = 0; i < passes; ++i) plan.carriage_mm.push_back(first + (last - first) * i / (passes - 1));
  return plan;
}

TextureView texture_view(std::span<const std::uint8_t> frame, int width, int height, int channels) {
  if (channels != 1 && channels != 3)
    throw ArgumentError(fmt::format("a texture view has 1 or 3 channels, not {}", channels));
  if (width < 0 || height < 0 || frame.size() != std::size_t(width) * std::size_t(height) * channels)
    throw ArgumentError(fmt::format(
        "a {} x {} frame of {} channel(s) has {} bytes, not {}", width, height, channels, frame.size(),
        std::size_t(std::max(width, 0)) * std::size_t(std::max(height, 0)) * std::size_t(channels)));
  TextureView v;
  v.width = width / 2;
  v.height = height / 2;
  v.channels = channels;
  const auto n = std::size_t(channels), row = std::size_t(width) * n;
  v.pixels.resize(std::size_t(v.width) * v.height * n);
  for (int y = 0; y < v.height; ++y)
    for (int x = 0; x < v.width; ++x)
      for (std::size_t c = 0; c < n; ++c) {
        const std::size_t i = std::size_t(2 * y) * row + std::size_t(2 * x) * n + c;
        v.pixels[(std::size_t(y) * v.width + x) * n + c] =
            std::uint8_t((frame[i] + frame[i + n] + frame[i + row] + frame[i + row + n] + 2) / 4);
      }
  return v;
}

ScanGrid build_scan_grid(const ScanPlan& plan, const ScannerGeometry& g,
                         std::span<const CapturedProfile> profiles, std::span<const TextureView> views,
                         const GridOptions& options, GridReport* report) {
  GridMetadata meta;
  meta.height_origin_mm = plan.height_origin_mm;
  meta.height_step_mm = plan.height_step_mm;
  ScanGrid grid(plan.n_angle, plan.n_height, meta);
  const int na = plan.n_angle, nh = plan.n_height;
  const auto passes = int(plan.carriage_mm.size());
  GridReport rep;
  rep.profiles = profiles.size();
  rep.filled.assign(std::size_t(na) * nh, 0);

  // 1. Each profile's crossing of each grid row: along the profile (image rows, finer than the grid's),
  // between neighbouring points on one surface; where it crosses a row twice, the outer surface.
  std::vector<RowSample> samples(std::size_t(std::max(passes, 1)) * nh * na);
  const auto sample_at = [&](int pass, int v, int k) -> RowSample& {
    return samples[(std::size_t(pass) * nh + v) * na + k];
  };
  for (const CapturedProfile& p : profiles) {
    if (p.pass < 0 || p.pass >= passes || p.index < 0 || p.index >= na) continue;
    rep.points += p.points.size();
    for (std::size_t i = 0; i + 1 < p.points.size(); ++i) {
      const ProfilePoint& a = p.points[i];
      const ProfilePoint& b = p.points[i + 1];
      if ((a.point - b.point).norm() > options.max_gap_mm) continue;
      const double lo = std::min(a.z_mm, b.z_mm), hi = std::max(a.z_mm, b.z_mm);
      const int v0 = std::max(0, int(std::ceil(grid.v_at(lo))));
      const int v1 = std::min(nh - 1, int(std::floor(grid.v_at(hi))));
      for (int v = v0; v <= v1; ++v) {
        const double z = grid.height_at(v);
        const double t = hi > lo ? (z - a.z_mm) / (b.z_mm - a.z_mm) : 0.0;
        const Eigen::Vector3d q = a.point + t * (b.point - a.point);
        const double r = std::hypot(q.x(), q.y());
        RowSample& s = sample_at(p.pass, v, p.index);
        if (!(s.r >= r)) s = {wrap_angle(std::atan2(q.y(), q.x())), r, p.index};
      }
    }
  }

  // 2. Along each row, between the crossings of neighbouring profiles, to the grid's columns. Of the
  // passes that saw a cell, the one that saw it nearest the middle of its view.
  const ViewBand band = view_band(g);
  const double step = 2 * std::numbers::pi / na;
  std::vector<double> best(std::size_t(na) * nh, std::numeric_limits<double>::infinity());
  std::vector<RowSample> row;
  for (int pass = 0; pass < passes; ++pass) {
    const double middle = plan.carriage_mm[std::size_t(pass)] + (band.low_mm + band.high_mm) / 2;
    for (int v = 0; v < nh; ++v) {
      row.clear();
      for (int k = 0; k < na; ++k)
        if (const RowSample& s = sample_at(pass, v, k); s.profile >= 0) row.push_back(s);
      if (row.size() < 2) continue;
      std::sort(row.begin(), row.end(),
                [](const RowSample& a, const RowSample& b) { return a.angle < b.angle; });
      const double preference = std::abs(grid.height_at(v) - middle);
      for (std::size_t i = 0; i < row.size(); ++i) {
        const RowSample& a = row[i];
        const RowSample& b = row[(i + 1) % row.size()];
        const int apart = ((b.profile - a.profile) % na + na) % na;
        if (apart != 1 && apart != na - 1) continue;  // a profile between them saw nothing here
        double span = b.angle - a.angle;
        if (span < 0) span += 2 * std::numbers::pi;
        if (span > 3 * step) continue;
        // Neighbouring columns are a column's width apart whatever the surface does; a jump in radius
        // between them is an edge (an occlusion's or the figure's), not a surface to interpolate across.
        if (std::abs(a.r - b.r) > options.max_gap_mm) continue;
        for (int u = int(std::ceil(a.angle / step)); u * step <= a.angle + span; ++u) {
          const double t = span > 0 ? (u * step - a.angle) / span : 0.0;
          const int cu = grid.wrap_u(u);
          const std::size_t cell = grid.index(cu, v);
          if (preference >= best[cell]) continue;
          best[cell] = preference;
          grid.set_radius(cu, v, float(a.r + t * (b.r - a.r)));
        }
      }
    }
  }

  // 3. Small voids inside the surface, from their neighbours; the others reported.
  std::vector<int> component(std::size_t(na) * nh, -1);
  std::vector<std::pair<int, int>> stack, cells;
  for (int v0 = 0; v0 < nh; ++v0)
    for (int u0 = 0; u0 < na; ++u0) {
      if (grid.valid(u0, v0) || component[grid.index(u0, v0)] >= 0) continue;
      cells.clear();
      stack.assign(1, {u0, v0});
      component[grid.index(u0, v0)] = 1;
      bool edge = false;
      while (!stack.empty()) {
        const auto [u, v] = stack.back();
        stack.pop_back();
        cells.emplace_back(u, v);
        edge = edge || v == 0 || v == nh - 1;
        for (const auto& [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
          const int nu = grid.wrap_u(u + du), nv = v + dv;
          if (nv < 0 || nv >= nh || grid.valid(nu, nv) || component[grid.index(nu, nv)] >= 0) continue;
          component[grid.index(nu, nv)] = 1;
          stack.emplace_back(nu, nv);
        }
      }
      bool filled = false;
      if (!edge) {
        // Filled from the outside in: each round takes the cells with a valid neighbour. A void is kept
        // filled when it is small, or narrow (every cell within fill_depth_cells of the surface: the
        // laser's shadow along a flank, the camera's along an edge); a wide one is put back.
        const std::vector<std::pair<int, int>> all = cells;
        int rounds = 0;
        while (!cells.empty()) {
          std::vector<std::pair<std::pair<int, int>, float>> ready;
          std::vector<std::pair<int, int>> rest;
          for (const auto& [u, v] : cells) {
            double sum = 0;
            int n = 0;
            for (const auto& [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
              const int nu = grid.wrap_u(u + du), nv = v + dv;
              if (nv >= 0 && nv < nh && grid.valid(nu, nv)) sum += grid.radius(nu, nv), ++n;
            }
            if (n > 0)
              ready.push_back({{u, v}, float(sum / n)});
            else
              rest.emplace_back(u, v);
          }
          if (ready.empty()) break;
          ++rounds;
          for (const auto& [c, r] : ready) grid.set_radius(c.first, c.second, r);
          cells = std::move(rest);
        }
        filled = cells.empty() &&
                 (int(all.size()) <= options.fill_limit_cells || rounds <= options.fill_depth_cells);
        if (filled) {
          rep.filled_cells += all.size();
          for (const auto& [u, v] : all) rep.filled[grid.index(u, v)] = 1;
        } else {
          for (const auto& [u, v] : all) grid.set_void(u, v);
        }
        cells = all;
      }
      if (!filled) {
        ++rep.large_voids;
        if (cells.size() > rep.largest_void) {
          rep.largest_void = cells.size();
        }
        if (cells.size() > std::size_t(options.fill_limit_cells) * 8 && rep.notes.size() < 12) {
          int vmin = nh, vmax = -1;
          for (const auto& c : cells) vmin = std::min(vmin, c.second), vmax = std::max(vmax, c.second);
          rep.notes.push_back(fmt::format("a void of {} cells between {:.1f} and {:.1f} mm high",
                                          cells.size(), grid.height_at(vmin), grid.height_at(vmax)));
        }
      }
    }

  // 4. The texture, blended from the laser-off views that face each cell: a tent in azimuth between the
  // neighbouring views of a pass and a tent in height between neighbouring passes, so that the weights of
  // evenly spaced views sum to one and a cell's colour moves smoothly from one view to the next (one view
  // per cell leaves a seam wherever the room's light or the shading differs between two views). Each
  // weight is also scaled by how squarely the view faces the surface there, which keeps grazing views out.
  // A void cell takes the radius of its row's nearest valid cell, so that the picture an operator draws on
  // is whole.
  if (!views.empty()) texture_grid(grid, g, plan, views);
  for (int v = 0; v < nh; ++v)
    for (int u = 0; u < na; ++u) grid.valid(u, v) ? ++rep.valid_cells : ++rep.void_cells;
  if (report) *report = std::move(rep);
  return grid;
}

}  // namespace scanmesh::acquisition

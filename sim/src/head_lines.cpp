// The head's default animation lines: feature curves laid out from the head model's own features, placed on
// its outermost surface and mapped to grid index space by their (theta, z).
#include "scanmesh/sim/head_lines.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "head_model.hpp"
#include "scanmesh/grid/error.hpp"

namespace scanmesh::sim {
namespace {

using detail::HeadModel;
constexpr double kPi = std::numbers::pi;

class LineBuilder {
 public:
  LineBuilder(const HeadModel& model, const GridMetadata& meta, int n_angle, int n_height)
      : model_(model), meta_(meta), n_angle_(n_angle), n_height_(n_height) {
    step_ = meta.angle_step_rad == 0.0 ? 2.0 * kPi / n_angle : meta.angle_step_rad;
  }

  // Face-frame (y, z) placed on the surface seen from the front.
  Vec2 on_face(double y, double z) const {
    const double a = model_.front_depth(y, z);
    if (!std::isfinite(a))
      throw ArgumentError(fmt::format("head lines: no surface in front of y={} z={}", y, z));
    return index_of(std::atan2(y, -a), z);
  }
  Vec2 index_of(double theta, double z) const {
    const double turn = 2.0 * kPi;
    double rel = std::fmod(theta - meta_.angle_origin_rad, turn);
    if (rel < 0) rel += turn;
    return {rel / step_, (z - meta_.height_origin_mm) / meta_.height_step_mm};
  }

  // Unwraps u so consecutive points never jump across the seam, checks v, and adds the line.
  void add(LineSet& set, std::string id, std::string name, bool closed, std::vector<Vec2> points) const {
    for (std::size_t i = 1; i < points.size(); ++i) {
      while (points[i].x() - points[i - 1].x() > 0.5 * n_angle_) points[i].x() -= n_angle_;
      while (points[i].x() - points[i - 1].x() < -0.5 * n_angle_) points[i].x() += n_angle_;
    }
    for (const auto& p : points) {
      if (!(p.y() >= 0.0 && p.y() <= n_height_ - 1.0)) {
        throw ArgumentError(
            fmt::format("head lines: line '{}' reaches height index {:.1f}, outside the grid's 0..{}", id,
                        p.y(), n_height_ - 1));
      }
    }
    AnimationLine line;
    line.id = std::move(id);
    line.name = std::move(name);
    line.closed = closed;
    line.points = std::move(points);
    set.lines.push_back(std::move(line));
  }

 private:
  const HeadModel& model_;
  GridMetadata meta_;
  int n_angle_, n_height_;
  double step_ = 0;
};

}  // namespace

LineSet head_default_lines(const HeadParams& params, const GridMetadata& meta, int n_angle, int n_height) {
  if (n_angle < 3 || n_angle > ScanGrid::kMaxSize || n_height < 2 || n_height > ScanGrid::kMaxSize ||
      !(meta.height_step_mm > 0) || !(meta.angle_step_rad >= 0) || !std::isfinite(meta.angle_origin_rad) ||
      !std::isfinite(meta.height_origin_mm)) {
    throw ArgumentError("head lines: grid size or metadata out of range");
  }
  const HeadModel m(params);
  const LineBuilder b(m, meta, n_angle, n_height);
  LineSet set;
  set.n_angle = n_angle;
  set.n_height = n_height;
  const auto fy = [](const Vec3& p) { return p.y(); };  // world y is the face frame's lateral axis

  // Mouth: an ellipse on the lips, well outside the opening, with points on the midline at top and bottom
  // (where the midline ends) and at the corners.
  constexpr int kLoop = 32;
  const double zm = m.mouth.centre.z();
  const double mouth_w = m.mouth.radii.y() + 0.45 * (m.lips.radii.y() - m.mouth.radii.y());
  const double mouth_h = m.mouth.radii.z() + 0.45 * (m.lips.radii.z() - m.mouth.radii.z());
  {
    std::vector<Vec2> pts;
    for (int i = 0; i < kLoop; ++i) {
      const double phi = 2.0 * kPi * i / kLoop;
      const double y =
          i % (kLoop / 2) == kLoop / 4 ? 0.0 : mouth_w * std::cos(phi);  // exactly on the midline
      pts.push_back(b.on_face(y, zm + mouth_h * std::sin(phi)));
    }
    b.add(set, "mouth", "mouth", true, std::move(pts));
  }
  // Eyes: circles just outside the socket rim. Brows: along the brow ridge, inner end to outer end.
  const char* side_name[2] = {"right", "left"};
  for (int s = 0; s < 2; ++s) {
    const double r = m.socket_radius + 2.0;
    std::vector<Vec2> eye;
    for (int i = 0; i < kLoop; ++i) {
      const double phi = 2.0 * kPi * i / kLoop;
      eye.push_back(
          b.on_face(fy(m.eye_centre[s]) + r * std::cos(phi), m.eye_centre[s].z() + r * std::sin(phi)));
    }
    b.add(set, fmt::format("eye-{}", side_name[s]), fmt::format("{} eye", side_name[s]), true,
          std::move(eye));
    std::vector<Vec2> brow;
    for (int i = 0; i <= 8; ++i) {
      const Vec3 p = m.brow[s].a + (i / 8.0) * (m.brow[s].b - m.brow[s].a);
      brow.push_back(b.on_face(fy(p), p.z()));
    }
    b.add(set, fmt::format("brow-{}", side_name[s]), fmt::format("{} brow", side_name[s]), false,
          std::move(brow));
  }
  // Nasolabial folds: from beside the nose wing, bowing outward, down past the mouth corner.
  for (int s = 0; s < 2; ++s) {
    const double side = fy(m.ala_centre[s]) > 0 ? 1.0 : -1.0;
    const double y0 = std::abs(fy(m.ala_centre[s])) + m.ala_radius + 3.0, z0 = m.ala_centre[s].z() + 2.0;
    const double y1 = mouth_w + 9.0, z1 = zm - mouth_h - 6.0;
    std::vector<Vec2> fold;
    for (int i = 0; i <= 10; ++i) {
      const double t = i / 10.0;
      const double y = y0 + (y1 - y0) * t + 4.0 * std::sin(kPi * t);
      fold.push_back(b.on_face(side * y, z0 + (z1 - z0) * t));
    }
    b.add(set, fmt::format("nasolabial-{}", side_name[s]), fmt::format("{} nasolabial fold", side_name[s]),
          false, std::move(fold));
  }
  // Jaw: from below one ear lobe, along the lower edge of the jaw under the chin, to below the other. At each
  // angle the edge is where the radius, coming up the neck, first covers 60 % of the way to the jaw's radius.
  const double z_neck = m.pedestal_top + 5.0;
  const double z_face = m.z_chin + 0.18 * (m.z_crown - m.z_chin);
  const double theta_ear = std::atan2(fy(m.ear_centre[0]), m.ear_centre[0].x());  // right ear, < pi
  const double z_lobe = m.ear_centre[0].z() - 0.9 * m.ear_radii.z();
  std::size_t jaw_midline_index = 0;
  {
    std::vector<Vec2> jaw;
    jaw.push_back(b.index_of(theta_ear + 0.12, z_lobe));
    constexpr int kJaw = 24;  // even: one point on the midline
    const double t0 = theta_ear + 0.35, t1 = 2.0 * kPi - t0;
    for (int i = 0; i <= kJaw; ++i) {
      const double theta = i == kJaw / 2 ? kPi : t0 + (t1 - t0) * i / kJaw;
      const double r_neck = m.radial_depth(theta, z_neck), r_jaw = m.radial_depth(theta, z_face);
      const double target = r_neck + 0.6 * (r_jaw - r_neck);
      double z = z_neck;
      while (z < z_face && !(m.radial_depth(theta, z) >= target)) z += 0.5;
      double lo = z - 0.5, hi = z;
      for (int it = 0; it < 20; ++it) {
        const double mid = 0.5 * (lo + hi);
        (m.radial_depth(theta, mid) >= target ? hi : lo) = mid;
      }
      jaw.push_back(b.index_of(theta, hi + 1.0));
      if (i == kJaw / 2) jaw_midline_index = jaw.size() - 1;
    }
    jaw.push_back(b.index_of(2.0 * kPi - theta_ear - 0.12, z_lobe));
    b.add(set, "jaw", "jaw line", false, std::move(jaw));
  }
  // Midline (theta = pi): from the forehead over the nose down to the top of the mouth loop; it continues as
  // "midline-chin" from the bottom of the mouth loop to the jaw line, so no line runs across the mouth hole.
  // Its ends are the very points of the mouth loop and the jaw line (as stored, after unwrapping).
  {
    const auto& mouth_loop = set.lines[0].points;
    const auto& jaw_line = set.lines.back().points;
    const Vec2 mouth_top = mouth_loop[kLoop / 4], mouth_bottom = mouth_loop[3 * kLoop / 4];
    const Vec2 jaw_mid = jaw_line[jaw_midline_index];
    Vec2 top = b.on_face(0, m.z_chin + 0.82 * (m.z_crown - m.z_chin));
    top.x() += n_angle * std::round((mouth_top.x() - top.x()) / n_angle);
    std::vector<Vec2> upper, lower;
    constexpr int kMid = 24;
    for (int i = 0; i < kMid; ++i) upper.push_back(top + (mouth_top - top) * (double(i) / kMid));
    upper.push_back(mouth_top);
    for (int i = 0; i < 6; ++i) lower.push_back(mouth_bottom + (jaw_mid - mouth_bottom) * (i / 6.0));
    lower.push_back(jaw_mid);
    b.add(set, "midline", "midline, forehead to mouth", false, std::move(upper));
    b.add(set, "midline-chin", "midline, mouth to jaw", false, std::move(lower));
  }
  // The mouth and the eyes are holes in the animation mesh; each region is labelled by a point inside it.
  const auto hole = [&](const char* label_name, Vec2 label, const AnimationLine& loop) {
    label.x() += n_angle * std::round((loop.points[0].x() - label.x()) / n_angle);
    RegionSettings r;
    r.label = label;
    r.name = label_name;
    r.role = RegionRole::hole;
    set.regions.push_back(r);
  };
  hole("mouth", b.on_face(0, zm), *set.find("mouth"));
  for (int s = 0; s < 2; ++s) {
    const std::string id = fmt::format("eye-{}", side_name[s]);
    hole(id.c_str(), b.on_face(fy(m.eye_centre[s]), m.eye_centre[s].z()), *set.find(id));
  }
  return set;
}

}  // namespace scanmesh::sim

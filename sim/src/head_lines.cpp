// The head's default animation lines: feature curves laid out from the head model's own features, placed on
// its outermost surface and mapped to grid index space by their (theta, z).
//
// Every junction is a point both lines hold exactly: a line that ends on another (a T-junction) or passes
// through it copies that line's vertex. Coordinates are multiples of 1/1024 grid unit, so shifting a point
// by whole turns (n_angle) is exact and a copy shifted to continue a line still matches the original.
#include "scanmesh/sim/head_lines.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>

#include <fmt/format.h>

#include "head_model.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace {

using detail::Capsule;
using detail::HeadModel;
constexpr double kPi = std::numbers::pi;
constexpr double kTurn = 2.0 * kPi;
constexpr double kQuantum = 1.0 / 1024.0;  // grid units

double quantize(double x) { return std::round(x / kQuantum) * kQuantum; }

// Uniform Catmull-Rom spline through face-frame (y, z) control points, `per` samples per piece; every
// control point is itself a sample, at index (its index) * per.
std::vector<Vec2> catmull_rom(const std::vector<Vec2>& c, bool closed, int per) {
  const int n = int(c.size());
  const auto at = [&](int i) {
    if (closed) return c[std::size_t(((i % n) + n) % n)];
    return c[std::size_t(std::clamp(i, 0, n - 1))];
  };
  std::vector<Vec2> out;
  const int pieces = closed ? n : n - 1;
  for (int i = 0; i < pieces; ++i) {
    const Vec2 p0 = at(i - 1), p1 = at(i), p2 = at(i + 1), p3 = at(i + 2);
    out.push_back(p1);
    for (int k = 1; k < per; ++k) {
      const double t = double(k) / per, t2 = t * t, t3 = t2 * t;
      out.push_back(0.5 * ((2.0 * p1) + (p2 - p0) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                           (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3));
    }
  }
  if (!closed) out.push_back(c.back());
  return out;
}

class LineBuilder {
 public:
  LineBuilder(const HeadModel& model, const GridMetadata& meta, int n_angle, int n_height)
      : model_(model), meta_(meta), n_angle_(n_angle), n_height_(n_height) {
    step_ = meta.angle_step_rad == 0.0 ? kTurn / n_angle : meta.angle_step_rad;
  }

  double n_angle() const { return n_angle_; }

  // Angle in [0, 2 pi) of the outermost surface point in front of face-frame (y, z).
  double face_theta(double y, double z) const {
    const double a = model_.front_depth(y, z);
    if (!std::isfinite(a))
      throw ArgumentError(fmt::format("head lines: no surface in front of y={} z={}", y, z));
    const double theta = std::atan2(y == 0.0 ? 0.0 : y, -a);  // no -0: the midline is exactly pi
    return theta < 0.0 ? theta + kTurn : theta;               // in [0, 2 pi)
  }
  // Face-frame (y, z) placed on the surface seen from the front.
  Vec2 on_face(double y, double z) const { return index_of(face_theta(y, z), z); }
  Vec2 on_face(const Vec2& yz) const { return on_face(yz.x(), yz.y()); }
  Vec2 index_of(double theta, double z) const {
    double rel = std::fmod(theta - meta_.angle_origin_rad, kTurn);
    if (rel < 0) rel += kTurn;
    return {quantize(rel / step_), quantize((z - meta_.height_origin_mm) / meta_.height_step_mm)};
  }
  // p shifted by whole turns to lie nearest to u (exact: coordinates are multiples of kQuantum).
  Vec2 near(Vec2 p, double u) const {
    p.x() += n_angle_ * std::round((u - p.x()) / n_angle_);
    return p;
  }
  // Appends p to a line, shifted by whole turns to continue from its last point.
  void append(std::vector<Vec2>& pts, const Vec2& p) const {
    pts.push_back(pts.empty() ? p : near(p, pts.back().x()));
  }
  // Appends the points strictly between a and b on the straight grid line a-b, then b.
  void straight_to(std::vector<Vec2>& pts, const Vec2& b, int pieces) const {
    const Vec2 a = pts.back(), bb = near(b, a.x());
    for (int k = 1; k < pieces; ++k) {
      const Vec2 p = a + (bb - a) * (double(k) / pieces);
      pts.emplace_back(quantize(p.x()), quantize(p.y()));
    }
    pts.push_back(bb);
  }

  // Checks v and adds the line; returns its points as stored.
  const std::vector<Vec2>& add(LineSet& set, std::string id, std::string name, bool closed,
                               std::vector<Vec2> points) const {
    for (std::size_t i = 1; i < points.size(); ++i) points[i] = near(points[i], points[i - 1].x());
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
    return set.lines.back().points;
  }

  // A full turn around the cylinder at height z_of(theta), starting and ending at theta0 (its two ends are
  // the same point on the cylinder, u0 and u0 + n_angle), through the given fixed points (angle, point);
  // regular samples closer than `clear` to a fixed angle are left out.
  std::vector<Vec2> full_turn(double theta0, int samples, const std::function<double(double)>& z_of,
                              std::vector<std::pair<double, Vec2>> fixed, double clear) const {
    const auto rel = [&](double theta) {
      const double r = std::fmod(theta - theta0, kTurn);
      return r < 0 ? r + kTurn : r;
    };
    std::vector<std::pair<double, Vec2>> all;
    all.reserve(fixed.size() + std::size_t(samples));
    for (auto& [theta, p] : fixed) all.emplace_back(rel(theta), p);
    for (int k = 1; k < samples; ++k) {
      const double r = kTurn * k / samples;
      const bool free = std::none_of(fixed.begin(), fixed.end(), [&](const auto& f) {
        const double d = std::abs(rel(f.first) - r);
        return std::min(d, kTurn - d) < clear;
      });
      if (free) all.emplace_back(r, index_of(theta0 + r, z_of(theta0 + r)));
    }
    std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<Vec2> pts{index_of(theta0, z_of(theta0))};
    for (const auto& [r, p] : all) append(pts, p);
    pts.push_back(pts.front() + Vec2(n_angle_, 0.0));
    return pts;
  }

 private:
  const HeadModel& model_;
  GridMetadata meta_;
  int n_angle_, n_height_;
  double step_ = 0;
};

// Height of the lower edge of the jaw at angle theta: coming up the neck, where the radius first covers
// 60 % of the way from the neck's radius to the jaw's.
double jaw_edge_z(const HeadModel& m, double theta, double z_neck, double z_face) {
  const double r_neck = m.radial_depth(theta, z_neck), r_jaw = m.radial_depth(theta, z_face);
  const double target = r_neck + 0.6 * (r_jaw - r_neck);
  double z = z_neck;
  while (z < z_face && !(m.radial_depth(theta, z) >= target)) z += 0.5;
  double lo = z - 0.5, hi = z;
  for (int it = 0; it < 20; ++it) {
    const double mid = 0.5 * (lo + hi);
    (m.radial_depth(theta, mid) >= target ? hi : lo) = mid;
  }
  return hi;
}

RegionSettings label(Vec2 at, std::string name, std::optional<double> edge_mm = {},
                     std::optional<double> error_mm = {}, RegionRole role = RegionRole::mesh) {
  RegionSettings r;
  r.label = std::move(at);
  r.name = std::move(name);
  r.target_edge_mm = edge_mm;
  r.max_error_mm = error_mm;
  if (role != RegionRole::mesh) r.role = role;
  return r;
}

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
  const char* side_name[2] = {"right", "left"};
  const double side_y[2] = {1.0, -1.0};  // the character's right is +y (theta < pi)
  constexpr int kLoop = 32;

  // Mouth: an ellipse on the lips, well outside the opening, with points on the midline at top and bottom
  // (where the midline pieces end) and at the corners (where the cheek lines start).
  const double zm = m.mouth.centre.z();
  const double mouth_w = m.mouth.radii.y() + 0.45 * (m.lips.radii.y() - m.mouth.radii.y());
  const double mouth_h = m.mouth.radii.z() + 0.45 * (m.lips.radii.z() - m.mouth.radii.z());
  Vec2 mouth_top, mouth_bottom, mouth_corner[2];
  {
    std::vector<Vec2> pts;
    for (int i = 0; i < kLoop; ++i) {
      const double phi = 2.0 * kPi * i / kLoop;
      const double y =
          i % (kLoop / 2) == kLoop / 4 ? 0.0 : mouth_w * std::cos(phi);  // exactly on the midline
      pts.push_back(b.on_face(y, zm + mouth_h * std::sin(phi)));
    }
    const auto& p = b.add(set, "mouth", "mouth", true, std::move(pts));
    mouth_corner[0] = p[0];
    mouth_top = p[kLoop / 4];
    mouth_corner[1] = p[kLoop / 2];
    mouth_bottom = p[3 * kLoop / 4];
  }
  // Eyes: circles just outside the socket rim.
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
  }
  // Nose: a loop at the foot of the nose, narrow over the bridge below the eyes, around the wings and under
  // the tip. Its top and bottom are on the midline; a point beside each wing starts the nasolabial fold.
  const double zt = m.nose_tip_centre.z(), rt = m.nose_tip_radius;
  const double ya = std::abs(fy(m.ala_centre[0])), za = m.ala_centre[0].z(), ra = m.ala_radius;
  const Vec2 wing_junction(ya + ra + 3.2, za - 0.1 * ra);
  Vec2 nose_top, nose_bottom, nose_wing[2];
  {
    const std::vector<Vec2> half = {{0.8 * rt, zt + 0.93 * rt},     {rt + 4.0, zt + 0.27 * rt},
                                    {ya + ra + 2.0, za + 0.5 * ra}, wing_junction,
                                    {ya + 0.95 * ra, za - ra},      {ya - 0.1 * ra, za - ra - 2.6}};
    std::vector<Vec2> ctrl{{0.0, zt + rt + 3.0}};
    for (const auto& p : half) ctrl.push_back(p);  // right side, going down
    ctrl.emplace_back(0.0, za - ra - 1.8);
    for (auto it = half.rbegin(); it != half.rend(); ++it) ctrl.emplace_back(-it->x(), it->y());
    constexpr int kPer = 3;
    std::vector<Vec2> pts;
    for (const auto& yz : catmull_rom(ctrl, true, kPer)) pts.push_back(b.on_face(yz));
    const auto& p = b.add(set, "nose", "nose", true, std::move(pts));
    nose_top = p[0];
    nose_wing[0] = p[4 * kPer];
    nose_bottom = p[7 * kPer];
    nose_wing[1] = p[10 * kPer];
  }
  // Ears: ellipses in (theta, z) just outside each ear's outline. Points are numbered from the front
  // (towards the face) over the top: 4 front-top (the brow line ends), 8 top (the crown line passes),
  // 20 back-bottom (the neck-side line starts), 24 bottom (the jaw line starts), 28 front-bottom (the
  // cheek line ends).
  double ear_theta[2];
  Vec2 ear_at[2][kLoop];
  for (int s = 0; s < 2; ++s) {
    const Vec3& c = m.ear_centre[s];
    ear_theta[s] = std::atan2(c.y(), c.x());
    if (ear_theta[s] < 0) ear_theta[s] += kTurn;
    const double front = s == 0 ? 1.0 : -1.0;  // the direction of increasing angle towards the face
    const double w_theta = (m.ear_radii.x() + 5.0) / std::hypot(c.x(), c.y());
    const double w_z = m.ear_radii.z() + 5.0;
    std::vector<Vec2> pts;
    for (int i = 0; i < kLoop; ++i) {
      const double phi = 2.0 * kPi * i / kLoop;
      const double sin_phi = i % (kLoop / 2) == 0 ? 0.0 : std::sin(phi);
      const double cos_phi = i % (kLoop / 2) == kLoop / 4 ? 0.0 : std::cos(phi);
      pts.push_back(b.index_of(ear_theta[s] + front * w_theta * cos_phi, c.z() + w_z * sin_phi));
    }
    const auto& p = b.add(set, fmt::format("ear-{}", side_name[s]), fmt::format("{} ear", side_name[s]), true,
                          std::move(pts));
    std::copy(p.begin(), p.end(), ear_at[s]);
  }
  // Neck: a full turn round the neck above the pedestal, with a point behind each ear where the neck-side
  // line ends.
  const double z_neck = m.pedestal_top + 9.0;
  double neck_side_theta[2];
  Vec2 neck_side_end[2];
  {
    std::vector<std::pair<double, Vec2>> fixed;
    for (int s = 0; s < 2; ++s) {
      neck_side_theta[s] = ear_theta[s] - (s == 0 ? 1.0 : -1.0) * 0.45;
      neck_side_end[s] = b.index_of(neck_side_theta[s], z_neck);
      fixed.emplace_back(neck_side_theta[s], neck_side_end[s]);
    }
    b.add(set, "neck", "neck, a full turn above the pedestal", false,
          b.full_turn(
              0.0, 96, [&](double) { return z_neck; }, fixed, 0.5 * kTurn / 96));
  }
  // Crown: a full turn from the hairline over the forehead down to the top of each ear (through the ear
  // loop's top point, reached in a V so the two lines part at a clear angle) and round the back of the head
  // a little above ear height.
  const double z_ear_top = ear_at[0][kLoop / 4].y() * meta.height_step_mm + meta.height_origin_mm;
  const double z_band = z_ear_top + 9.0;
  const double z_hairline = m.z_chin + 0.86 * (m.z_crown - m.z_chin);
  const double z_crown_back = z_band + 6.0;
  {
    const double front_arc = kPi - ear_theta[0];  // angular distance from the face to either ear
    const auto z_of = [&](double theta) {
      double d = std::fmod(std::abs(theta - kPi), kTurn);
      d = std::min(d, kTurn - d);  // 0 at the face, pi at the back
      if (d <= front_arc) return z_band + (z_hairline - z_band) * std::cos(0.5 * kPi * d / front_arc);
      return z_band + (z_crown_back - z_band) * std::cos(0.5 * kPi * (kPi - d) / (kPi - front_arc));
    };
    constexpr double kV = 0.12;  // rad either side of the ear top
    std::vector<std::pair<double, Vec2>> fixed;
    for (int s = 0; s < 2; ++s) {
      fixed.emplace_back(ear_theta[s], ear_at[s][kLoop / 4]);
      fixed.emplace_back(ear_theta[s] - kV, b.index_of(ear_theta[s] - kV, z_band));
      fixed.emplace_back(ear_theta[s] + kV, b.index_of(ear_theta[s] + kV, z_band));
    }
    b.add(set, "crown", "crown, a full turn from the hairline over the ears", false,
          b.full_turn(0.0, 96, z_of, fixed, kV + 0.04));
  }
  // Nasolabial folds (face frame, the right side): from beside the nose wing, bowing outward, past the
  // mouth corner (where the cheek line crosses) and the chin line's end, down to the jaw line.
  const double z_chin_line = m.lips.centre.z() - m.lips.radii.z() - 7.0;  // the fold under the lower lip
  const std::vector<Vec2> fold = {wing_junction,
                                  {ya + ra + 6.5, za - 10.0},
                                  {mouth_w + 11.0, zm},
                                  {mouth_w + 10.5, 0.5 * (zm + z_chin_line + 2.0)},
                                  {mouth_w + 9.2, z_chin_line + 2.0},
                                  {mouth_w + 7.0, z_chin_line - 10.0},
                                  {mouth_w + 6.0, m.z_chin + 16.0}};
  constexpr int kFoldPer = 3;
  constexpr std::size_t kFoldCheek = 2 * kFoldPer, kFoldChin = 4 * kFoldPer;
  double fold_end_theta[2];
  for (int s = 0; s < 2; ++s) fold_end_theta[s] = b.face_theta(side_y[s] * fold.back().x(), fold.back().y());
  // Jaw: from the bottom of one ear, down the back of the jaw and along its lower edge under the chin, to
  // the bottom of the other, with points where the nasolabial folds end.
  const double z_jaw_probe = m.pedestal_top + 5.0;
  const double z_face = m.z_chin + 0.18 * (m.z_crown - m.z_chin);
  Vec2 jaw_at_fold[2];
  double z_jaw_front = 0;
  {
    std::vector<Vec2> jaw{ear_at[0][3 * kLoop / 4]};
    const double t0 = ear_theta[0] + 0.35, t1 = ear_theta[1] - 0.35;
    std::vector<double> thetas;
    constexpr int kSide = 8, kFront = 6;  // pieces from the ramus to a fold, and from a fold to the midline
    thetas.reserve(2 * (kSide + kFront) + 1);
    for (int i = 0; i < kSide; ++i) thetas.push_back(t0 + (fold_end_theta[0] - t0) * i / kSide);
    for (int i = 0; i < kFront; ++i)
      thetas.push_back(fold_end_theta[0] + (kPi - fold_end_theta[0]) * i / kFront);
    thetas.push_back(kPi);  // the middle point, lowest under the chin
    for (int i = kFront - 1; i >= 0; --i)
      thetas.push_back(fold_end_theta[1] + (kPi - fold_end_theta[1]) * i / kFront);
    for (int i = 1; i <= kSide; ++i)
      thetas.push_back(fold_end_theta[1] + (t1 - fold_end_theta[1]) * i / kSide);
    for (double theta : thetas) {
      const double z = jaw_edge_z(m, theta, z_jaw_probe, z_face) + 1.0;
      b.append(jaw, b.index_of(theta, z));
      if (theta == kPi) z_jaw_front = z;
    }
    b.append(jaw, ear_at[1][3 * kLoop / 4]);
    const auto& p = b.add(set, "jaw", "jaw line", false, std::move(jaw));
    jaw_at_fold[0] = p[1 + kSide];
    jaw_at_fold[1] = p[p.size() - 2 - kSide];
  }
  Vec2 fold_cheek[2], fold_chin[2];
  for (int s = 0; s < 2; ++s) {
    std::vector<Vec2> ctrl;
    ctrl.reserve(fold.size());
    for (const auto& p : fold) ctrl.emplace_back(side_y[s] * p.x(), p.y());
    const auto samples = catmull_rom(ctrl, false, kFoldPer);
    std::vector<Vec2> pts{nose_wing[s]};
    for (std::size_t i = 1; i < samples.size(); ++i) b.append(pts, b.on_face(samples[i]));
    b.append(pts, jaw_at_fold[s]);
    const auto& p = b.add(set, fmt::format("nasolabial-{}", side_name[s]),
                          fmt::format("{} nasolabial fold", side_name[s]), false, std::move(pts));
    fold_cheek[s] = p[kFoldCheek];
    fold_chin[s] = p[kFoldChin];
  }
  // Cheek lines: from the mouth corner out through the nasolabial fold and back, sagging a little under the
  // cheek, to the front-bottom of the ear.
  for (int s = 0; s < 2; ++s) {
    std::vector<Vec2> pts{mouth_corner[s]};
    b.append(pts, b.on_face(side_y[s] * 0.5 * (mouth_w + fold[2].x()), zm));
    b.append(pts, fold_cheek[s]);
    const Vec2 k = pts.back(), e = b.near(ear_at[s][7 * kLoop / 8], k.x());
    const Vec2 c = 0.5 * (k + e) - Vec2(0.0, 4.0 / meta.height_step_mm);
    constexpr int kPieces = 8;
    for (int i = 1; i < kPieces; ++i) {
      const double t = double(i) / kPieces;
      const Vec2 q = (1 - t) * (1 - t) * k + 2 * t * (1 - t) * c + t * t * e;
      pts.emplace_back(quantize(q.x()), quantize(q.y()));
    }
    pts.push_back(e);
    b.add(set, fmt::format("cheek-{}", side_name[s]), fmt::format("{} cheek line", side_name[s]), false,
          std::move(pts));
  }
  // Chin line: under the lower lip from one nasolabial fold to the other, lowest on the midline.
  Vec2 chin_mid;
  {
    const double y_end = fold[4].x();
    std::vector<Vec2> pts{fold_chin[0]};
    constexpr int kPieces = 12;  // even: one point on the midline
    for (int i = 1; i < kPieces; ++i) {
      const double y = y_end * (1.0 - 2.0 * i / kPieces);
      b.append(pts, b.on_face(y, z_chin_line + 2.0 * (y / y_end) * (y / y_end)));
    }
    b.append(pts, fold_chin[1]);
    const auto& p = b.add(set, "chin", "chin line", false, std::move(pts));
    chin_mid = p[kPieces / 2];
  }
  // Brow line: from the front-top of one ear across the temple, along the brow ridges over both eyes and
  // across the brow gap, to the other ear.
  Vec2 brow_mid;
  {
    constexpr int kTemple = 5, kRidge = 8;
    std::vector<Vec2> pts{ear_at[0][kLoop / 8]};
    const Capsule& r = m.brow[0];
    b.straight_to(pts, b.on_face(fy(r.b), r.b.z()), kTemple);
    for (int i = 1; i <= kRidge; ++i) {
      const Vec3 p = r.b + (i / double(kRidge)) * (r.a - r.b);
      b.append(pts, b.on_face(fy(p), p.z()));
    }
    b.append(pts, b.on_face(0.0, 0.5 * (m.brow[0].a.z() + m.brow[1].a.z())));
    const std::size_t mid = pts.size() - 1;
    const Capsule& l = m.brow[1];
    for (int i = 0; i <= kRidge; ++i) {
      const Vec3 p = l.a + (i / double(kRidge)) * (l.b - l.a);
      b.append(pts, b.on_face(fy(p), p.z()));
    }
    b.straight_to(pts, ear_at[1][kLoop / 8], kTemple);
    const auto& p = b.add(set, "brow", "brow line", false, std::move(pts));
    brow_mid = p[mid];
  }
  // Neck sides: from the back-bottom of each ear down behind the jaw to the neck line.
  for (int s = 0; s < 2; ++s) {
    std::vector<Vec2> pts{ear_at[s][5 * kLoop / 8]};
    b.straight_to(pts, neck_side_end[s], 6);
    b.add(set, fmt::format("neck-side-{}", side_name[s]), fmt::format("{} side of the neck", side_name[s]),
          false, std::move(pts));
  }
  // The midline (theta = pi) in three pieces, none crossing the nose or the mouth: brow line to the top of
  // the nose loop, bottom of the nose loop to the top of the mouth loop, bottom of the mouth loop to the chin
  // line. Their ends are the very points of those lines.
  const auto midline = [&](const char* id, const char* name, const Vec2& top, const Vec2& bottom,
                           int pieces) {
    std::vector<Vec2> pts{top};
    b.straight_to(pts, bottom, pieces);
    b.add(set, id, name, false, std::move(pts));
  };
  midline("midline", "midline, brow to nose", brow_mid, nose_top, 8);
  midline("midline-lip", "midline, nose to mouth", nose_bottom, mouth_top, 3);
  midline("midline-chin", "midline, mouth to chin line", mouth_bottom, chin_mid, 4);

  // Every region is labelled by a point inside it. The mouth and the eyes are holes in the animation mesh;
  // the nose and the mouth area are meshed finer and held closer, the skull and the neck coarser.
  const auto z_of_v = [&](const Vec2& p) { return p.y() * meta.height_step_mm + meta.height_origin_mm; };
  auto& L = set.regions;
  L.push_back(label(b.on_face(0, zm), "mouth", 3.0, {}, RegionRole::hole));
  for (int s = 0; s < 2; ++s) {
    L.push_back(label(b.on_face(fy(m.eye_centre[s]), m.eye_centre[s].z()),
                      fmt::format("eye-{}", side_name[s]), 4.0, {}, RegionRole::hole));
  }
  L.push_back(label(b.on_face(0, zt), "nose", 3.0, 0.2));
  L.push_back(label(b.on_face(0, 0.5 * (z_chin_line + z_jaw_front)), "chin", 4.0, 0.3));
  L.push_back(label(b.on_face(0, 0.5 * (z_of_v(brow_mid) + z_hairline)), "forehead"));
  for (int s = 0; s < 2; ++s) {
    const std::string side = side_name[s];
    const double y = side_y[s];
    L.push_back(label(b.index_of(kPi - y * 0.75, za + 10.0), "cheek-" + side, 5.0, 0.4));
    L.push_back(label(b.on_face(y * 0.5 * mouth_w, zm + mouth_h + 2.5), "upper-lip-" + side, 3.0, 0.2));
    L.push_back(label(b.on_face(y * 0.5 * mouth_w, zm - mouth_h - 4.0), "lower-lip-" + side, 3.0, 0.2));
    L.push_back(label(b.index_of(kPi - y * 0.95, 0.5 * (z_chin_line + zm)), "jaw-" + side));
    L.push_back(label(b.index_of(ear_theta[s], m.ear_centre[s].z()), "ear-" + side, 4.0, 0.3));
  }
  L.push_back(label(b.index_of(kPi, 0.5 * (z_neck + z_jaw_front)), "throat"));
  L.push_back(label(b.index_of(0.0, 0.5 * (z_neck + z_crown_back)), "back", 8.0, 1.0));
  L.push_back(label(b.index_of(0.0, 0.5 * (z_crown_back + m.z_crown)), "crown", 8.0, 1.0));
  L.push_back(label(b.index_of(0.0, 0.5 * z_neck), "neck", 8.0, 1.0));
  return set;
}

}  // namespace scanmesh::sim

// The procedural cartoon head: a signed distance field of smoothly blended spheres, ellipsoids and capsules,
// polygonized by marching tetrahedra and painted from the nearest feature.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "head_model.hpp"
#include "marching_tetrahedra.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace detail {
namespace {

// World point of face-frame (a, y, z).
Vec3 face(double a, double y, double z) { return {-a, y, z}; }

double sphere(const Vec3& p, const Vec3& c, double r) { return (p - c).norm() - r; }

// A distance estimate for an ellipsoid (exact on the surface, a good bound near it).
double ellipsoid(const Vec3& p, const Ellipsoid& e) {
  const Vec3 q = p - e.centre;
  const double k0 = q.cwiseQuotient(e.radii).norm();
  const double k1 = q.cwiseQuotient(e.radii.cwiseProduct(e.radii)).norm();
  if (k1 < 1e-12) return -e.radii.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}

double capsule(const Vec3& p, const Capsule& c) {
  const Vec3 ab = c.b - c.a;
  const double t = std::clamp((p - c.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (c.a + t * ab)).norm() - c.radius;
}

// Upright cylinder of radius r, z in [z0, z1].
double cylinder(const Vec3& p, double r, double z0, double z1) {
  const double dr = std::hypot(p.x(), p.y()) - r;
  const double dz = std::max(z0 - p.z(), p.z() - z1);
  return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0)) + std::min(std::max(dr, dz), 0.0);
}

// Polynomial smooth minimum: blends over a band of width k.
double smin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

Rgb8 mix(Rgb8 a, Rgb8 b, double t) {
  t = std::clamp(t, 0.0, 1.0);
  const auto m = [t](std::uint8_t x, std::uint8_t y) {
    return std::uint8_t(std::lround(double(x) + t * (double(y) - double(x))));
  };
  return {m(a.r, b.r), m(a.g, b.g), m(a.b, b.b)};
}

void check_range(const char* name, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    throw ArgumentError(fmt::format("head figure: {} = {} mm is outside [{}, {}]", name, value, lo, hi));
  }
}

}  // namespace

HeadModel::HeadModel(const HeadParams& params) {
  check_range("head_radius", params.head_radius, 50, 95);
  check_range("head_height", params.head_height, 150, 235);
  check_range("nose_length", params.nose_length, 5, 40);
  check_range("cell_mm", params.cell_mm, 0.4, 8);
  const double R = params.head_radius, H = params.head_height;
  z_crown = 250.0;
  z_chin = z_crown - H;
  const auto Z = [&](double fraction) { return z_chin + fraction * H; };

  cranium_ = {face(-0.05 * R, 0, Z(0.60)), {1.12 * R, R, 0.40 * H}};
  jaw_ = {face(0.10 * R, 0, Z(0.32)), {0.90 * R, 0.80 * R, 0.32 * H}};
  chin_ = {face(0.62 * R, 0, Z(0.10)), {0.36 * R, 0.42 * R, 0.10 * H}};
  for (int s = 0; s < 2; ++s) {
    const double side = s == 0 ? 1.0 : -1.0;
    cheek_centre[s] = face(0.70 * R, side * 0.45 * R, Z(0.36));
  }
  cheek_radius = 0.30 * R;
  neck_ = {face(-0.05 * R, 0, -20.0), face(0.0, 0, Z(0.30)), 0.42 * R};
  pedestal_radius_ = 0.55 * R;
  pedestal_top = 8.0;

  // Features are placed relative to the face surface, found on the plain body.
  const auto body_front = [&](double y, double z) {
    double a_out = 2.0 * R, a_in = 0.0;  // outside and inside the body
    for (int it = 0; it < 40; ++it) {
      const double a = 0.5 * (a_out + a_in);
      (body(face(a, y, z)) > 0 ? a_out : a_in) = a;
    }
    return 0.5 * (a_out + a_in);
  };

  socket_radius = 0.21 * R;
  eyeball_radius = 0.175 * R;
  for (int s = 0; s < 2; ++s) {
    const double side = s == 0 ? 1.0 : -1.0;
    const double y = side * 0.36 * R, z = Z(0.50);
    const double a = body_front(y, z);
    socket_centre[s] = face(a + 2.0, y, z);
    eye_centre[s] = face(a - eyeball_radius + 1.5, y, z);
    const double y0 = side * 0.10 * R, y1 = side * 0.59 * R;
    const double z0 = Z(0.61), z1 = Z(0.60);
    const double r = 0.085 * R;
    brow[s] = {face(body_front(y0, z0) - 0.3 * r, y0, z0), face(body_front(y1, z1) - 0.6 * r, y1, z1), r};
  }
  {
    const double zb = Z(0.58), zt = Z(0.40);
    nose_tip_radius = 0.15 * R;
    nose_tip_centre = face(body_front(0, zt) + params.nose_length - nose_tip_radius, 0, zt);
    nose_bridge = {face(body_front(0, zb) - 3.0, 0, zb), nose_tip_centre + Vec3(0, 0, 0.3 * nose_tip_radius),
                   0.085 * R};
    ala_radius = 0.10 * R;
    for (int s = 0; s < 2; ++s) {
      const double y = (s == 0 ? 1.0 : -1.0) * 0.17 * R, z = Z(0.365);
      ala_centre[s] = face(body_front(y, z) + 0.5 * ala_radius, y, z);
    }
  }
  {
    const double zm = Z(0.25), am = body_front(0, zm);
    lips = {face(am - 4.0, 0, zm), {12.0, 0.34 * R, 0.06 * H}};
    mouth = {face(am + 4.0, 0, zm), {44.0, 0.22 * R, 5.5}};
  }
  ear_radii = {0.18 * R, 0.09 * R, 0.12 * H};
  for (int s = 0; s < 2; ++s) {
    const double side = s == 0 ? 1.0 : -1.0;
    const double z = Z(0.50);
    double y_out = 1.5 * R, y_in = 0.0;  // the side of the cranium at the ear
    for (int it = 0; it < 40; ++it) {
      const double y = 0.5 * (y_out + y_in);
      (body(face(-0.05 * R, side * y, z)) > 0 ? y_out : y_in) = y;
    }
    ear_centre[s] = face(-0.05 * R, side * (y_in + 2.0), z);
    ear_dish_[s] = {ear_centre[s] + Vec3(0, side * 0.09 * R, 0), {0.10 * R, 0.05 * R, 0.07 * H}};
  }

  const double reach = std::max(std::abs(nose_tip_centre.x()) + nose_tip_radius, 1.25 * R) + 6.0;
  box_min = Vec3(-reach, -1.25 * R - 6.0, -2.3);
  box_max = Vec3(1.25 * R + 6.0, 1.25 * R + 6.0, z_crown + 6.0);
}

double HeadModel::body(const Vec3& p) const {
  double d = smin(ellipsoid(p, cranium_), ellipsoid(p, jaw_), 20.0);
  d = smin(d, ellipsoid(p, chin_), 12.0);
  for (int s = 0; s < 2; ++s) d = smin(d, sphere(p, cheek_centre[s], cheek_radius), 12.0);
  d = smin(d, capsule(p, neck_), 12.0);
  d = smin(d, cylinder(p, pedestal_radius_, -10.0, pedestal_top), 5.0);
  return d;
}

double HeadModel::distance(const Vec3& p) const {
  double d = body(p);
  d = smin(d, sphere(p, nose_tip_centre, nose_tip_radius), 4.0);
  d = smin(d, capsule(p, nose_bridge), 4.0);
  for (int s = 0; s < 2; ++s) {
    d = smin(d, sphere(p, ala_centre[s], ala_radius), 3.0);
    d = smin(d, capsule(p, brow[s]), 5.0);
    d = smin(d, ellipsoid(p, Ellipsoid{ear_centre[s], ear_radii}), 4.0);
    d = smax(d, -ellipsoid(p, ear_dish_[s]), 2.0);
  }
  d = smin(d, ellipsoid(p, lips), 4.0);
  for (int s = 0; s < 2; ++s) {
    d = smax(d, -sphere(p, socket_centre[s], socket_radius), 2.0);
    d = std::min(d, sphere(p, eye_centre[s], eyeball_radius));
  }
  d = smax(d, -ellipsoid(p, mouth), 2.5);
  return std::max(d, -p.z());  // flat on the turntable
}

Rgb8 HeadModel::albedo(const Vec3& p) const {
  constexpr Rgb8 kSkin{232, 188, 158}, kCheek{226, 128, 120}, kLip{178, 62, 72}, kMouth{96, 22, 30},
      kThroat{40, 8, 12}, kBrow{62, 40, 28}, kSclera{246, 244, 238}, kIris{70, 110, 60}, kPupil{12, 12, 14},
      kSocket{205, 160, 136}, kPedestal{92, 100, 118};
  if (p.z() < pedestal_top + 0.5 && std::hypot(p.x(), p.y()) > neck_.radius + 2.0) return kPedestal;
  const double d_mouth = ellipsoid(p, mouth);
  if (d_mouth < 1.0) {  // the cavity wall, darker towards the back
    const double depth = (-lips.centre.x() + lips.radii.x()) - (-p.x());
    return mix(kMouth, kThroat, depth / 30.0);
  }
  for (int s = 0; s < 2; ++s) {
    const Vec3 q = p - eye_centre[s];
    if (std::abs(q.norm() - eyeball_radius) < 0.6) {
      const double facing = -q.x() / q.norm();  // cosine to the forward direction
      if (facing > std::cos(0.22)) return kPupil;
      if (facing > std::cos(0.45)) return kIris;
      return kSclera;
    }
    if (std::abs(sphere(p, socket_centre[s], socket_radius)) < 1.0) return kSocket;
    const double d_brow = capsule(p, brow[s]);
    const Vec3 axis_point = brow[s].a + 0.5 * (brow[s].b - brow[s].a);
    if (d_brow < 1.5 && p.z() > axis_point.z() - 0.4 * brow[s].radius) return kBrow;
  }
  if (ellipsoid(p, lips) < 1.2 && std::abs(p.z() - lips.centre.z()) < lips.radii.z() * 0.9) return kLip;
  Rgb8 c = kSkin;
  for (int s = 0; s < 2; ++s) {
    const Vec3 front = cheek_centre[s] + Vec3(-cheek_radius, 0, 0);
    const double t = (p - front).squaredNorm() / (0.6 * cheek_radius * 0.6 * cheek_radius);
    c = mix(c, kCheek, 0.55 * std::exp(-t));
  }
  return c;
}

double HeadModel::front_depth(double y, double z) const {
  double a = box_max.norm() + box_min.norm();  // far in front
  const double a_end = box_min.x();            // far behind (a = -x)
  for (int it = 0; it < 2000 && a > a_end; ++it) {
    const double d = distance(face(a, y, z));
    if (d < 0) {
      double a_out = a + std::max(0.25, -d), a_in = a;
      for (int b = 0; b < 40; ++b) {
        const double m = 0.5 * (a_out + a_in);
        (distance(face(m, y, z)) > 0 ? a_out : a_in) = m;
      }
      return 0.5 * (a_out + a_in);
    }
    a -= std::max(0.25, 0.8 * d);
  }
  return std::nan("");
}

double HeadModel::radial_depth(double theta, double z) const {
  const Vec3 dir(std::cos(theta), std::sin(theta), 0);
  double r = std::max(box_max.head<2>().norm(), box_min.head<2>().norm()) + 1.0;
  for (int it = 0; it < 2000 && r > 0; ++it) {
    const double d = distance(Vec3(r * dir.x(), r * dir.y(), z));
    if (d < 0) {
      double r_out = r + std::max(0.25, -d), r_in = r;
      for (int b = 0; b < 40; ++b) {
        const double m = 0.5 * (r_out + r_in);
        (distance(Vec3(m * dir.x(), m * dir.y(), z)) > 0 ? r_out : r_in) = m;
      }
      return 0.5 * (r_out + r_in);
    }
    r -= std::max(0.25, 0.8 * d);
  }
  return std::nan("");
}

}  // namespace detail

FigureMesh make_head_figure(const HeadParams& params) {
  const detail::HeadModel model(params);
  // The domain is shifted by half a cell in z so that no grid node lies on the turntable plane z = 0.
  const Vec3 lo = model.box_min - Vec3(0, 0, 0.5 * params.cell_mm);
  auto implicit = detail::marching_tetrahedra([&model](const Vec3& p) { return model.distance(p); }, lo,
                                              model.box_max, params.cell_mm, 2);
  FigureMesh mesh;
  mesh.name = "head";
  mesh.vertices = std::move(implicit.vertices);
  mesh.triangles = std::move(implicit.triangles);
  mesh.vertex_colors.reserve(mesh.vertices.size());
  for (auto& v : mesh.vertices) {
    v.z() = std::max(v.z(), 0.0f);  // the crossing of the plane z = 0 is exact up to rounding
    mesh.vertex_colors.push_back(model.albedo(v.cast<double>()));
  }
  return mesh;
}

}  // namespace scanmesh::sim

// FigureMesh helpers and the catalog of built-in figures.
#include "scanmesh/sim/figure.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <fmt/format.h>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace {

constexpr Rgb8 kClay{200, 200, 200};
constexpr Rgb8 kMatteGrey{150, 150, 150};

std::uint8_t lerp_channel(std::uint8_t a, std::uint8_t b, std::uint8_t c, float w0, float w1, float w2) {
  const float v = w0 * float(a) + w1 * float(b) + w2 * float(c);
  return std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
}

// A closed upright cylinder: radius r, z in [0, height], n segments around, caps fanned from their centres.
FigureMesh make_cylinder(double r, double height, int n) {
  FigureMesh mesh;
  mesh.name = "calibration-cylinder";
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < n; ++i) {
      const double t = 2.0 * std::numbers::pi * i / n;
      mesh.vertices.emplace_back(float(r * std::cos(t)), float(r * std::sin(t)), float(k * height));
    }
  const auto bottom_centre = std::uint32_t(mesh.vertices.size());
  mesh.vertices.emplace_back(0.f, 0.f, 0.f);
  mesh.vertices.emplace_back(0.f, 0.f, float(height));
  const auto top_centre = bottom_centre + 1;
  const auto un = std::uint32_t(n);
  for (std::uint32_t i = 0; i < un; ++i) {
    const std::uint32_t j = (i + 1) % un;
    mesh.triangles.push_back({i, j, j + un});
    mesh.triangles.push_back({i, j + un, i + un});
    mesh.triangles.push_back({bottom_centre, j, i});
    mesh.triangles.push_back({top_centre, i + un, j + un});
  }
  mesh.vertex_colors.assign(mesh.vertices.size(), kMatteGrey);
  return mesh;
}

// An icosphere: the icosahedron subdivided `levels` times, every vertex projected onto the sphere.
FigureMesh make_sphere(const Vec3& centre, double r, int levels) {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v = {{-1, g, 0},  {1, g, 0},  {-1, -g, 0}, {1, -g, 0}, {0, -1, g},  {0, 1, g},
                         {0, -1, -g}, {0, 1, -g}, {g, 0, -1},  {g, 0, 1},  {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<std::uint32_t, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> midpoint;
    const auto mid = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto [it, inserted] = midpoint.try_emplace(key, std::uint32_t(v.size()));
      if (inserted) v.push_back((v[a] + v[b]).normalized());
      return it->second;
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    next.reserve(f.size() * 4);
    for (const auto& t : f) {
      const std::uint32_t a = mid(t[0], t[1]), b = mid(t[1], t[2]), c = mid(t[2], t[0]);
      next.push_back({t[0], a, c});
      next.push_back({t[1], b, a});
      next.push_back({t[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  FigureMesh mesh;
  mesh.name = "calibration-sphere";
  for (const auto& p : v) mesh.vertices.push_back((centre + r * p).cast<float>());
  mesh.triangles = std::move(f);
  for (auto& t : mesh.triangles) {  // outward: the normal points away from the centre
    const Vec3 a = v[t[0]], b = v[t[1]], c = v[t[2]];
    if ((b - a).cross(c - a).dot(a + b + c) < 0) std::swap(t[1], t[2]);
  }
  mesh.vertex_colors.assign(mesh.vertices.size(), kMatteGrey);
  return mesh;
}

}  // namespace

Rgb8 FigureMesh::color_at(std::size_t t, float b1, float b2) const {
  const float b0 = 1.0f - b1 - b2;
  if (!corner_uvs.empty() && texture.width > 0 && texture.height > 0) {
    const Eigen::Vector2f uv =
        b0 * corner_uvs[3 * t] + b1 * corner_uvs[3 * t + 1] + b2 * corner_uvs[3 * t + 2];
    const float fu = uv.x() - std::floor(uv.x()), fv = uv.y() - std::floor(uv.y());
    const int x = std::clamp(int(fu * float(texture.width)), 0, texture.width - 1);
    const int y = std::clamp(int((1.0f - fv) * float(texture.height)), 0, texture.height - 1);
    return texture.at(x, y);
  }
  if (!vertex_colors.empty()) {
    const Rgb8 &c0 = vertex_colors[triangles[t][0]], &c1 = vertex_colors[triangles[t][1]],
               &c2 = vertex_colors[triangles[t][2]];
    return {lerp_channel(c0.r, c1.r, c2.r, b0, b1, b2), lerp_channel(c0.g, c1.g, c2.g, b0, b1, b2),
            lerp_channel(c0.b, c1.b, c2.b, b0, b1, b2)};
  }
  return kClay;
}

std::array<Eigen::Vector3f, 2> FigureMesh::bounds() const {
  if (vertices.empty()) throw ArgumentError("figure mesh: bounds of an empty mesh");
  Eigen::Vector3f lo = vertices.front(), hi = vertices.front();
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return {lo, hi};
}

void FigureMesh::validate() const {
  if (!vertex_colors.empty() && vertex_colors.size() != vertices.size()) {
    throw ArgumentError(
        fmt::format("figure mesh: {} vertex colours for {} vertices", vertex_colors.size(), vertices.size()));
  }
  if (!corner_uvs.empty() && corner_uvs.size() != 3 * triangles.size()) {
    throw ArgumentError(
        fmt::format("figure mesh: {} corner uvs for {} triangles", corner_uvs.size(), triangles.size()));
  }
  if (!corner_uvs.empty() &&
      (texture.width <= 0 || texture.height <= 0 ||
       texture.pixels.size() != std::size_t(texture.width) * std::size_t(texture.height))) {
    throw ArgumentError("figure mesh: corner uvs without a valid texture image");
  }
  for (std::size_t v = 0; v < vertices.size(); ++v) {
    if (!vertices[v].allFinite()) throw ArgumentError(fmt::format("figure mesh: vertex {} is not finite", v));
  }
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (auto i : triangles[t]) {
      if (i >= vertices.size()) {
        throw ArgumentError(
            fmt::format("figure mesh: triangle {} refers to vertex {} of {}", t, i, vertices.size()));
      }
    }
  }
}

void place(FigureMesh& mesh, const Placement& placement) {
  if (!std::isfinite(placement.scale) || placement.scale <= 0 || !placement.offset.allFinite()) {
    throw ArgumentError(
        fmt::format("place: scale {} must be positive and the offset finite", placement.scale));
  }
  for (auto& v : mesh.vertices) v = (placement.scale * v.cast<double>() + placement.offset).cast<float>();
}

void turn_up(FigureMesh& mesh, UpAxis up) {
  for (auto& v : mesh.vertices) {
    if (up == UpAxis::y) {
      v = Eigen::Vector3f(v.x(), -v.z(), v.y());
    } else if (up == UpAxis::x) {
      v = Eigen::Vector3f(-v.z(), v.y(), v.x());
    }
  }
}

Placement fit_placement(const FigureMesh& mesh, double height_origin_mm, double height_range_mm,
                        double fit_radius_mm) {
  const auto [lo, hi] = mesh.bounds();
  const double cx = 0.5 * (double(lo.x()) + hi.x()), cy = 0.5 * (double(lo.y()) + hi.y());
  double radius = 0;
  for (const auto& v : mesh.vertices) radius = std::max(radius, std::hypot(v.x() - cx, v.y() - cy));
  const double height = double(hi.z()) - lo.z();
  if (!(height > 0) || !(radius > 0) || !(height_range_mm > 0) || !(fit_radius_mm > 0)) {
    throw ArgumentError(fmt::format(
        "fit: the mesh is {:.3g} mm tall and {:.3g} mm wide; it has no extent to fit", height, 2 * radius));
  }
  Placement p;
  p.scale = std::min(0.9 * height_range_mm / height, fit_radius_mm / radius);
  p.offset = Vec3(-p.scale * cx, -p.scale * cy, height_origin_mm + 0.05 * height_range_mm - p.scale * lo.z());
  return p;
}

std::vector<FigureInfo> figure_catalog() {
  return {
      {"head", "procedural cartoon head on a neck and pedestal, face towards theta = pi, painted"},
      {"calibration-cylinder", "closed cylinder, radius 60 mm, z 0..200 mm, on the axis, matte grey"},
      {"calibration-sphere", "sphere, radius 50 mm, centre on the axis at z = 120 mm, matte grey"},
  };
}

FigureMesh make_figure(const std::string& name) {
  if (name == "head") return make_head_figure();
  // 2048 segments keep the chord error of the cylinder below 2e-4 mm; level 6 keeps the sphere's below 3e-3.
  if (name == "calibration-cylinder") return make_cylinder(60.0, 200.0, 2048);
  if (name == "calibration-sphere") return make_sphere(Vec3(0, 0, 120), 50.0, 6);
  std::string known;
  for (const auto& info : figure_catalog()) known += (known.empty() ? "" : ", ") + info.name;
  throw ArgumentError(fmt::format("unknown figure '{}'; known figures: {}", name, known));
}

}  // namespace scanmesh::sim

// A small software rasterizer for the report's 3D views. Hand-written on purpose: the meshes are at most a
// few hundred thousand triangles, which a z-buffer scan conversion draws in well under a second, and the
// scanner is a headless appliance with no GL context (no display, no GPU driver) to render with.
#include "scanmesh/render/mesh_render.hpp"

#include <fmt/format.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/render/mesh_picture.hpp"

namespace scanmesh::render {

using meshing::MeshEdge;
using meshing::triangle_gamma;
namespace {

constexpr double kEdgeHalfWidthPx = 0.5;
constexpr double kLineHalfWidthPx = 1.5;

Rgb8 scaled(Rgb8 c, double f) {
  auto channel = [f](std::uint8_t v) { return std::uint8_t(std::clamp(std::lround(v * f), 0L, 255L)); };
  return {channel(c.r), channel(c.g), channel(c.b)};
}

/// Whether the edge (a, b) lies on an animation line; `edges` is sorted by (a, b).
bool on_line(const std::vector<MeshEdge>& edges, int a, int b) {
  if (a > b) std::swap(a, b);
  const auto it = std::lower_bound(
      edges.begin(), edges.end(), std::pair{a, b},
      [](const MeshEdge& e, auto key) { return e.a < key.first || (e.a == key.first && e.b < key.second); });
  return it != edges.end() && it->a == a && it->b == b && it->line >= 0;
}

void check_view(const RenderView& view) {
  constexpr int kMaxSize = 8192;
  if (view.width < 1 || view.height < 1 || view.width > kMaxSize || view.height > kMaxSize) {
    throw ArgumentError(
        fmt::format("render_mesh: image size {} x {} is outside 1..{}", view.width, view.height, kMaxSize));
  }
}

}  // namespace

double render_shade(double cos_to_camera) { return 0.25 + 0.75 * std::min(1.0, std::abs(cos_to_camera)); }

RenderTriangles prepare_render(const TriangleMesh& mesh) {
  mesh.validate("render_mesh");
  RenderTriangles r;
  r.fill.resize(mesh.triangles.size());
  r.normal.resize(mesh.triangles.size(), Vec3::Zero());
  r.line.resize(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3 &p0 = mesh.xyz[std::size_t(tri[0])], &p1 = mesh.xyz[std::size_t(tri[1])],
               &p2 = mesh.xyz[std::size_t(tri[2])];
    if (!p0.allFinite() || !p1.allFinite() || !p2.allFinite()) continue;
    const Vec3 normal = (p1 - p0).cross(p2 - p0);
    if (!(normal.norm() > 0.0)) continue;
    r.normal[t] = normal.normalized();
    r.fill[t] = gamma_colour(triangle_gamma(p0, p1, p2));
    for (std::size_t i = 0; i < 3; ++i) {
      r.line[t][i] = on_line(mesh.edges, tri[(i + 1) % 3], tri[(i + 2) % 3]);
    }
  }
  return r;
}

Image render_mesh(const TriangleMesh& mesh, const RenderView& view) {
  check_view(view);
  return render_mesh(mesh, view, prepare_render(mesh));
}

Image render_mesh(const TriangleMesh& mesh, const RenderView& view, const RenderTriangles& prepared) {
  check_view(view);
  if (prepared.fill.size() != mesh.triangles.size() || prepared.normal.size() != mesh.triangles.size() ||
      prepared.line.size() != mesh.triangles.size()) {
    throw ArgumentError("render_mesh: the prepared triangles are not this mesh's");
  }
  // Camera frame: `to_camera` from the mesh towards the camera, `right` horizontal, `up` completing it.
  const double ce = std::cos(view.elevation_rad), se = std::sin(view.elevation_rad);
  const Vec3 to_camera(ce * std::cos(view.azimuth_rad), ce * std::sin(view.azimuth_rad), se);
  const Vec3 right(-std::sin(view.azimuth_rad), std::cos(view.azimuth_rad), 0.0);
  const Vec3 up = right.cross(-to_camera);

  // Frame the used nodes with a 5 % margin.
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& tri : mesh.triangles) {
    for (const int n : tri) {
      const Vec3& p = mesh.xyz[std::size_t(n)];
      if (!p.allFinite()) continue;
      x0 = std::min(x0, p.dot(right));
      x1 = std::max(x1, p.dot(right));
      y0 = std::min(y0, p.dot(up));
      y1 = std::max(y1, p.dot(up));
    }
  }
  Image image(view.width, view.height, kMeshRenderBackground);
  if (!(x1 >= x0)) return image;
  const double extent = std::max({x1 - x0, y1 - y0, 1e-9});
  const double scale = 0.9 * std::min(view.width, view.height) / extent;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  std::vector<double> depth(std::size_t(view.width) * std::size_t(view.height),
                            -std::numeric_limits<double>::infinity());
  // Screen coordinates of every node, once.
  std::vector<std::array<double, 3>> screen(mesh.xyz.size());
  for (std::size_t n = 0; n < mesh.xyz.size(); ++n) {
    const Vec3& p = mesh.xyz[n];
    screen[n] = {0.5 * view.width + (p.dot(right) - cx) * scale, 0.5 * view.height - (p.dot(up) - cy) * scale,
                 p.dot(to_camera)};
  }

  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Vec3& unit_normal = prepared.normal[t];
    if (unit_normal.isZero(0.0)) continue;  // a corner not finite, or no area
    const auto& tri = mesh.triangles[t];
    std::array<double, 3> sx{}, sy{}, sz{};
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& q = screen[std::size_t(tri[i])];
      sx[i] = q[0];
      sy[i] = q[1];
      sz[i] = q[2];
    }
    const double cos_to_camera = unit_normal.dot(to_camera);
    const Rgb8 fill =
        scaled(cos_to_camera > 0 ? prepared.fill[t] : kMeshRenderBack, render_shade(cos_to_camera));
    // Signed doubled area in screen space; edge i is opposite corner i.
    const double area2 = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
    if (!(std::abs(area2) > 1e-12)) continue;
    std::array<double, 3> edge_len{};
    const std::array<bool, 3>& line = prepared.line[t];
    for (std::size_t i = 0; i < 3; ++i) {
      const std::size_t a = (i + 1) % 3, b = (i + 2) % 3;
      edge_len[i] = std::hypot(sx[b] - sx[a], sy[b] - sy[a]);
    }
    const int px0 = std::max(0, int(std::floor(std::min({sx[0], sx[1], sx[2]}))));
    const int px1 = std::min(view.width - 1, int(std::ceil(std::max({sx[0], sx[1], sx[2]}))));
    const int py0 = std::max(0, int(std::floor(std::min({sy[0], sy[1], sy[2]}))));
    const int py1 = std::min(view.height - 1, int(std::ceil(std::max({sy[0], sy[1], sy[2]}))));
    for (int y = py0; y <= py1; ++y) {
      for (int x = px0; x <= px1; ++x) {
        const double qx = x + 0.5, qy = y + 0.5;
        std::array<double, 3> lambda{};
        for (std::size_t i = 0; i < 3; ++i) {
          const std::size_t a = (i + 1) % 3, b = (i + 2) % 3;
          lambda[i] = ((sx[b] - sx[a]) * (qy - sy[a]) - (qx - sx[a]) * (sy[b] - sy[a])) / area2;
        }
        if (lambda[0] < 0 || lambda[1] < 0 || lambda[2] < 0) continue;
        const double z = lambda[0] * sz[0] + lambda[1] * sz[1] + lambda[2] * sz[2];
        double& zbuf = depth[std::size_t(y) * std::size_t(view.width) + std::size_t(x)];
        if (!(z > zbuf)) continue;
        zbuf = z;
        Rgb8 colour = fill;
        for (std::size_t i = 0; i < 3; ++i) {
          const double distance_px = lambda[i] * std::abs(area2) / edge_len[i];
          if (line[i] && distance_px < kLineHalfWidthPx) {
            colour = kMeshRenderLine;
            break;
          }
          if (distance_px < kEdgeHalfWidthPx) colour = kMeshRenderEdge;
        }
        image.at(x, y) = colour;
      }
    }
  }
  return image;
}

std::vector<RenderView> standard_views(int size) {
  constexpr double pi = std::numbers::pi;
  return {{"front", pi, 0.0, size, size},
          {"left", 1.5 * pi, 0.0, size, size},
          {"right", 0.5 * pi, 0.0, size, size},
          {"back", 0.0, 0.0, size, size},
          {"three-quarter", 1.25 * pi, pi / 12, size, size}};
}

}  // namespace scanmesh::render

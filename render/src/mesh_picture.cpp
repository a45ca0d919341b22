#include "scanmesh/render/mesh_picture.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>

#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/meshing/seam.hpp"
#include "scanmesh/render/draw.hpp"

namespace scanmesh::render {

using meshing::MeshEdge;
using meshing::triangle_gamma;
using meshing::unwrapped_corners;
using meshing::unwrapped_near;

Rgb8 gamma_colour(double gamma) {
  if (!(gamma >= 0.5)) return Rgb8{220, 40, 40};  // also NaN
  return colormap((gamma - 0.5) / 0.5);
}

namespace {

constexpr int kLineThickness = 3;
constexpr int kLegendMinWidth = 80;
constexpr Rgb8 kLegendBackground{30, 30, 30};

// Whether pixel coordinates are safe to round to int and to step along: finite and within a few picture
// sizes of the picture (a node far outside the index space breaks the mesh's contract; it is not drawn).
bool drawable(const Vec2& p, int w, int h) {
  return std::abs(p.x()) <= 4.0 * w + 8 && std::abs(p.y()) <= 4.0 * h + 8;  // false for NaN too
}

Rgb8 blend(Rgb8 top, Rgb8 under, double top_share) {
  auto mix = [&](std::uint8_t a, std::uint8_t b) {
    return std::uint8_t(std::lround(a * top_share + b * (1.0 - top_share)));
  };
  return {mix(top.r, under.r), mix(top.g, under.g), mix(top.b, under.b)};
}

// Fills the pixels whose centres lie inside the triangle (corners in pixel coordinates, any orientation),
// clipped to the image. Written here rather than taken from a library: a mesh has a few hundred thousand
// small triangles and a scanline over three edges is all that is needed.
template <typename Paint>
void fill_triangle(const Image& img, const std::array<Vec2, 3>& p, Paint&& paint) {
  const double y_lo = std::min({p[0].y(), p[1].y(), p[2].y()});
  const double y_hi = std::max({p[0].y(), p[1].y(), p[2].y()});
  const int row_lo = std::max(0, int(std::ceil(y_lo - 0.5)));
  const int row_hi = std::min(img.height - 1, int(std::ceil(y_hi - 0.5)) - 1);
  for (int py = row_lo; py <= row_hi; ++py) {
    const double yc = py + 0.5;
    double xs[2];
    int found = 0;
    for (std::size_t k = 0; k < 3 && found < 2; ++k) {
      const Vec2 &a = p[k], &b = p[(k + 1) % 3];
      // Half-open in y, so a row through a corner meets exactly two edges.
      if ((a.y() <= yc && yc < b.y()) || (b.y() <= yc && yc < a.y())) {
        xs[found++] = a.x() + (yc - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      }
    }
    if (found < 2) continue;
    const double x_lo = std::min(xs[0], xs[1]), x_hi = std::max(xs[0], xs[1]);
    const int col_lo = std::max(0, int(std::ceil(x_lo - 0.5)));
    const int col_hi = std::min(img.width - 1, int(std::ceil(x_hi - 0.5)) - 1);
    for (int px = col_lo; px <= col_hi; ++px) paint(px, py);
  }
}

// A straight segment between two points in pixel coordinates, `thickness` pixels wide, wrapping around
// the seam (x periodic with the image width) and clipped at the top and bottom.
void draw_segment(Image& img, const Vec2& a, const Vec2& b, Rgb8 colour, int thickness) {
  const double length = std::max(std::abs(b.x() - a.x()), std::abs(b.y() - a.y()));
  const int steps = std::max(1, int(std::ceil(length)));
  const int lo = -(thickness / 2), hi = thickness - 1 - thickness / 2;
  for (int s = 0; s <= steps; ++s) {
    const Vec2 q = a + (b - a) * (double(s) / steps);
    const int cx = int(std::floor(q.x())), cy = int(std::floor(q.y()));
    for (int dy = lo; dy <= hi; ++dy) {
      const int py = cy + dy;
      if (py < 0 || py >= img.height) continue;
      for (int dx = lo; dx <= hi; ++dx) {
        const int px = ((cx + dx) % img.width + img.width) % img.width;
        img.at(px, py) = colour;
      }
    }
  }
}

// The legend strip below the grid's rows: the words and the colour ramp from gamma 0 to 1.
void draw_legend(Image& img, int grid_height) {
  for (int y = grid_height; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) img.at(x, y) = kLegendBackground;
  }
  draw_text(img, 6, grid_height + 4, "GAMMA 0..1", Rgb8{255, 255, 255});
  constexpr int kRamp = 60;
  for (int i = 0; i < kRamp; ++i) {
    const Rgb8 c = gamma_colour(double(i) / (kRamp - 1));
    for (int y = grid_height + 15; y < grid_height + 22; ++y) img.at(6 + i, y) = c;
  }
}

}  // namespace

Image mesh_picture(const TriangleMesh& mesh, const Image* texture, int scale) {
  if (scale < 1) throw ArgumentError(fmt::format("mesh_picture: scale {} is below 1", scale));
  mesh.validate("mesh_picture");

  const int w = mesh.n_angle * scale, h = mesh.n_height * scale;
  const bool legend = w >= kLegendMinWidth;
  const bool textured = texture != nullptr && texture->width > 0 && texture->height > 0;
  Image img(w, h + (legend ? kMeshPictureLegendHeight : 0), kMeshPictureBackground);
  if (textured) {
    for (int py = 0; py < h; ++py) {
      const int ty = int(std::int64_t(py) * texture->height / h);
      for (int px = 0; px < w; ++px)
        img.at(px, py) = texture->at(int(std::int64_t(px) * texture->width / w), ty);
    }
  }
  const auto to_pixel = [&](const Vec2& uv) {
    return Vec2((uv.x() + 0.5) * scale, (mesh.n_height - 0.5 - uv.y()) * scale);
  };

  for (const auto& tri : mesh.triangles) {
    std::array<Vec2, 3> p = unwrapped_corners(mesh, tri);
    for (auto& c : p) c = to_pixel(c);
    if (!drawable(p[0], w, h) || !drawable(p[1], w, h) || !drawable(p[2], w, h)) continue;
    const Rgb8 fill = gamma_colour(triangle_gamma(
        mesh.xyz[std::size_t(tri[0])], mesh.xyz[std::size_t(tri[1])], mesh.xyz[std::size_t(tri[2])]));
    const double x_lo = std::min({p[0].x(), p[1].x(), p[2].x()});
    const double x_hi = std::max({p[0].x(), p[1].x(), p[2].x()});
    for (int turn = -1; turn <= 1; ++turn) {  // the copies one turn left and right reach across the seam
      const double shift = double(turn) * w;
      if (x_hi + shift < 0 || x_lo + shift >= w) continue;
      std::array<Vec2, 3> q = p;
      for (auto& c : q) c.x() += shift;
      if (textured) {
        fill_triangle(img, q, [&](int x, int y) { img.at(x, y) = blend(fill, img.at(x, y), 0.7); });
      } else {
        fill_triangle(img, q, [&](int x, int y) { img.at(x, y) = fill; });
      }
    }
  }

  std::vector<MeshEdge> edges = mesh.edges;
  if (edges.empty()) {
    for (const auto& tri : mesh.triangles) {
      for (std::size_t k = 0; k < 3; ++k) {
        const auto [a, b] = std::minmax(tri[k], tri[(k + 1) % 3]);
        edges.push_back({a, b, -1, -1});
      }
    }
  }
  for (const bool lines : {false, true}) {  // line edges over the others
    for (const auto& e : edges) {
      if ((e.line >= 0) != lines) continue;
      const Vec2 a = mesh.uv[std::size_t(e.a)];
      const Vec2 pa = to_pixel(a), pb = to_pixel(unwrapped_near(mesh, e.b, a.x()));
      if (!drawable(pa, w, h) || !drawable(pb, w, h)) continue;
      draw_segment(img, pa, pb, lines ? kMeshPictureLine : kMeshPictureEdge, lines ? kLineThickness : 1);
    }
  }
  if (legend) draw_legend(img, h);  // last, over what line edges at v = 0 spill below the grid
  return img;
}

}  // namespace scanmesh::render

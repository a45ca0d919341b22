#include "scanmesh/render/grid_pictures.hpp"

#include <algorithm>
#include <cmath>

#include "scanmesh/render/draw.hpp"

namespace scanmesh::render {

Image texture_image(const ScanGrid& g) {
  Image img(g.n_angle(), g.n_height());
  for (int iv = 0; iv < g.n_height(); ++iv) {
    for (int iu = 0; iu < g.n_angle(); ++iu) img.at(iu, g.n_height() - 1 - iv) = g.texture(iu, iv);
  }
  return img;
}

Image depth_image(const ScanGrid& g) {
  Image img(g.n_angle(), g.n_height(), Rgb8{96, 96, 96});
  const auto [lo, hi] = g.radius_range();
  if (std::isnan(lo)) return img;
  const double span = std::max(1e-6, double(hi - lo));
  const auto& m = g.metadata();
  for (int iv = 0; iv < g.n_height(); ++iv) {
    for (int iu = 0; iu < g.n_angle(); ++iu) {
      if (!g.valid(iu, iv)) continue;
      const double r = g.radius(iu, iv);
      // Hill shading from the local slope: light from the upper left of the picture.
      double shade = 1.0;
      const int iu0 = iu - 1, iu1 = iu + 1, iv0 = std::max(0, iv - 1),
                iv1 = std::min(g.n_height() - 1, iv + 1);
      if (g.valid(iu0, iv) && g.valid(iu1, iv) && g.valid(iu, iv0) && g.valid(iu, iv1) && iv1 > iv0) {
        const double du =
            (g.radius(iu1, iv) - g.radius(iu0, iv)) / (2.0 * std::max(1e-6, r * m.angle_step_rad));
        const double dv = (g.radius(iu, iv1) - g.radius(iu, iv0)) / ((iv1 - iv0) * m.height_step_mm);
        const double nx = -du, ny = -dv, nz = 1.0;
        const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
        const double lambert = (-0.5 * nx + 0.5 * ny + 0.707 * nz) / len;
        shade = 0.55 + 0.45 * std::clamp(lambert, 0.0, 1.0);
      }
      const Rgb8 c = colormap((r - lo) / span);
      img.at(iu, g.n_height() - 1 - iv) =
          Rgb8{std::uint8_t(c.r * shade), std::uint8_t(c.g * shade), std::uint8_t(c.b * shade)};
    }
  }
  return img;
}

void draw_line_set(Image& img, const LineSet& set, Rgb8 colour, int thickness) {
  if (img.width == 0 || img.height == 0) return;
  const double sx = double(img.width) / set.n_angle;
  const double sy = double(img.height) / set.n_height;
  auto plot = [&](double u, double v) {
    const double x = u * sx, y = (set.n_height - 1 - v) * sy;
    const int r = thickness / 2;
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        const int py = int(std::lround(y)) + dy;
        if (py < 0 || py >= img.height) continue;
        const int px = ((int(std::lround(x)) + dx) % img.width + img.width) % img.width;
        img.at(px, py) = colour;
      }
    }
  };
  for (const auto& line : set.lines) {
    const std::size_t n = line.points.size();
    const std::size_t pieces = line.closed ? n : n - 1;
    for (std::size_t i = 0; i < pieces; ++i) {
      const Vec2 a = line.points[i], b = line.points[(i + 1) % n];
      const double len = std::max(std::abs(b.x() - a.x()) * sx, std::abs(b.y() - a.y()) * sy);
      const int steps = std::max(1, int(std::ceil(len * 2.0)));
      for (int k = 0; k <= steps; ++k) {
        const Vec2 p = a + (b - a) * (double(k) / steps);
        plot(p.x(), p.y());
      }
    }
  }
}

}  // namespace scanmesh::render

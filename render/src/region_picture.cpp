#include "scanmesh/render/region_picture.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "scanmesh/render/draw.hpp"
#include "scanmesh/render/grid_pictures.hpp"

namespace scanmesh::render {

using meshing::SegmentKind;

Image region_picture(const ScanGrid* grid, const RegionMap& map, int scale) {
  const int w = map.n_angle * scale, h = map.n_height * scale;
  Image img(w, h);
  for (int iv = 0; iv < map.n_height; ++iv) {
    for (int iu = 0; iu < map.n_angle; ++iu) {
      const int r = map.region_at_cell(iu, iv);
      const Rgb8 base = grid != nullptr ? grid->texture(iu, iv) : Rgb8{200, 200, 200};
      const Rgb8 tint = r >= 0 ? distinct_colour(r) : Rgb8{0, 0, 0};
      const bool hatched = r >= 0 && map.regions[std::size_t(r)].is_void;
      for (int sy = 0; sy < scale; ++sy) {
        for (int sx = 0; sx < scale; ++sx) {
          const int x = iu * scale + sx, y = (map.n_height - 1 - iv) * scale + sy;
          Rgb8 c;
          if (hatched) {
            c = ((x + y) / 4) % 2 ? Rgb8{90, 90, 90} : Rgb8{150, 150, 150};
          } else {
            c = Rgb8{std::uint8_t(0.55 * base.r + 0.45 * tint.r), std::uint8_t(0.55 * base.g + 0.45 * tint.g),
                     std::uint8_t(0.55 * base.b + 0.45 * tint.b)};
          }
          img.at(x, y) = c;
        }
      }
    }
  }
  // Segments and endpoints, through the line drawer: one line per segment.
  LineSet drawn;
  drawn.n_angle = map.n_angle;
  drawn.n_height = map.n_height;
  for (const auto& s : map.segments) {
    if (s.kind == SegmentKind::border) continue;
    drawn.lines.push_back({"s", "", false, s.points, {}});
  }
  draw_line_set(img, drawn, Rgb8{25, 25, 25}, 2);
  for (const auto& e : map.endpoints) {
    const int x = int(std::lround(e.uv.x() * scale)),
              y = int(std::lround((map.n_height - 1 - e.uv.y()) * scale));
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        const int px = ((x + dx) % w + w) % w, py = y + dy;
        if (py >= 0 && py < h) img.at(px, py) = Rgb8{255, 255, 255};
      }
    }
  }
  // Region ids at the cell nearest the region's centre (circular mean in u, so wrapping regions work).
  struct Acc {
    double sx = 0, sy = 0, v = 0;
    std::size_t n = 0;
  };
  std::vector<Acc> acc(map.regions.size());
  for (int iv = 0; iv < map.n_height; ++iv) {
    for (int iu = 0; iu < map.n_angle; ++iu) {
      const int r = map.region_at_cell(iu, iv);
      if (r < 0) continue;
      const double t = 2 * std::numbers::pi * iu / map.n_angle;
      acc[std::size_t(r)].sx += std::cos(t);
      acc[std::size_t(r)].sy += std::sin(t);
      acc[std::size_t(r)].v += iv;
      ++acc[std::size_t(r)].n;
    }
  }
  for (std::size_t r = 0; r < acc.size(); ++r) {
    if (acc[r].n == 0) continue;
    double t = std::atan2(acc[r].sy, acc[r].sx);
    if (t < 0) t += 2 * std::numbers::pi;
    const double cu = t / (2 * std::numbers::pi) * map.n_angle, cv = acc[r].v / double(acc[r].n);
    // Snap to the nearest cell of the region.
    double best = 1e300;
    int bu = int(cu), bv = int(cv);
    for (int iv = 0; iv < map.n_height; ++iv) {
      for (int iu = 0; iu < map.n_angle; ++iu) {
        if (map.region_at_cell(iu, iv) != int(r)) continue;
        double du = std::abs(iu - cu);
        du = std::min(du, map.n_angle - du);
        const double d = du * du + (iv - cv) * (iv - cv);
        if (d < best) {
          best = d;
          bu = iu;
          bv = iv;
        }
      }
    }
    const std::string text = std::to_string(r);
    const int tw = int(text.size()) * 12;
    const int tx = std::clamp(bu * scale - tw / 2, 1, std::max(1, w - tw - 1));
    const int ty = std::clamp((map.n_height - 1 - bv) * scale - 7, 1, std::max(1, h - 15));
    draw_text(img, tx, ty, text, Rgb8{255, 255, 255}, 2);
  }
  return img;
}

}  // namespace scanmesh::render

#include "scanmesh/render/draw.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace scanmesh::render {

Rgb8 colormap(double t) {
  // Control points sampled from the viridis colour map (perceptually uniform, readable in grey).
  static constexpr std::array<std::array<double, 3>, 9> kStops = {{{68, 1, 84},
                                                                   {71, 44, 122},
                                                                   {59, 81, 139},
                                                                   {44, 113, 142},
                                                                   {33, 144, 141},
                                                                   {39, 173, 129},
                                                                   {92, 200, 99},
                                                                   {170, 220, 50},
                                                                   {253, 231, 37}}};
  if (!(t >= 0.0)) t = 0.0;  // also NaN
  t = std::min(t, 1.0);
  const double x = t * (kStops.size() - 1);
  const std::size_t i = std::min<std::size_t>(std::size_t(x), kStops.size() - 2);
  const double f = x - double(i);
  auto mix = [&](int c) { return std::uint8_t(std::lround(kStops[i][c] * (1 - f) + kStops[i + 1][c] * f)); };
  return {mix(0), mix(1), mix(2)};
}

namespace {

// 5 x 7 glyphs, one byte per row, the five low bits left to right.
struct Glyph {
  char c;
  std::array<std::uint8_t, 7> rows;
};
constexpr std::array<Glyph, 40> kFont = {{
    {'0', {14, 17, 19, 21, 25, 17, 14}}, {'1', {4, 12, 4, 4, 4, 4, 14}},
    {'2', {14, 17, 1, 2, 4, 8, 31}},     {'3', {30, 1, 1, 14, 1, 1, 30}},
    {'4', {2, 6, 10, 18, 31, 2, 2}},     {'5', {31, 16, 30, 1, 1, 17, 14}},
    {'6', {6, 8, 16, 30, 17, 17, 14}},   {'7', {31, 1, 2, 4, 8, 8, 8}},
    {'8', {14, 17, 17, 14, 17, 17, 14}}, {'9', {14, 17, 17, 15, 1, 2, 12}},
    {'A', {14, 17, 17, 31, 17, 17, 17}}, {'B', {30, 17, 17, 30, 17, 17, 30}},
    {'C', {14, 17, 16, 16, 16, 17, 14}}, {'D', {30, 17, 17, 17, 17, 17, 30}},
    {'E', {31, 16, 16, 30, 16, 16, 31}}, {'F', {31, 16, 16, 30, 16, 16, 16}},
    {'G', {14, 17, 16, 23, 17, 17, 15}}, {'H', {17, 17, 17, 31, 17, 17, 17}},
    {'I', {14, 4, 4, 4, 4, 4, 14}},      {'J', {7, 2, 2, 2, 2, 18, 12}},
    {'K', {17, 18, 20, 24, 20, 18, 17}}, {'L', {16, 16, 16, 16, 16, 16, 31}},
    {'M', {17, 27, 21, 21, 17, 17, 17}}, {'N', {17, 17, 25, 21, 19, 17, 17}},
    {'O', {14, 17, 17, 17, 17, 17, 14}}, {'P', {30, 17, 17, 30, 16, 16, 16}},
    {'Q', {14, 17, 17, 17, 21, 18, 13}}, {'R', {30, 17, 17, 30, 20, 18, 17}},
    {'S', {15, 16, 16, 14, 1, 1, 30}},   {'T', {31, 4, 4, 4, 4, 4, 4}},
    {'U', {17, 17, 17, 17, 17, 17, 14}}, {'V', {17, 17, 17, 17, 17, 10, 4}},
    {'W', {17, 17, 17, 21, 21, 21, 10}}, {'X', {17, 17, 10, 4, 10, 17, 17}},
    {'Y', {17, 17, 10, 4, 4, 4, 4}},     {'Z', {31, 1, 2, 4, 8, 16, 31}},
    {'-', {0, 0, 0, 31, 0, 0, 0}},       {'.', {0, 0, 0, 0, 0, 12, 12}},
    {' ', {0, 0, 0, 0, 0, 0, 0}},        {'_', {0, 0, 0, 0, 0, 0, 31}},
}};

const Glyph* glyph(char c) {
  c = char(std::toupper(static_cast<unsigned char>(c)));
  for (const auto& g : kFont) {
    if (g.c == c) return &g;
  }
  return nullptr;
}

}  // namespace

void draw_text(Image& img, int x, int y, const std::string& text, Rgb8 colour, int scale) {
  auto ink = [&](int px, int py, Rgb8 c) {
    if (px >= 0 && py >= 0 && px < img.width && py < img.height) img.at(px, py) = c;
  };
  for (int pass = 0; pass < 2; ++pass) {  // outline first, then the letters over it
    int cx = x;
    for (char ch : text) {
      const Glyph* g = glyph(ch);
      if (g != nullptr) {
        for (int row = 0; row < 7; ++row) {
          for (int col = 0; col < 5; ++col) {
            if (!(g->rows[std::size_t(row)] & (16 >> col))) continue;
            for (int sy = 0; sy < scale; ++sy) {
              for (int sx = 0; sx < scale; ++sx) {
                const int px = cx + col * scale + sx, py = y + row * scale + sy;
                if (pass == 0) {
                  for (int d = 0; d < 9; ++d) ink(px + d % 3 - 1, py + d / 3 - 1, Rgb8{20, 20, 20});
                } else {
                  ink(px, py, colour);
                }
              }
            }
          }
        }
      }
      cx += 6 * scale;
    }
  }
}

Rgb8 distinct_colour(int i) {
  const double h = std::fmod(0.13 + 0.6180339887498949 * i, 1.0) * 6.0;
  const double s = 0.65, v = 0.95;
  const int sector = int(h);
  const double f = h - sector;
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = v, g = t, b = p;
  switch (sector % 6) {
    case 1:
      r = q, g = v, b = p;
      break;
    case 2:
      r = p, g = v, b = t;
      break;
    case 3:
      r = p, g = q, b = v;
      break;
    case 4:
      r = t, g = p, b = v;
      break;
    case 5:
      r = v, g = p, b = q;
      break;
    default:
      break;
  }
  return {std::uint8_t(r * 255), std::uint8_t(g * 255), std::uint8_t(b * 255)};
}

Image side_by_side(const Image& a, const Image& b, int gap, Rgb8 background) {
  Image out(a.width + gap + b.width, std::max(a.height, b.height), background);
  for (int y = 0; y < a.height; ++y) {
    for (int x = 0; x < a.width; ++x) out.at(x, y) = a.at(x, y);
  }
  for (int y = 0; y < b.height; ++y) {
    for (int x = 0; x < b.width; ++x) out.at(a.width + gap + x, y) = b.at(x, y);
  }
  return out;
}

}  // namespace scanmesh::render

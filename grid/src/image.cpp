#include "scanmesh/grid/image.hpp"

#include <png.h>

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <csetjmp>

#include "scanmesh/grid/atomic_file.hpp"
#include "scanmesh/grid/error.hpp"

namespace scanmesh {

Image::Image(int w, int h, Rgb8 fill) : width(w), height(h) {
  if (w < 0 || h < 0 || std::int64_t(w) * h > (std::int64_t(1) << 28))
    throw ArgumentError(fmt::format("image size {} x {} out of range", w, h));
  pixels.assign(std::size_t(w) * std::size_t(h), fill);
}

// ---------------------------------------------------------------------------------------------------
// PNG through libpng. libpng reports errors by longjmp; every libpng call below sits in a function whose
// locals are trivially destructible between setjmp and the calls, as libpng requires.

namespace {

struct PngWriteState {
  std::vector<std::uint8_t> bytes;
};

void png_write_to_vector(png_structp png, png_bytep data, png_size_t n) {
  auto* s = static_cast<PngWriteState*>(png_get_io_ptr(png));
  s->bytes.insert(s->bytes.end(), data, data + n);
}

bool encode_png(const Image& img, PngWriteState& state, std::vector<png_bytep>& rows) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &state, png_write_to_vector, nullptr);
  png_set_IHDR(png, info, png_uint_32(img.width), png_uint_32(img.height), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_write_info(png, info);
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

struct PngReadState {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t pos = 0;
};

void png_read_from_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<PngReadState*>(png_get_io_ptr(png));
  if (n > s->size - s->pos) png_error(png, "truncated PNG data");
  std::copy_n(s->data + s->pos, n, out);
  s->pos += n;
}

void png_error_to_text(png_structp png, png_const_charp msg) {
  auto* text = static_cast<std::array<char, 256>*>(png_get_error_ptr(png));
  std::snprintf(text->data(), text->size(), "%s", msg);
  png_longjmp(png, 1);
}

void png_warning_ignored(png_structp, png_const_charp) {}

// Textures and pictures larger than this are refused before any pixel memory is taken (192 MiB at most).
constexpr png_uint_32 kMaxPngSide = 8192;

// Returns an empty string on success, else the problem. `out` receives the pixels.
bool decode_png(PngReadState& state, Image& out, std::vector<std::uint8_t>& buffer,
                std::vector<png_bytep>& rows, std::array<char, 256>& error) {
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, png_error_to_text, png_warning_ignored);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, &state, png_read_from_memory);
  png_set_user_limits(png, kMaxPngSide, kMaxPngSide);
  png_set_chunk_malloc_max(png, 8u << 20);
  png_read_info(png, info);
  png_set_expand(png);
  png_set_strip_16(png);
  png_set_strip_alpha(png);
  png_set_gray_to_rgb(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  if (png_get_rowbytes(png, info) != std::size_t(w) * 3)
    png_error(png, "unexpected pixel layout after conversion to RGB");
  buffer.resize(std::size_t(w) * h * 3);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = buffer.data() + std::size_t(y) * w * 3;
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  out.width = int(w);
  out.height = int(h);
  return true;
}

}  // namespace

std::vector<std::uint8_t> encode_png_bytes(const Image& img) {
  if (img.width <= 0 || img.height <= 0 ||
      img.pixels.size() != std::size_t(img.width) * std::size_t(img.height)) {
    throw ArgumentError(fmt::format("encode_png_bytes: a {} x {} image with {} pixels cannot be encoded",
                                    img.width, img.height, img.pixels.size()));
  }
  std::vector<png_bytep> rows(std::size_t(img.height));
  std::vector<std::uint8_t> raw(img.pixels.size() * 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    raw[3 * i] = img.pixels[i].r;
    raw[3 * i + 1] = img.pixels[i].g;
    raw[3 * i + 2] = img.pixels[i].b;
  }
  for (int y = 0; y < img.height; ++y) rows[std::size_t(y)] = raw.data() + std::size_t(y) * img.width * 3;
  PngWriteState state;
  if (!encode_png(img, state, rows)) throw Error("encode_png_bytes: libpng could not encode the image");
  return std::move(state.bytes);
}

void write_png(const Image& img, const std::filesystem::path& path) {
  if (img.width <= 0 || img.height <= 0) throw FileError(path, "cannot write an empty image");
  std::vector<std::uint8_t> bytes;
  try {
    bytes = encode_png_bytes(img);
  } catch (const Error&) {
    throw FileError(path, "PNG encoding failed");
  }
  atomic_write_file(path, bytes);
}

Image decode_png_bytes(std::span<const std::uint8_t> bytes, const std::filesystem::path& source) {
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0)
    throw FileError(source, "not a PNG file (signature missing)");
  PngReadState state{bytes.data(), bytes.size()};
  Image img;
  std::vector<std::uint8_t> buffer;
  std::vector<png_bytep> rows;
  std::array<char, 256> error{};
  if (!decode_png(state, img, buffer, rows, error)) {
    throw FileError(source, std::string("unreadable PNG: ") + (error[0] ? error.data() : "libpng failed"));
  }
  img.pixels.resize(std::size_t(img.width) * img.height);
  for (std::size_t i = 0; i < img.pixels.size(); ++i)
    img.pixels[i] = Rgb8{buffer[3 * i], buffer[3 * i + 1], buffer[3 * i + 2]};
  return img;
}

Image read_png(const std::filesystem::path& path) {
  return decode_png_bytes(read_file_bytes(path, 256u << 20), path);
}

// ---------------------------------------------------------------------------------------------------
// Pictures of grids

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

}  // namespace scanmesh

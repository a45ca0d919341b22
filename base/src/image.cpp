#include "scanmesh/base/image.hpp"

#include <png.h>

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <csetjmp>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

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

}  // namespace scanmesh

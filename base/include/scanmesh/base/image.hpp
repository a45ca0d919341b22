#pragma once
// RGB images and their PNG codec (libpng): what every picture the product writes is made of, and how the
// figure loader reads textures.
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "scanmesh/base/rgb.hpp"

namespace scanmesh {

/// Row-major 8-bit RGB image; row 0 is the top.
struct Image {
  int width = 0, height = 0;
  std::vector<Rgb8> pixels;
  Image() = default;
  /// Throws ArgumentError for a negative size or more than 2^28 pixels.
  Image(int w, int h, Rgb8 fill = {});
  Rgb8& at(int x, int y) { return pixels[std::size_t(y) * width + x]; }
  const Rgb8& at(int x, int y) const { return pixels[std::size_t(y) * width + x]; }
};

/// Writes a PNG atomically. Throws FileError on failure.
void write_png(const Image& image, const std::filesystem::path& path);
/// The image as PNG bytes (8-bit RGB), for embedding in other files. Throws ArgumentError for an empty
/// image or one whose pixel count does not match its size.
std::vector<std::uint8_t> encode_png_bytes(const Image& image);
/// Reads an 8-bit RGB or RGBA PNG (alpha dropped). Throws FileError naming the file and the problem.
Image read_png(const std::filesystem::path& path);
/// Decodes PNG bytes; `source` names the input in errors.
Image decode_png_bytes(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);

}  // namespace scanmesh

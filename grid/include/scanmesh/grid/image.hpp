#pragma once
// RGB images for the pictures the product writes (previews, region maps, quality overlays), and PNG output.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

/// Row-major 8-bit RGB image; row 0 is the top.
struct Image {
  int width = 0, height = 0;
  std::vector<Rgb8> pixels;
  Image() = default;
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

/// A perceptually ordered colour map (viridis-like), t in [0, 1] (clamped).
Rgb8 colormap(double t);

/// The texture as an image, highest row of the grid at the top.
Image texture_image(const ScanGrid& grid);
/// Radius as colour (near = dark, far = bright over the grid's radius range), void in grey, highest row at
/// the top, shaded by the surface slope so relief is readable.
Image depth_image(const ScanGrid& grid);
/// Draws the lines over a picture of the grid they refer to (any picture size; coordinates are scaled),
/// wrapping around the angle seam, `thickness` pixels wide.
void draw_line_set(Image& image, const LineSet& lines, Rgb8 colour, int thickness = 1);
/// Writes `text` (digits, A-Z, '-', '.', ' ') with a built-in 5 x 7 pixel font, `scale` pixels per font
/// pixel, top-left corner at (x, y), with a one-pixel dark outline so it reads on any background.
void draw_text(Image& image, int x, int y, const std::string& text, Rgb8 colour, int scale = 1);
/// A distinct, readable colour for index i (golden-ratio hue steps).
Rgb8 distinct_colour(int i);
/// Images side by side with a gap.
Image side_by_side(const Image& left, const Image& right, int gap = 8, Rgb8 background = {32, 32, 32});

}  // namespace scanmesh

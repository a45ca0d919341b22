#pragma once
// Pictures of a scan grid for the operator: its texture, its depth, animation lines over either.
#include "scanmesh/base/image.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::render {

/// The texture as an image, one pixel per cell, highest row of the grid at the top.
Image texture_image(const ScanGrid& grid);
/// Radius as colour (near = dark, far = bright over the grid's radius range), void in grey, highest row at
/// the top, shaded by the surface slope so relief is readable.
Image depth_image(const ScanGrid& grid);
/// Draws the lines over a picture of the grid they refer to (any picture size; coordinates are scaled),
/// wrapping around the angle seam, `thickness` pixels wide.
void draw_line_set(Image& image, const LineSet& lines, Rgb8 colour, int thickness = 1);

}  // namespace scanmesh::render

#pragma once
// Drawing on images: the shared colour map, a small bitmap font, distinct region colours, compositing.
#include <string>

#include "scanmesh/base/image.hpp"

namespace scanmesh::render {

/// A perceptually ordered colour map (viridis-like), t in [0, 1] (clamped; NaN gives the colour of 0).
Rgb8 colormap(double t);
/// Writes `text` (digits, A-Z, '-', '.', ' ') with a built-in 5 x 7 pixel font, `scale` pixels per font
/// pixel, top-left corner at (x, y), with a one-pixel dark outline so it reads on any background.
void draw_text(Image& image, int x, int y, const std::string& text, Rgb8 colour, int scale = 1);
/// A distinct, readable colour for index i (golden-ratio hue steps).
Rgb8 distinct_colour(int i);
/// Images side by side with a gap.
Image side_by_side(const Image& left, const Image& right, int gap = 8, Rgb8 background = {32, 32, 32});

}  // namespace scanmesh::render

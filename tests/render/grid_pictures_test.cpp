#include "scanmesh/render/grid_pictures.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "scanmesh/render/draw.hpp"

namespace scanmesh::render {
namespace {

TEST(GridPictures, ColormapIsOrderedAndClamped) {
  EXPECT_EQ(colormap(-1.0), colormap(0.0));
  EXPECT_EQ(colormap(2.0), colormap(1.0));
  EXPECT_EQ(colormap(NAN), colormap(0.0));
  // Brightness rises monotonically along the map.
  double last = -1;
  for (int i = 0; i <= 20; ++i) {
    const Rgb8 c = colormap(i / 20.0);
    const double lum = 0.3 * c.r + 0.59 * c.g + 0.11 * c.b;
    EXPECT_GT(lum, last);
    last = lum;
  }
}

TEST(GridPictures, DepthAndTexturePicturesAreUpright) {
  ScanGrid g(4, 3);
  g.set_radius(0, 2, 10.0f);  // top row of the grid
  g.set_radius(1, 0, 20.0f);  // bottom row
  g.set_texture(0, 2, Rgb8{255, 0, 0});
  const Image t = texture_image(g);
  EXPECT_EQ(t.at(0, 0), (Rgb8{255, 0, 0}));  // highest grid row at the top of the picture
  const Image d = depth_image(g);
  EXPECT_EQ(d.at(0, 0), colormap(0.0));
  EXPECT_EQ(d.at(1, 2), colormap(1.0));
  EXPECT_EQ(d.at(2, 1), (Rgb8{96, 96, 96}));  // void
  const Image both = side_by_side(d, t, 2);
  EXPECT_EQ(both.width, 10);
  EXPECT_EQ(both.at(6, 0), (Rgb8{255, 0, 0}));
}

}  // namespace
}  // namespace scanmesh::render

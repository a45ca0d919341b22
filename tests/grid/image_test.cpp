#include "scanmesh/grid/image.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "scanmesh/grid/atomic_file.hpp"
#include "scanmesh/grid/error.hpp"
#include "test_grids.hpp"

namespace scanmesh {
namespace {

TEST(Image, PngRoundTrip) {
  Image img(7, 5);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x)
      img.at(x, y) = Rgb8{std::uint8_t(x * 30), std::uint8_t(y * 50), std::uint8_t(x + y)};
  }
  const auto dir = testing::temp_dir("png");
  write_png(img, dir / "a.png");
  const Image back = read_png(dir / "a.png");
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.pixels, img.pixels);
}

TEST(Image, RejectsBrokenPng) {
  const auto dir = testing::temp_dir("png-bad");
  Image img(16, 16, Rgb8{1, 2, 3});
  write_png(img, dir / "a.png");
  auto bytes = read_file_bytes(dir / "a.png", 1 << 20);
  bytes.resize(bytes.size() / 2);
  try {
    decode_png_bytes(bytes, "half.png");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("half.png: unreadable PNG"), std::string::npos) << e.what();
  }
  EXPECT_THROW(decode_png_bytes(std::vector<std::uint8_t>{1, 2, 3}, "x.png"), FileError);
}

TEST(Image, ColormapIsOrderedAndClamped) {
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

TEST(Image, DepthAndTexturePicturesAreUpright) {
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
}  // namespace scanmesh

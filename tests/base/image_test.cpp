#include "scanmesh/base/image.hpp"

#include <gtest/gtest.h>

#include "base/test_files.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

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

}  // namespace
}  // namespace scanmesh

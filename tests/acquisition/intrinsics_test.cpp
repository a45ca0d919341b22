// The camera-intrinsics stage on the real chessboard photos (../shared/data/chessboard-9x6, 13 photos of a
// 9 x 6 board with 25 mm squares taken by a camera with barrel distortion), and its verdicts on sets
// that must not calibrate.
#include "scanmesh/acquisition/intrinsics.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "scanmesh/acquisition/photo.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::acquisition {
namespace {

namespace fs = std::filesystem;

const fs::path kPhotos = fs::path(SCANMESH_SOURCE_DIR) / "../shared/data/chessboard-9x6";

std::vector<NamedPhoto> real_photos() {
  std::vector<NamedPhoto> photos;
  for (const auto& file : list_photos(kPhotos))
    photos.push_back({file.filename().string(), load_photo(file)});
  return photos;
}

TEST(Intrinsics, TheRealPhotosCalibrateWithASubpixelResidual) {
  ASSERT_TRUE(fs::is_directory(kPhotos)) << kPhotos << " is missing";
  const auto photos = real_photos();
  ASSERT_EQ(photos.size(), 13u);
  const IntrinsicsReport r = calibrate_intrinsics(photos, ChessboardPattern::parse("9x6", 25));
  std::printf("  fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f rms %.3f px, %d views, verdict %s\n",
              r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy, r.camera.distortion[0],
              r.camera.distortion[1], r.rms_px, r.views_used, std::string(to_string(r.verdict)).c_str());
  EXPECT_EQ(r.views_used, 13);
  EXPECT_LT(r.rms_px, 0.4);
  // A 640 x 480 camera with a ~60 degree field: the principal point near the centre, square pixels, and
  // the barrel distortion the photos show (k1 clearly negative).
  EXPECT_NEAR(r.camera.fx, r.camera.fy, 0.01 * r.camera.fx);
  EXPECT_GT(r.camera.fx, 500);
  EXPECT_LT(r.camera.fx, 560);
  EXPECT_NEAR(r.camera.cx, 320, 40);
  EXPECT_NEAR(r.camera.cy, 240, 40);
  EXPECT_LT(r.camera.distortion[0], -0.1);
  EXPECT_NE(r.verdict, Verdict::failed);
  for (const auto& v : r.views) EXPECT_EQ(v.corners.size(), 54u) << v.name;
}

TEST(Intrinsics, DarkPhotosFailAndSayRaiseTheExposure) {
  auto photos = real_photos();
  photos.resize(4);
  // Underexposed by 6 stops, with the sensor's noise now as large as the signal.
  std::uint32_t noise = 12345;
  for (auto& p : photos)
    for (auto& px : p.image.pixels) {
      noise = noise * 1664525u + 1013904223u;
      const auto v = std::uint8_t(px.r / 64 + (noise >> 29));
      px = {v, v, v};
    }
  const IntrinsicsReport r = calibrate_intrinsics(photos, ChessboardPattern::parse("9x6", 25));
  for (const auto& reason : r.reasons) std::printf("  reason: %s\n", reason.c_str());
  ASSERT_EQ(r.verdict, Verdict::failed);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons.front().find("corners found in"), std::string::npos) << r.reasons.front();
  EXPECT_NE(r.reasons.front().find("too dark"), std::string::npos) << r.reasons.front();
  EXPECT_NE(r.reasons.front().find("raise the exposure"), std::string::npos) << r.reasons.front();
}

TEST(Intrinsics, AWrongPatternFindsNoBoardAndNamesTheCount) {
  auto photos = real_photos();
  photos.resize(4);
  const IntrinsicsReport r = calibrate_intrinsics(photos, ChessboardPattern::parse("7x7", 25));
  EXPECT_EQ(r.verdict, Verdict::failed);
  EXPECT_EQ(r.views_used, 0);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_EQ(
      r.reasons.front(),
      "corners found in 0 of 4 views (at least 3 are needed): no 7 x 7 board found: show the whole board, "
      "flat, with a margin around it, and check that 7 x 7 counts its inner corners");
}

TEST(Intrinsics, AWrongSquareSizeScalesNothingInPixels) {
  // The square size sets the board's scale, which the intrinsics do not see: the same camera results.
  auto photos = real_photos();
  photos.resize(6);
  const auto a = calibrate_intrinsics(photos, ChessboardPattern::parse("9x6", 25));
  const auto b = calibrate_intrinsics(photos, ChessboardPattern::parse("9x6", 30));
  EXPECT_NEAR(a.camera.fx, b.camera.fx, 1e-3 * a.camera.fx);
}

TEST(Intrinsics, FewViewsAreMarginalWithWhatToDo) {
  auto photos = real_photos();
  photos.resize(5);
  const IntrinsicsReport r = calibrate_intrinsics(photos, ChessboardPattern::parse("9x6", 25));
  EXPECT_EQ(r.verdict, Verdict::marginal);
  bool said = false;
  for (const auto& reason : r.reasons) said = said || reason.find("only 5 usable views: take 10 to 20") == 0;
  EXPECT_TRUE(said);
}

TEST(Intrinsics, BadSetsAreRefusedBeforeAnyWork) {
  EXPECT_THROW(calibrate_intrinsics({}, ChessboardPattern{}), ArgumentError);
  auto photos = real_photos();
  photos[3].image = Image(320, 240);
  try {
    calibrate_intrinsics(photos, ChessboardPattern{});
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(
        e.what(),
        "left04.jpg is 320 x 240, but left01.jpg is 640 x 480: calibrate one camera setting at a time");
  }
  EXPECT_THROW(ChessboardPattern::parse("9by6", 25), ArgumentError);
  EXPECT_THROW(ChessboardPattern::parse("9x1", 25), ArgumentError);
  EXPECT_THROW(ChessboardPattern::parse("9x6", 0), ArgumentError);
  EXPECT_THROW(ChessboardPattern::parse("9x6x2", 25), ArgumentError);
}

TEST(Intrinsics, ThePictureShowsEveryView) {
  auto photos = real_photos();
  photos.resize(5);
  const IntrinsicsReport r = calibrate_intrinsics(photos, ChessboardPattern::parse("9x6", 25));
  const Image sheet = intrinsics_picture(photos, r);
  EXPECT_EQ(sheet.width, 4 * 324);
  EXPECT_EQ(sheet.height, 2 * (240 + 4) + 64);
}

TEST(Photo, HostileOrWrongFilesAreRefusedByName) {
  const fs::path dir = fs::temp_directory_path() / "scanmesh-photo-test";
  fs::create_directories(dir);
  const auto write = [&](const char* name, std::vector<std::uint8_t> bytes) {
    const fs::path p = dir / name;
    std::FILE* f = std::fopen(p.c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
    return p;
  };
  const auto expect_error = [](const fs::path& p, const std::string& problem) {
    try {
      load_photo(p);
      ADD_FAILURE() << p;
    } catch (const FileError& e) {
      EXPECT_EQ(e.problem(), problem);
    }
  };
  expect_error(write("text.png", {'h', 'e', 'l', 'l', 'o'}), "not a PNG or JPEG photo");
  // A PNG header claiming 100000 x 100000 pixels: refused before any decoding.
  std::vector<std::uint8_t> huge = {0x89, 'P',  'N',  'G',  0x0d, 0x0a, 0x1a, 0x0a, 0,    0,
                                    0,    13,   'I',  'H',  'D',  'R',  0x00, 0x01, 0x86, 0xa0,
                                    0x00, 0x01, 0x86, 0xa0, 8,    2,    0,    0,    0};
  expect_error(write("huge.png", huge),
               "100000 x 100000 pixels is more than the 64 megapixels a photo may have");
  // Sides whose product overflows 64 bits (found by fuzzing): refused the same way.
  for (std::size_t i = 16; i < 24; ++i) huge[i] = 0xbc;
  expect_error(write("overflow.png", huge),
               "3166485692 x 3166485692 pixels is more than the 64 megapixels a photo may have");
  std::vector<std::uint8_t> truncated = {0xff, 0xd8, 0xff, 0xc0, 0x00, 0x11, 0x08, 0x01, 0xe0, 0x02, 0x80};
  expect_error(write("truncated.jpg", truncated), "cannot be decoded as an image");
  EXPECT_THROW(load_photo(dir / "missing.jpg"), FileError);
  EXPECT_THROW(list_photos(dir / "missing"), FileError);
  const Image real = load_photo(kPhotos / "left01.jpg");
  EXPECT_EQ(real.width, 640);
  EXPECT_EQ(real.height, 480);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanmesh::acquisition

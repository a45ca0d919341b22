// `scanmesh peaks` and `scanmesh calibrate intrinsics` as an operator runs them: on a colour photo of a
// stripe (rendered, so its centres are known) and on the real chessboard photos.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/sim/camera_sensor.hpp"
#include "scanmesh/ui/cli.hpp"
#include "ui/cli_run.hpp"

namespace scanmesh::ui {
namespace {

namespace fs = std::filesystem;
using testing::run;

struct Scratch {
  fs::path dir = fs::temp_directory_path() / ("scanmesh-acq-cli-" + std::to_string(::getpid()));
  Scratch() { fs::create_directories(dir); }
  ~Scratch() { fs::remove_all(dir); }
};

/// A colour photo of a green stripe over a grey scene, and the same without the laser.
std::vector<double> write_stripe_photos(const fs::path& on, const fs::path& off) {
  sim::StripeScene scene = sim::wandering_stripe(400, 300, 5);
  for (int y = 200; y < 230; ++y) scene.centre_x[std::size_t(y)] = std::nan("");
  const auto frames = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, 5);
  Image a(400, 300), b(400, 300);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    const std::uint8_t ambient = frames.off[i];
    a.pixels[i] = {ambient, frames.on[i], ambient};
    b.pixels[i] = {ambient, ambient, ambient};
  }
  write_png(a, on);
  write_png(b, off);
  return scene.centre_x;
}

TEST(PeaksCli, APhotoGivesItsCentresAndWhyRowsHaveNone) {
  Scratch s;
  const auto truth = write_stripe_photos(s.dir / "on.png", s.dir / "off.png");
  const auto r = run({"peaks", (s.dir / "on.png").string(), "--off", (s.dir / "off.png").string(), "--json",
                      "-o", (s.dir / "overlay.png").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["channel"], "green");
  EXPECT_EQ(doc["counts"]["found"], 270);
  EXPECT_EQ(doc["counts"]["weak"], 30);
  double worst = 0;
  for (const auto& row : doc["rows"]) {
    const int y = row["y"];
    if (y >= 200 && y < 230) {
      EXPECT_EQ(row["status"], "weak") << y;
      EXPECT_FALSE(row.contains("x"));
    } else {
      ASSERT_EQ(row["status"], "found") << y;
      worst = std::max(worst, std::abs(row["x"].get<double>() - truth[std::size_t(y)]));
    }
  }
  EXPECT_LT(worst, 0.15);
  const Image overlay = read_png(s.dir / "overlay.png");
  EXPECT_EQ(overlay.width, 400);
  EXPECT_EQ(overlay.height, 300);
}

TEST(PeaksCli, TheTableSaysWhatWasFoundAndWhereThePictureIs) {
  Scratch s;
  write_stripe_photos(s.dir / "on.png", s.dir / "off.png");
  const auto r = run({"peaks", (s.dir / "on.png").string(), "-o", (s.dir / "o.png").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("stripe found in 270 of 300 rows"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("wrote " + (s.dir / "o.png").string()), std::string::npos) << r.out;
}

TEST(PeaksCli, BadInputsSayWhatIsWrong) {
  Scratch s;
  write_stripe_photos(s.dir / "on.png", s.dir / "off.png");
  write_png(Image(10, 10), s.dir / "small.png");
  auto r = run({"peaks", (s.dir / "on.png").string(), "--off", (s.dir / "small.png").string()});
  EXPECT_EQ(r.code, kExitInput);
  EXPECT_NE(r.err.find("small.png: is 10 x 10, but the laser-on photo"), std::string::npos) << r.err;
  r = run({"peaks", (s.dir / "missing.png").string()});
  EXPECT_EQ(r.code, kExitInput);
  r = run({"peaks", (s.dir / "on.png").string(), "--channel", "blue"});
  EXPECT_EQ(r.code, kExitUsage);
}

const fs::path kPhotos = fs::path(SCANMESH_SOURCE_DIR) / "../shared/data/chessboard-9x6";

TEST(CalibrateCli, TheRealPhotosGiveACameraFileAndAPicture) {
  Scratch s;
  const fs::path out = s.dir / "camera.json";
  const auto r = run({"calibrate", "intrinsics", "--images", kPhotos.string(), "--pattern", "9x6", "--square",
                      "25", "-o", out.string(), "--json"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["views_used"], 13);
  EXPECT_LT(doc["rms_px"].get<double>(), 0.4);
  EXPECT_NE(doc["verdict"], "failed");
  const auto file = acquisition::load_calibration(out);
  ASSERT_TRUE(file.camera);
  EXPECT_DOUBLE_EQ(file.camera->intrinsics.fx, doc["camera"]["fx"].get<double>());
  EXPECT_TRUE(fs::exists(s.dir / "camera.png"));
}

TEST(CalibrateCli, AFolderThatDoesNotCalibrateExitsThreeWithTheReasonAndWritesNoFile) {
  Scratch s;
  fs::create_directories(s.dir / "photos");
  for (const char* name : {"left01.jpg", "left02.jpg", "left03.jpg", "left04.jpg"})
    fs::copy_file(kPhotos / name, s.dir / "photos" / name);
  const fs::path out = s.dir / "camera.json";
  const auto r = run({"calibrate", "intrinsics", "--images", (s.dir / "photos").string(), "--pattern", "7x7",
                      "--square", "25", "-o", out.string()});
  EXPECT_EQ(r.code, kExitInput);
  EXPECT_NE(r.out.find("verdict: failed"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("the photos do not calibrate: corners found in 0 of 4 views"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::exists(s.dir / "camera.png")) << "the picture shows what was (not) found";
  fs::create_directories(s.dir / "empty");
  const auto empty = run({"calibrate", "intrinsics", "--images", (s.dir / "empty").string(), "--pattern",
                          "9x6", "--square", "25", "-o", out.string()});
  EXPECT_EQ(empty.code, kExitInput);
  EXPECT_NE(empty.err.find("holds no PNG or JPEG photos"), std::string::npos) << empty.err;
  const auto bad =
      run({"calibrate", "intrinsics", "--images", kPhotos.string(), "--pattern", "9-6", "--square", "25"});
  EXPECT_EQ(bad.code, kExitUsage);
  EXPECT_NE(bad.err.find("pattern \"9-6\" is not COLSxROWS"), std::string::npos) << bad.err;
}

TEST(AcquisitionCli, OutputsNeverReplaceInputsDevicesOrLandAmongThePhotos) {
  Scratch s;
  write_stripe_photos(s.dir / "on.png", s.dir / "off.png");
  const auto before = fs::file_size(s.dir / "on.png");
  auto r = run({"peaks", (s.dir / "on.png").string(), "-o", (s.dir / "on.png").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("would overwrite an input photo"), std::string::npos) << r.err;
  EXPECT_EQ(fs::file_size(s.dir / "on.png"), before);
  r = run({"peaks", (s.dir / "on.png").string(), "-o", "/dev/null"});
  EXPECT_EQ(r.code, kExitInput) << r.err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  r = run({"peaks", (s.dir / "on.png").string(), "--off", ""});
  EXPECT_EQ(r.code, kExitUsage) << r.err;

  fs::create_directories(s.dir / "photos");
  for (const char* name : {"left01.jpg", "left02.jpg", "left03.jpg"})
    fs::copy_file(kPhotos / name, s.dir / "photos" / name);
  r = run({"calibrate", "intrinsics", "--images", (s.dir / "photos").string(), "--pattern", "9x6", "--square",
           "25", "-o", (s.dir / "photos" / "cal.json").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("is in the photo folder"), std::string::npos) << r.err;
  // Nor through a link to a file among them.
  fs::create_symlink("photos/sheet.png", s.dir / "sheet-link.png");
  r = run({"calibrate", "intrinsics", "--images", (s.dir / "photos").string(), "--pattern", "9x6", "--square",
           "25", "-o", (s.dir / "c.json").string(), "--picture", (s.dir / "sheet-link.png").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("sheet-link.png is in the photo folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "photos" / "sheet.png"));
  r = run({"calibrate", "intrinsics", "--images", (s.dir / "photos").string(), "--pattern", "9x6", "--square",
           "25", "-o", (s.dir / "c.json").string(), "--picture", (s.dir / "c.json").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  r = run({"calibrate", "intrinsics", "--images", (s.dir / "photos").string(), "--pattern", "2x2", "--square",
           "25"});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("must be 3..64"), std::string::npos) << r.err;
  // A photo of another size is named, as the file it is.
  write_png(Image(64, 48), s.dir / "photos" / "left99.png");
  r = run({"calibrate", "intrinsics", "--images", (s.dir / "photos").string(), "--pattern", "9x6", "--square",
           "25", "-o", (s.dir / "c.json").string()});
  EXPECT_EQ(r.code, kExitInput) << r.err;
  EXPECT_NE(r.err.find("left99.png: is 64 x 48, but left01.jpg is 640 x 480"), std::string::npos) << r.err;
}

TEST(AcquisitionCli, NamesThatAreNotUtf8StillGiveJson) {
  Scratch s;
  const fs::path odd = s.dir / "bad\xff\x01name.png";
  write_stripe_photos(odd, s.dir / "off.png");
  const auto r = run({"peaks", odd.string(), "--json", "-o", (s.dir / "o.png").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["counts"]["found"], 270);
}

/// `calibrate validate`'s own mistakes are refused, naming the option, before anything moves.
TEST(AcquisitionCli, ValidateRefusesAnUnknownReferenceAndColumnsThatDoNotDivideTheTurn) {
  Scratch s;
  auto r = run({"calibrate", "validate", "--reference", "teapot", "-o", (s.dir / "v").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("unknown reference object 'teapot'; the appliance's are calibration-cylinder, "
                       "calibration-sphere"),
            std::string::npos)
      << r.err;
  r = run({"calibrate", "validate", "--columns", "100", "-o", (s.dir / "v").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("100 columns: use 32, 64, 128, 256 or 512"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "v")) << "nothing was written";
  // A missing calibration: said before the scanner moves.
  r = run({"calibrate", "validate", "--calibration", (s.dir / "none.json").string(), "-o",
           (s.dir / "v").string()});
  EXPECT_EQ(r.code, kExitInput) << r.err;
  EXPECT_NE(r.err.find("none.json: does not exist: calibrate the scanner first"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "v")) << "nothing was written";
}

TEST(AcquisitionCli, OneStageAgainNeedsAWholeCalibrationToKeepTheOthersFrom) {
  Scratch s;
  const fs::path out = s.dir / "calibration.json";
  auto r = run({"calibrate", "laser", "-o", out.string()});
  EXPECT_EQ(r.code, kExitInput) << r.err;
  EXPECT_NE(r.err.find("calibration.json: does not exist: a run of single stages keeps the others from a "
                       "calibration of this scanner"),
            std::string::npos)
      << r.err;
  // A camera-only file (from photographs) has no geometry stages to keep.
  ASSERT_EQ(run({"calibrate", "intrinsics", "--images", kPhotos.string(), "--pattern", "9x6", "--square",
                 "25", "-o", (s.dir / "camera.json").string()})
                .code,
            kExitOk);
  r = run({"calibrate", "turntable", "--calibration", (s.dir / "camera.json").string(), "-o", out.string()});
  // An unusable calibration is a file problem, as everywhere else (docs/cli.md).
  EXPECT_EQ(r.code, kExitInput) << r.err;
  EXPECT_NE(r.err.find("camera.json: the calibration has the camera only, not the laser, turntable and "
                       "carriage: run scanmesh calibrate all"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out)) << "nothing was written";
  EXPECT_EQ(run({"calibrate", "camera"}).code, kExitUsage);
}

/// An option given empty (an unset variable in a script) is refused on every verb, in both spellings,
/// and never takes the next word for its value.
TEST(AcquisitionCli, AnEmptyOptionValueIsRefusedAndNeverTakesTheNextWord) {
  Scratch s;
  auto r = run({"device", "--config=", "status"});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_EQ(r.err,
            "scanmesh: error: --config= gives --config no value (an empty value names nothing; leave the "
            "option out instead)\n");
  r = run({"calibrate", "validate", "--config=", "--json"});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("--config= gives --config no value"), std::string::npos) << r.err;
  r = run({"sim", "serve", "--config", "", "--seconds", "1"});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("an empty path names no configuration"), std::string::npos) << r.err;
  r = run({"calibrate", "laser", "--calibration", "", "-o", (s.dir / "out.json").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("an empty path names no calibration"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "out.json"));
}

}  // namespace
}  // namespace scanmesh::ui

#include "scanmesh/grid/echo_file.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "scanmesh/base/error.hpp"
#include "test_grids.hpp"

namespace scanmesh {
namespace {

std::vector<std::uint8_t> bytes_of(const std::string& header, const std::vector<std::int16_t>& values) {
  std::vector<std::uint8_t> b(header.begin(), header.end());
  for (auto v : values) {
    b.push_back(std::uint8_t(std::uint16_t(v) >> 8));
    b.push_back(std::uint8_t(std::uint16_t(v) & 0xff));
  }
  return b;
}

std::string error_of(const std::vector<std::uint8_t>& bytes) {
  try {
    decode_echo(bytes, "old.echo");
  } catch (const FileError& e) {
    return e.what();
  }
  return "no error";
}

const std::string kHeader3x2 =
    "Cyberware Digitizer Data\nNAME=bust\nSPACE=CYLINDRICAL\nNLG=3\nNLT=2\nLGINCR=2094395\nLTINCR=700\n"
    "RSHIFT=2\nSMOOTHED\nDATA=\n";

TEST(EchoFile, ReadsAHandWrittenFileExactly) {
  // Longitude-major: (lg 0: lt 0, lt 1), (lg 1: ...), ...; radius um = value << RSHIFT.
  const ScanGrid g = decode_echo(bytes_of(kHeader3x2, {1000, 2000, -32768, 3000, 4000, 5}), "a.echo");
  ASSERT_EQ(g.n_angle(), 3);
  ASSERT_EQ(g.n_height(), 2);
  EXPECT_FLOAT_EQ(g.radius(0, 0), 4.0f);
  EXPECT_FLOAT_EQ(g.radius(0, 1), 8.0f);
  EXPECT_FALSE(g.valid(1, 0));
  EXPECT_FLOAT_EQ(g.radius(1, 1), 12.0f);
  EXPECT_FLOAT_EQ(g.radius(2, 0), 16.0f);
  EXPECT_FLOAT_EQ(g.radius(2, 1), 0.02f);
  EXPECT_DOUBLE_EQ(g.metadata().height_step_mm, 0.7);
  EXPECT_DOUBLE_EQ(g.metadata().angle_step_rad, 2 * std::numbers::pi / 3);
  EXPECT_EQ(g.metadata().device_id, "bust");
}

TEST(EchoFile, WindowKeysMaskTheOutside) {
  const std::string h =
      "Cyberware Digitizer "
      "Data\nNLG=3\nNLT=2\nLGINCR=2094395\nLTINCR=700\nLGMIN=1\nLGMAX=2\nLTMIN=1\nDATA=\n";
  const ScanGrid g = decode_echo(bytes_of(h, {1, 2, 3, 4, 5, 6}), "w.echo");
  EXPECT_FALSE(g.valid(0, 1));
  EXPECT_FALSE(g.valid(1, 0));
  EXPECT_TRUE(g.valid(1, 1));
  EXPECT_TRUE(g.valid(2, 1));
}

TEST(EchoFile, RoundTripWithinQuantization) {
  const ScanGrid g = testing::varied_grid(512, 64);
  const EchoExport e = encode_echo(g);
  const ScanGrid back = decode_echo(e.bytes, "rt.echo");
  ASSERT_EQ(back.n_angle(), g.n_angle());
  ASSERT_EQ(back.n_height(), g.n_height());
  // 140 mm needs RSHIFT 3: radii quantized to 8 um, so at most 4 um off.
  for (int iv = 0; iv < g.n_height(); ++iv) {
    for (int iu = 0; iu < g.n_angle(); ++iu) {
      ASSERT_EQ(back.valid(iu, iv), g.valid(iu, iv)) << iu << "," << iv;
      if (g.valid(iu, iv)) {
        ASSERT_NEAR(back.radius(iu, iv), g.radius(iu, iv), 0.00401);
      }
    }
  }
  EXPECT_DOUBLE_EQ(back.metadata().height_step_mm, 0.75);
  EXPECT_EQ(back.metadata().device_id, "sim:test");
  // Re-exporting the imported grid is bit-identical: quantization is idempotent.
  EXPECT_EQ(encode_echo(back).bytes, e.bytes);
}

TEST(EchoFile, ExportSaysWhatItLoses) {
  const EchoExport e = encode_echo(testing::varied_grid());
  auto has = [&](const std::string& word) {
    for (const auto& l : e.losses) {
      if (l.find(word) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(has("texture"));
  EXPECT_TRUE(has("radius precision"));
  EXPECT_TRUE(has("height origin"));
  EXPECT_TRUE(has("angle origin"));
  EXPECT_TRUE(has("calibration"));
  EXPECT_TRUE(has("notes"));
  // A grid Echo holds exactly loses nothing.
  GridMetadata m;
  ScanGrid exact(8, 4, m);
  exact.set_radius(1, 1, 8.0f);
  EXPECT_TRUE(encode_echo(exact).losses.empty());
}

TEST(EchoFile, RejectsBadFilesWithTheReason) {
  EXPECT_NE(error_of(bytes_of("Cyberware Data\nDATA=\n", {})).find("not an Echo file"), std::string::npos);
  EXPECT_NE(error_of(bytes_of(kHeader3x2, {1, 2, 3}))
                .find("truncated: NLG x NLT = 3 x 2 needs 12 data bytes, the file has 6"),
            std::string::npos);
  EXPECT_NE(error_of(bytes_of(kHeader3x2, {1, 2, 3, 4, 5, 6, 7})).find("2 unexpected bytes"),
            std::string::npos);
  EXPECT_NE(error_of(bytes_of("Cyberware Digitizer Data\nNLG=3\n", {})).find("truncated header"),
            std::string::npos);
  EXPECT_NE(
      error_of(bytes_of("Cyberware Digitizer Data\nNLG=3\nDATA=\n", {})).find("lacks the required key NLT"),
      std::string::npos);
  EXPECT_NE(error_of(bytes_of("Cyberware Digitizer Data\nNLG=99999999999\nNLT=2\nDATA=\n", {}))
                .find("NLG=99999999999 is outside"),
            std::string::npos);
  EXPECT_NE(
      error_of(bytes_of("Cyberware Digitizer Data\nNLG=x3\nDATA=\n", {})).find("NLG=x3 is not an integer"),
      std::string::npos);
  EXPECT_NE(
      error_of(bytes_of("Cyberware Digitizer Data\nNLG=3\nNLG=4\nDATA=\n", {})).find("key NLG given twice"),
      std::string::npos);
  EXPECT_NE(
      error_of(bytes_of("Cyberware Digitizer Data\nSPACE=CARTESIAN\nDATA=\n", {})).find("SPACE=CARTESIAN"),
      std::string::npos);
  const std::string half = "Cyberware Digitizer Data\nNLG=4\nNLT=2\nLGINCR=785398\nLTINCR=700\nDATA=\n";
  EXPECT_NE(error_of(bytes_of(half, std::vector<std::int16_t>(8, 1))).find("covers 180.0 degrees"),
            std::string::npos);
  std::string neg = kHeader3x2;
  EXPECT_NE(error_of(bytes_of(neg, {1, 2, -5, 4, 5, 6}))
                .find("negative radius value -5 at longitude 1, latitude 0"),
            std::string::npos);
  std::vector<std::uint8_t> bin = bytes_of("Cyberware Digitizer Data\nNAME=a\x01\nDATA=\n", {});
  EXPECT_NE(error_of(bin).find("non-printable"), std::string::npos);
  std::string endless = "Cyberware Digitizer Data\n" + std::string(70000, 'A');
  EXPECT_NE(error_of(bytes_of(endless, {})).find("no DATA= line in its first"), std::string::npos);
}

TEST(EchoFile, ExportKeepsItsHeaderReadable) {
  ScanGrid g(8, 4);
  g.set_radius(1, 1, 8.0f);
  g.metadata().device_id = "M\xc3\xbcller\nNLG=5";
  const EchoExport e = encode_echo(g);
  const ScanGrid back = decode_echo(e.bytes, "x.echo");
  EXPECT_EQ(back.metadata().device_id, "M__ller_NLG=5");
  EXPECT_EQ(back.n_angle(), 8);
  bool reported = false;
  for (const auto& l : e.losses) reported |= l.find("printable ASCII") != std::string::npos;
  EXPECT_TRUE(reported);
}

TEST(EchoFile, WhatEchoCannotHoldIsAFileErrorOnSave) {
  const auto dir = testing::temp_dir("echo-limits");
  GridMetadata m;
  m.height_step_mm = 1e-4;
  ScanGrid g(8, 4, m);
  try {
    save_echo(g, dir / "fine.echo");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("fine.echo: cannot be written as Echo: height step"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "fine.echo"));
}

TEST(EchoFile, LoadNamesTheFile) {
  const auto dir = testing::temp_dir("echo");
  const ScanGrid g = testing::varied_grid();
  const auto losses = save_echo(g, dir / "g.echo");
  EXPECT_FALSE(losses.empty());
  const ScanGrid back = load_echo(dir / "g.echo");
  EXPECT_EQ(back.n_angle(), g.n_angle());
  try {
    load_echo(dir / "nothing.echo");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing.echo"), std::string::npos);
  }
}

}  // namespace
}  // namespace scanmesh

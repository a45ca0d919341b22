#include "scanmesh/grid/scan_file.hpp"

#include <gtest/gtest.h>

#include <zlib.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "test_grids.hpp"

namespace scanmesh {
namespace {

using testing::temp_dir;
using testing::varied_grid;

std::string error_of(std::span<const std::uint8_t> bytes) {
  try {
    decode_scan(bytes, "bad.scan");
  } catch (const FileError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ScanFile, RoundTripIsLossless) {
  const ScanGrid g = varied_grid();
  const ScanGrid back = decode_scan(encode_scan(g), "mem");
  EXPECT_TRUE(back == g);
  EXPECT_EQ(back.metadata(), g.metadata());
  for (int iv = 0; iv < g.n_height(); ++iv) {
    for (int iu = 0; iu < g.n_angle(); ++iu) {
      ASSERT_EQ(back.valid(iu, iv), g.valid(iu, iv));
      if (g.valid(iu, iv)) {
        ASSERT_EQ(back.radius(iu, iv), g.radius(iu, iv));
      }  // bit-exact floats
    }
  }
}

TEST(ScanFile, SaveAndLoadThroughDisk) {
  const auto dir = temp_dir("scanfile");
  const ScanGrid g = varied_grid(512, 512);
  save_scan(g, dir / "a.scan");
  EXPECT_TRUE(load_scan(dir / "a.scan") == g);
  // No temporary left behind.
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
}

TEST(ScanFile, FailedSaveKeepsThePreviousFile) {
  const auto dir = temp_dir("scanfile-keep");
  const ScanGrid g = varied_grid();
  save_scan(g, dir / "a.scan");
  const auto before = read_file_bytes(dir / "a.scan", 1 << 24);
  // Saving into a folder that does not exist fails before touching anything.
  EXPECT_THROW(save_scan(g, dir / "missing" / "a.scan"), FileError);
  // Saving over a path that is a folder fails at the rename; the temporary is cleaned up.
  std::filesystem::create_directory(dir / "folder.scan");
  std::ofstream(dir / "folder.scan" / "keep") << "x";
  EXPECT_THROW(save_scan(g, dir / "folder.scan"), FileError);
  EXPECT_EQ(read_file_bytes(dir / "a.scan", 1 << 24), before);
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 2);
}

// A process killed at any moment while saving leaves the previous file or the new one, never a mix.
TEST(ScanFile, KilledMidSaveLeavesAWholeFile) {
  const auto dir = temp_dir("scanfile-crash");
  const ScanGrid old_grid = varied_grid(512, 512);
  ScanGrid new_grid = old_grid;
  new_grid.metadata().notes = "second version";
  save_scan(old_grid, dir / "a.scan");
  for (int round = 0; round < 6; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (;;) save_scan(round % 2 ? old_grid : new_grid, dir / "a.scan");  // until killed
    }
    ::usleep(useconds_t(3000 + 2500 * round));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    const ScanGrid back = load_scan(dir / "a.scan");
    EXPECT_TRUE(back == old_grid || back == new_grid) << "round " << round;
  }
  // The next save clears what the killed ones left behind.
  save_scan(new_grid, dir / "a.scan");
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
}

TEST(ScanFile, RejectsTruncationAtEveryLength) {
  const auto bytes = encode_scan(varied_grid(8, 6));
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::string e = error_of(std::span(bytes.data(), n));
    EXPECT_NE(e, "no error") << n;
    EXPECT_EQ(e.rfind("bad.scan: ", 0), 0u) << e;
  }
}

TEST(ScanFile, NamesTheProblem) {
  auto bytes = encode_scan(varied_grid(8, 6));
  EXPECT_NE(error_of(std::vector<std::uint8_t>{'h', 'e', 'l', 'l', 'o', 0, 0, 0, 0}).find("signature"),
            std::string::npos);
  auto v = bytes;
  v[8] = 2;
  EXPECT_NE(error_of(v).find("format version 2 is not supported"), std::string::npos);
  v = bytes;
  v[20] ^= 0x01;  // inside the header JSON
  EXPECT_NE(error_of(v).find("header checksum mismatch"), std::string::npos);
  v = bytes;
  v[v.size() - 40] ^= 0xff;  // inside the texture section
  EXPECT_NE(error_of(v).find("section \"TEXR\""), std::string::npos);
  v = bytes;
  v.push_back(0);
  EXPECT_NE(error_of(v).find("unexpected bytes after the END section"), std::string::npos);
}

// Builds a file around a hand-written header, with correctly sized and checksummed sections, to reach
// the checks behind the checksums.
std::vector<std::uint8_t> with_header(const std::string& header, std::size_t cells,
                                      std::uint64_t declared_radi) {
  ScanGrid g(8, 6);
  auto ok = encode_scan(g);
  std::vector<std::uint8_t> out(ok.begin(), ok.begin() + 12);
  auto u32 = [&](std::uint32_t x) {
    for (int i = 0; i < 4; ++i) out.push_back(std::uint8_t(x >> (8 * i)));
  };
  u32(std::uint32_t(header.size()));
  out.insert(out.end(), header.begin(), header.end());
  u32(std::uint32_t(crc32(0, reinterpret_cast<const Bytef*>(header.data()), uInt(header.size()))));
  out.insert(out.end(), {'R', 'A', 'D', 'I'});
  for (int i = 0; i < 8; ++i) out.push_back(std::uint8_t(declared_radi >> (8 * i)));
  std::vector<std::uint8_t> radi(cells * 4, 0);
  out.insert(out.end(), radi.begin(), radi.end());
  u32(std::uint32_t(crc32(0, radi.data(), uInt(radi.size()))));
  out.resize(out.size() + 1000, 0);  // room for the sections a grid this size needs, so the size check passes
  return out;
}

TEST(ScanFile, RejectsHostileHeaders) {
  const std::string good_tail =
      R"("angle_origin_rad":0,"angle_step_rad":0.7853981633974483,"height_origin_mm":0,"height_step_mm":0.5,"units":"mm",)"
      R"("device_id":"","calibration_id":"","capture_time":"","notes":"")";
  // A huge grid declared by a tiny file: refused from the sizes, never allocated from the header alone.
  auto e = error_of(with_header(R"({"n_angle":100000,"n_height":100000,)" + good_tail + "}", 48, 48 * 4));
  EXPECT_NE(e.find("n_angle = 100000 is outside"), std::string::npos) << e;
  e = error_of(with_header(R"({"n_angle":16384,"n_height":16384,)" + good_tail + "}", 48,
                           std::uint64_t(16384) * 16384 * 4));
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  e = error_of(with_header(R"({"n_angle":8,"n_height":6,"colour":1,)" + good_tail + "}", 48, 48 * 4));
  EXPECT_NE(e.find("unknown key \"colour\""), std::string::npos) << e;
  e = error_of(with_header(R"({"n_angle":8,"n_height":6,)" + good_tail + "}", 47, 47 * 4));
  EXPECT_NE(e.find("section \"RADI\" holds 188 bytes; the header's 8 x 6 grid needs 192"), std::string::npos)
      << e;
  e = error_of(with_header(R"({"n_angle":400,"n_height":400,)" + good_tail + "}", 48, 48 * 4));
  EXPECT_NE(e.find("truncated: a 400 x 400 grid needs 1280064 bytes after the header"), std::string::npos)
      << e;
  // Eight columns of 0.001 rad are not a cylinder; heights beyond a kilometre are not a scan.
  std::string partial = good_tail;
  partial.replace(partial.find("0.7853981633974483"), 18, "0.001");
  e = error_of(with_header(R"({"n_angle":8,"n_height":6,)" + partial + "}", 48, 48 * 4));
  EXPECT_NE(e.find("is not one full turn"), std::string::npos) << e;
  std::string far = good_tail;
  far.replace(far.find("\"height_origin_mm\":0"), 20, "\"height_origin_mm\":1e308");
  e = error_of(with_header(R"({"n_angle":8,"n_height":6,)" + far + "}", 48, 48 * 4));
  EXPECT_NE(e.find("reach beyond"), std::string::npos) << e;
  e = error_of(with_header("[1,2]", 48, 48 * 4));
  EXPECT_NE(e.find("not a JSON object"), std::string::npos) << e;
  e = error_of(with_header(R"({"n_angle":8,"n_height":6,)" + good_tail.substr(0, good_tail.size() - 11) + "}",
                           48, 48 * 4));
  EXPECT_NE(e.find("\"notes\" must be a string"), std::string::npos) << e;
}

TEST(ScanFile, RejectsValidCellWithoutRadius) {
  ScanGrid g(8, 6);
  g.set_radius(3, 2, 10.0f);
  auto bytes = encode_scan(g);
  // Find the RADI payload and poison cell (3, 2) with NaN, then fix its checksum.
  const std::string s(bytes.begin(), bytes.end());
  const std::size_t at = s.find("RADI") + 12;
  const std::size_t cell = at + 4 * (2 * 8 + 3);
  bytes[cell + 3] = 0x7f;
  bytes[cell + 2] = 0xc0;
  bytes[cell + 1] = 0;
  bytes[cell] = 0;
  const auto crc = std::uint32_t(crc32(0, bytes.data() + at, 48 * 4));
  for (int i = 0; i < 4; ++i) bytes[at + 48 * 4 + i] = std::uint8_t(crc >> (8 * i));
  EXPECT_NE(error_of(bytes).find("cell (3, 2) is marked valid but its radius nan"), std::string::npos)
      << error_of(bytes);
}

TEST(ScanFile, LoadNamesTheFile) {
  const auto dir = temp_dir("scanfile-names");
  std::ofstream(dir / "x.scan") << "not a scan";
  try {
    load_scan(dir / "x.scan");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "x.scan").string() + ": not a .scan file (signature missing)");
  }
  EXPECT_THROW(load_scan(dir / "absent.scan"), FileError);
  EXPECT_THROW(load_scan(dir), FileError);
}

}  // namespace
}  // namespace scanmesh

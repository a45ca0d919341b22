// The scan's journal on disk: what a crash leaves (a short last record, zeros) is cut off, damage in the
// middle is refused with nothing changed, and the records read back as written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "scanmesh/acquisition/scan_journal.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/section_file.hpp"

namespace scanmesh::acquisition {
namespace {

namespace fs = std::filesystem;

struct JournalFixture {
  fs::path dir, file;
  std::vector<std::uint64_t> record_ends;  // file size after each record
  JournalFixture() {
    dir = fs::temp_directory_path() / ("scanmesh-journal-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    file = dir / "x.scan.journal";
    JournalHeader h;
    h.plan.n_angle = 64;
    h.plan.carriage_mm = {70, 190};
    h.device = "head 1";
    h.calibration = "head 1 2026-12-24T00:00:00Z crc 01234567";
    JournalWriter w = JournalWriter::create(file, h);
    record_ends.push_back(fs::file_size(file));
    for (int k = 0; k < 5; ++k) {
      CapturedProfile p{0, k, 0.1 * k, 70, {}};
      for (int row = 0; row < 10; ++row) {
        ProfilePoint q;
        q.row = row, q.angle_rad = 0.1 * k, q.z_mm = row, q.r_mm = 60, q.point = {60, 0, double(row)};
        p.points.push_back(q);
      }
      w.append(p);
      w.flush();
      record_ends.push_back(fs::file_size(file));
    }
  }
  ~JournalFixture() { fs::remove_all(dir); }
  void flip(std::uint64_t at) const {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(std::streamoff(at));
    char c = 0;
    f.get(c);
    f.seekp(std::streamoff(at));
    f.put(char(c ^ 0x40));
  }
};

TEST(ScanJournal, RecordsReadBackAsWritten) {
  JournalFixture f;
  const JournalContents c = read_journal(f.file);
  EXPECT_FALSE(c.torn);
  ASSERT_EQ(c.profiles.size(), 5u);
  EXPECT_EQ(c.profiles[3].index, 3);
  ASSERT_EQ(c.profiles[3].points.size(), 10u);
  EXPECT_EQ(c.profiles[3].points[7].row, 7);
  EXPECT_EQ(c.profiles[3].points[7].point.z(), 7.0);
  EXPECT_EQ(c.header.plan.carriage_mm, (std::vector<double>{70, 190}));
  EXPECT_EQ(c.header.calibration, "head 1 2026-12-24T00:00:00Z crc 01234567");
}

/// A profile record as journals before the compact points wrote them (kind 1: every point's row, angle,
/// height, radius and point in full), appended by hand.
void append_full_profile_record(const fs::path& file, const CapturedProfile& p) {
  std::vector<std::uint8_t> record;
  const auto put = [&](auto value) {
    const auto* b = reinterpret_cast<const std::uint8_t*>(&value);
    record.insert(record.end(), b, b + sizeof(value));
  };
  put(std::uint32_t(0x524a4d53));
  put(std::uint8_t(1));
  put(std::uint32_t(4 + 4 + 8 + 8 + 4 + p.points.size() * (4 + 6 * 8)));
  put(std::int32_t(p.pass));
  put(std::int32_t(p.index));
  put(p.turntable_rad);
  put(p.carriage_mm);
  put(std::uint32_t(p.points.size()));
  for (const ProfilePoint& q : p.points) {
    put(std::int32_t(q.row));
    put(q.angle_rad);
    put(q.z_mm);
    put(q.r_mm);
    put(q.point.x());
    put(q.point.y());
    put(q.point.z());
  }
  put(crc32_of(record));
  std::ofstream(file, std::ios::binary | std::ios::app)
      .write(reinterpret_cast<const char*>(record.data()), std::streamsize(record.size()));
}

TEST(ScanJournal, PointsKeepOnlyTheirRowAndPointAndJournalsWithThemInFullStillRead) {
  JournalFixture f;
  // Each point: its row and the point, 28 bytes (the full form's 52 bytes repeated what the point says).
  EXPECT_EQ(f.record_ends[1] - f.record_ends[0], 13 + 28 + 10 * 28u);
  const ProfilePoint q = profile_point(3, {30, 40, 12.5});
  EXPECT_EQ(q.r_mm, 50.0);
  EXPECT_EQ(q.z_mm, 12.5);
  EXPECT_NEAR(q.angle_rad, std::atan2(40.0, 30.0), 1e-15);
  CapturedProfile old{
      1, 9, 2.0, 190, {profile_point(5, {-30, -40, 150.25}), profile_point(6, {0, -61, 151})}};
  append_full_profile_record(f.file, old);
  const JournalContents c = read_journal(f.file);
  EXPECT_FALSE(c.torn);
  ASSERT_EQ(c.profiles.size(), 6u);
  const CapturedProfile& back = c.profiles.back();
  EXPECT_EQ(back.pass, 1);
  EXPECT_EQ(back.index, 9);
  ASSERT_EQ(back.points.size(), 2u);
  EXPECT_EQ(back.points[1].point, Eigen::Vector3d(0, -61, 151));
  EXPECT_EQ(back.points[0].angle_rad, old.points[0].angle_rad);
  EXPECT_EQ(back.points[0].r_mm, 50.0);
  // Read back, a compact record's cylindrical coordinates are the point's, as triangulate gives them.
  const ProfilePoint& p = c.profiles[2].points[4];
  EXPECT_EQ(p.angle_rad, 0.0);
  EXPECT_EQ(p.r_mm, 60.0);
  EXPECT_EQ(p.z_mm, 4.0);
}

TEST(ScanJournal, GreyAndColourTextureViewsReadBackAsWritten) {
  JournalFixture f;
  TextureView grey{0, 1, 0.5, 70, 3, 2, 1, {1, 2, 3, 4, 5, 6}};
  TextureView colour{1, 2, 1.5, 190, 2, 2, 3, {}};
  for (int i = 0; i < 12; ++i) colour.pixels.push_back(std::uint8_t(10 * i));
  {
    JournalWriter w = JournalWriter::resume(f.file, read_journal(f.file));
    w.append(grey);
    w.append(colour);
  }
  const JournalContents c = read_journal(f.file);
  ASSERT_EQ(c.views.size(), 2u);
  EXPECT_EQ(c.views[0].channels, 1);
  EXPECT_EQ(c.views[0].pixels, grey.pixels);
  EXPECT_EQ(c.views[1].channels, 3);
  EXPECT_EQ(c.views[1].width, 2);
  EXPECT_EQ(c.views[1].carriage_mm, 190.0);
  EXPECT_EQ(c.views[1].pixels, colour.pixels);
  EXPECT_EQ(c.profiles.size(), 5u);
}

TEST(ScanJournal, AShortLastRecordOrZerosAfterTheLastAreWhatACrashLeavesAndAreCutOff) {
  JournalFixture f;
  fs::resize_file(f.file, f.record_ends[5] - 7);  // the last record half written
  JournalContents c = read_journal(f.file);
  EXPECT_TRUE(c.torn);
  EXPECT_EQ(c.profiles.size(), 4u);
  EXPECT_EQ(c.valid_bytes, f.record_ends[4]);
  fs::resize_file(f.file, f.record_ends[4] + 4096);  // the file grew, its data never came: zeros
  c = read_journal(f.file);
  EXPECT_TRUE(c.torn);
  EXPECT_EQ(c.profiles.size(), 4u);
  // Resuming cuts the tail and appends after the last whole record.
  { JournalWriter w = JournalWriter::resume(f.file, c); }
  EXPECT_EQ(fs::file_size(f.file), f.record_ends[4]);
}

TEST(ScanJournal, DamageInTheMiddleIsRefusedAndNothingIsCut) {
  JournalFixture f;
  const auto size = fs::file_size(f.file);
  f.flip(f.record_ends[2] + 40);  // inside the third profile's points
  try {
    (void)read_journal(f.file);
    ADD_FAILURE() << "a damaged journal was read";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("the record after the first 3 (at byte"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("not whole"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fs::file_size(f.file), size) << "nothing of it was changed";
}

TEST(ScanJournal, ALengthDamagedInTheMiddleIsNotTakenForATornTail) {
  JournalFixture f;
  // The third profile's length grows by 4 MiB, past the end of the file: read as it says, the record is
  // cut short as a crash would leave it, but whole records follow its header.
  f.flip(f.record_ends[2] + 7);
  try {
    (void)read_journal(f.file);
    ADD_FAILURE() << "a journal with a damaged length was read as torn";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("the record after the first 3 (at byte"), std::string::npos)
        << e.what();
  }
}

TEST(ScanJournal, ADamagedHeaderSaysSo) {
  JournalFixture f;
  f.flip(20);
  try {
    (void)read_journal(f.file);
    ADD_FAILURE() << "a journal with a damaged header was read";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("header is damaged"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace scanmesh::acquisition

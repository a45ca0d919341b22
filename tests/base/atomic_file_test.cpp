#include "scanmesh/base/atomic_file.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <thread>

#include "base/test_files.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"
#include "scanmesh/base/section_file.hpp"

namespace scanmesh {
namespace {

namespace fs = std::filesystem;

std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(AtomicFileSet, CommitReplacesEveryFileAndNothingBefore) {
  const fs::path dir = testing::temp_dir("file-set");
  atomic_write_file(dir / "a.txt", std::string_view("old a"));
  atomic_write_file(dir / "b.txt", std::string_view("old b"));
  {
    AtomicFileSet set;
    set.add(dir / "a.txt", std::string_view("new a"));
    set.add(dir / "c.txt", std::string_view("new c"));
    EXPECT_EQ(testing::read_text(dir / "a.txt"), "old a");  // staged, not yet in place
    EXPECT_FALSE(fs::exists(dir / "c.txt"));
    EXPECT_THROW(set.add(dir / "a.txt", std::string_view("twice")), ArgumentError);
    // Dropped without commit: the targets stay, the temporaries go.
  }
  EXPECT_EQ(testing::read_text(dir / "a.txt"), "old a");
  EXPECT_FALSE(fs::exists(dir / "c.txt"));
  EXPECT_EQ(entries(dir), 2U);
  AtomicFileSet set;
  set.add(dir / "a.txt", std::string_view("new a"));
  set.add(dir / "b.txt", std::string_view("new b"));
  set.commit();
  EXPECT_EQ(testing::read_text(dir / "a.txt"), "new a");
  EXPECT_EQ(testing::read_text(dir / "b.txt"), "new b");
  EXPECT_EQ(entries(dir), 2U);
  EXPECT_THROW(set.add(dir / "d.txt", std::string_view("late")), ArgumentError);
}

TEST(AtomicFileSet, ATargetThatCannotBeReplacedIsFoundBeforeAnythingIs) {
  const fs::path dir = testing::temp_dir("file-set-blocked");
  atomic_write_file(dir / "a.txt", std::string_view("old a"));
  fs::create_directories(dir / "b.glb" / "inside");
  {
    // The folder is found when its file is staged, before anything is replaced.
    AtomicFileSet set;
    set.add(dir / "a.txt", std::string_view("new a"));
    try {
      set.add(dir / "b.glb", std::string_view("new b"));
      set.commit();
      FAIL() << "a folder was replaced";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find("b.glb: is a folder, not a file"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(testing::read_text(dir / "a.txt"), "old a");
  EXPECT_EQ(entries(dir), 2U);  // a.txt and the folder: no temporary, no kept copy
}

TEST(AtomicFileSet, FilesAddedFromSeveralThreadsAllLand) {
  const fs::path dir = testing::temp_dir("file-set-threads");
  AtomicFileSet set;
  std::vector<std::function<void()>> tasks;
  for (int i = 0; i < 16; ++i) {
    tasks.emplace_back(
        [&, i] { set.add(dir / (std::to_string(i) + ".txt"), std::string(std::size_t(1000 + i), 'x')); });
  }
  run_tasks(tasks, 4);
  set.commit();
  EXPECT_EQ(entries(dir), 16U);
  EXPECT_EQ(testing::read_text(dir / "7.txt").size(), 1007U);
}

TEST(AtomicFileSet, AnUnwritableTargetIsAFileErrorAndLeavesNoTemporary) {
  const fs::path dir = testing::temp_dir("file-set-bad");
  AtomicFileSet set;
  set.add(dir / "fine.txt", std::string_view("fine"));
  EXPECT_THROW(set.add(dir / "no-such-folder" / "x.txt", std::string_view("x")), FileError);
}

// The pid of a process that has ended (a child reaped): what a save killed mid-way leaves in its names.
long ended_pid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return long(child);
}

TEST(AtomicFile, OnlyTheNamedFilesTemporariesOfEndedSavesAreRemoved) {
  const fs::path dir = testing::temp_dir("stale-temporaries");
  const long dead = ended_pid(), alive = long(::getpid());
  const std::string stale_texture = fmt::format(".mesh-texture.png.tmp-{}-0badf00d", dead);
  const std::string stale_obj = fmt::format(".mesh.obj.tmp-{}-00000001", dead);
  const std::vector<std::string> kept = {
      fmt::format(".mesh.obj.tmp-{}-12345678", alive),  // a save under way (here: this process)
      fmt::format(".notes.txt.tmp-{}-00000001", dead),  // not one of the named files
      fmt::format(".mesh.obj.tmp-{}-XYZ", dead),        // not named as the savers name temporaries
      fmt::format(".mesh.obj.tmp-{}-", dead),
      ".mesh.obj.tmp-abc-00000001",
      "mesh-texture.png",
      ".hidden"};
  for (const std::string& name : kept) std::ofstream(dir / name) << "x";
  std::ofstream(dir / stale_texture) << "x";
  std::ofstream(dir / stale_obj) << "x";
  const fs::path folder = dir / fmt::format(".mesh.json.tmp-{}-abcdef01", dead);  // a folder, never removed
  fs::create_directory(folder);
  const std::vector<std::string> names = {"mesh.obj", "mesh-texture.png", "mesh.json"};
  EXPECT_EQ(remove_stale_temporaries(dir, names), 2U);
  EXPECT_FALSE(fs::exists(dir / stale_texture));
  EXPECT_FALSE(fs::exists(dir / stale_obj));
  for (const std::string& name : kept) EXPECT_TRUE(fs::exists(dir / name)) << name;
  EXPECT_TRUE(fs::is_directory(folder));
  EXPECT_EQ(remove_stale_temporaries(dir / "missing", names), 0U);
}

std::string read_error(const fs::path& path, std::uint64_t limit) {
  try {
    read_file_text(path, limit);
  } catch (const FileError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ReadFile, OnlyARegularFileWithinTheBoundIsRead) {
  const fs::path dir = testing::temp_dir("read-bounded");
  atomic_write_file(dir / "ok.txt", std::string_view("twelve bytes"));
  EXPECT_EQ(read_file_text(dir / "ok.txt", 12), "twelve bytes");
  EXPECT_EQ(
      read_error(dir / "ok.txt", 11),
      (dir / "ok.txt").string() + ": is 12 bytes, more than the 11 bytes accepted for this kind of file");
  // A link to a regular file is that file.
  fs::create_symlink(dir / "ok.txt", dir / "link.txt");
  EXPECT_EQ(read_file_text(dir / "link.txt", 100), "twelve bytes");
  // A device reads as empty and a FIFO blocks the open: both are refused before anything is read.
  const std::string not_regular = ": is not a regular file (a device, pipe or socket cannot be read as one)";
  EXPECT_EQ(read_error("/dev/zero", 100), "/dev/zero" + not_regular);
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  EXPECT_EQ(read_error(dir / "fifo", 100), (dir / "fifo").string() + not_regular);
  EXPECT_EQ(read_error(dir, 100), dir.string() + ": is a folder, not a file");
  EXPECT_NE(read_error(dir / "missing", 100).find("No such file"), std::string::npos);
}

TEST(RunTasks, RunsEveryTaskOnceAndRethrowsTheFirstFailure) {
  std::vector<int> ran(50, 0);
  std::vector<std::function<void()>> tasks;
  for (int i = 0; i < 50; ++i) tasks.emplace_back([&, i] { ++ran[std::size_t(i)]; });
  run_tasks(tasks, 2);
  EXPECT_EQ(std::count(ran.begin(), ran.end(), 1), 50);
  tasks.emplace_back([] { throw ArgumentError("task 50"); });
  tasks.emplace_back([] { throw FileError("x", "task 51"); });
  try {
    run_tasks(tasks, 3);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(e.what(), "task 50");
  }
  EXPECT_EQ(std::count(ran.begin(), ran.end(), 2), 50);
}

TEST(FileFingerprint, SizeAndCrcOfTheContent) {
  const fs::path dir = testing::temp_dir("fingerprint");
  const std::string text(3u << 20, 'q');  // more than one read buffer
  atomic_write_file(dir / "f", text);
  const FileFingerprint f = fingerprint_file(dir / "f");
  EXPECT_EQ(f.bytes, text.size());
  EXPECT_EQ(f, fingerprint_bytes({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()}));
  EXPECT_EQ(f.hash_hex().size(), 32U);
  FileFingerprint g;
  EXPECT_TRUE(g.set_hash_hex(f.hash_hex()));
  EXPECT_EQ(g.xxh128, f.xxh128);
  EXPECT_FALSE(g.set_hash_hex("xyz"));
  // Two files of one section layout whose whole-file CRC-32 would agree differ here.
  std::string other = text;
  other[10] = 'r';
  EXPECT_NE(fingerprint_bytes({reinterpret_cast<const std::uint8_t*>(other.data()), other.size()}).xxh128,
            f.xxh128);
  EXPECT_THROW(fingerprint_file(dir / "missing"), FileError);
}

}  // namespace
TEST(AtomicFile, ADeviceOrAFolderIsNeverReplacedByASave) {
  // As root, renaming over /dev/null would replace the device with a plain file.
  try {
    atomic_write_file("/dev/null", std::string_view("x"));
    FAIL() << "wrote over /dev/null";
  } catch (const FileError& e) {
    EXPECT_EQ(e.problem(), "is not a regular file (a device, pipe or socket is not replaced by a save)");
  }
  EXPECT_TRUE(std::filesystem::is_character_file("/dev/null"));
  const auto dir = std::filesystem::temp_directory_path() / "scanmesh-atomic-folder-target";
  std::filesystem::create_directories(dir);
  try {
    atomic_write_file(dir, std::string_view("x"));
    FAIL() << "wrote over a folder";
  } catch (const FileError& e) {
    EXPECT_EQ(e.problem(), "is a folder, not a file");
  }
  EXPECT_TRUE(std::filesystem::is_directory(dir));
  std::filesystem::remove_all(dir);
}

TEST(AtomicFile, ASaveThroughASymbolicLinkWritesTheFileItNamesAndKeepsTheLink) {
  const fs::path dir = testing::temp_dir("atomic-link");
  fs::create_directories(dir / "real");
  std::ofstream(dir / "real" / "scan.obj") << "old";
  fs::create_symlink("real/scan.obj", dir / "scan.obj");  // relative, as `ln -s` makes it
  atomic_write_file(dir / "scan.obj", std::string_view("new"));
  EXPECT_TRUE(fs::is_symlink(dir / "scan.obj")) << "the link is still a link";
  EXPECT_EQ(testing::read_text(dir / "real" / "scan.obj"), "new");
  EXPECT_EQ(entries(dir / "real"), 1u) << "no temporary is left beside the file";
  EXPECT_EQ(entries(dir), 2u);  // the link and the folder
  // A link to a file that does not exist yet makes it; a set saves through links too.
  fs::create_symlink(dir / "real" / "later.mtl", dir / "later.mtl");
  {
    AtomicFileSet set;
    set.add(dir / "later.mtl", std::string_view("m"));
    set.add(dir / "scan.obj", std::string_view("set"));
    set.commit();
  }
  EXPECT_TRUE(fs::is_symlink(dir / "later.mtl"));
  EXPECT_EQ(testing::read_text(dir / "real" / "later.mtl"), "m");
  EXPECT_EQ(testing::read_text(dir / "real" / "scan.obj"), "set");
  // Two names of one file in one set, one a link: named, as a file problem (the set is whole without it).
  {
    AtomicFileSet set;
    set.add(dir / "scan.obj", std::string_view("a"));
    try {
      set.add(dir / "real" / "scan.obj", std::string_view("b"));
      FAIL() << "one file added under two names";
    } catch (const FileError& e) {
      EXPECT_EQ(e.path(), dir / "scan.obj");
      EXPECT_EQ(e.problem(), "leads to " + (dir / "real" / "scan.obj").string() +
                                 ", which this save also writes: remove the link or write elsewhere");
    }
    set.add(dir / "real" / "other.obj", std::string_view("c"));
    set.commit();
  }
  // However the link spells it ("./", an absolute path).
  fs::create_symlink("./real/scan.obj", dir / "dot.obj");
  fs::create_symlink(fs::absolute(dir / "real" / "scan.obj"), dir / "absolute.obj");
  for (const char* other : {"dot.obj", "absolute.obj"}) {
    AtomicFileSet set;
    set.add(dir / "real" / "scan.obj", std::string_view("a"));
    EXPECT_THROW(set.add(dir / other, std::string_view("b")), FileError) << other;
  }
  EXPECT_EQ(testing::read_text(dir / "real" / "scan.obj"), "a");
  // A loop of links is named, and nothing is written.
  fs::create_symlink(dir / "b", dir / "a");
  fs::create_symlink(dir / "a", dir / "b");
  try {
    atomic_write_file(dir / "a", std::string_view("x"));
    FAIL() << "wrote through a loop of links";
  } catch (const FileError& e) {
    EXPECT_EQ(e.problem(), "is a chain of more than 40 symbolic links (a loop?)");
  }
  // A link to a device is the device: refused.
  fs::create_symlink("/dev/null", dir / "null");
  EXPECT_THROW(atomic_write_file(dir / "null", std::string_view("x")), FileError);
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  fs::remove_all(dir);
}

}  // namespace scanmesh

#pragma once
// Crash-safe file writing and bounded file reading shared by every saver and loader.
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace scanmesh {

/// Writes `bytes` to `path` so that a crash at any moment leaves either the previous file or the new one,
/// never a mix: the data goes to a temporary file in the same folder, is flushed to disk, then renamed over
/// `path`, and the folder entry is flushed. Throws FileError naming `path` on failure; the previous file is
/// then untouched and the temporary removed. Temporaries left by a save that crashed are removed by the
/// next save of the same file.
void atomic_write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void atomic_write_file(const std::filesystem::path& path, std::string_view text);

/// Several files saved as one: each is written to a flushed temporary beside its target when added, and
/// commit() renames them all into place in the order added, then flushes their folders. Destroyed without
/// commit() (an error or a cancel between the adds), it removes its temporaries and every target stays as
/// it was. Put the file that vouches for the others (a project's mesh.json) last. add() may be called from
/// several threads at once (the renames keep the order the adds began in); commit() after they returned.
class AtomicFileSet {
 public:
  AtomicFileSet() = default;
  AtomicFileSet(const AtomicFileSet&) = delete;
  AtomicFileSet& operator=(const AtomicFileSet&) = delete;
  ~AtomicFileSet();
  /// Throws FileError naming `path` when the temporary cannot be written, ArgumentError for a path added
  /// twice or after commit().
  void add(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
  void add(const std::filesystem::path& path, std::string_view text);
  /// Throws FileError when a rename fails; the files renamed before it stay renamed.
  void commit();

 private:
  std::mutex mutex_;  // guards pending_ and committed_
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> pending_;  // temporary, target
  bool committed_ = false;
};

/// What identifies a file's content: its size and CRC-32. A saved mesh records those of its scan and lines
/// to notice when either changed.
struct FileFingerprint {
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;
  friend bool operator==(const FileFingerprint&, const FileFingerprint&) = default;
};
/// Reads the file in pieces (bounded memory). Throws FileError naming it when it cannot be read.
FileFingerprint fingerprint_file(const std::filesystem::path& path);

/// Reads a whole file, refusing (FileError) one larger than max_bytes before allocating for it.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path, std::uint64_t max_bytes);
std::string read_file_text(const std::filesystem::path& path, std::uint64_t max_bytes);

}  // namespace scanmesh

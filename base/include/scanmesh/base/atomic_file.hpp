#pragma once
// Crash-safe file writing and bounded file reading shared by every saver and loader.
#include <array>
#include <cstddef>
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
/// next save of the same file. Where `path` is a symbolic link, the file it leads to is saved so, beside
/// itself, and the link is kept.
void atomic_write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
/// The file a save of `path` replaces: `path` itself, or where its symbolic links lead (a link is kept and
/// the file it names written, as writing to it in place would; renaming over the link would replace the
/// link with a plain file). An output is checked against the inputs as this file, and the files saved
/// with it go beside this file. Throws FileError for a loop or a link that cannot be read.
std::filesystem::path save_target(const std::filesystem::path& path);
void atomic_write_file(const std::filesystem::path& path, std::string_view text);

/// Removes the temporaries in `dir` of the files named `names` left by a save whose process no longer runs
/// (killed mid-save: a second Ctrl-C, a power cut): regular files named as the savers here name them, and
/// nothing else; a save under way in another process keeps its own. Returns how many it removed. A project
/// calls this for all of its files on save, so that a file the save does not write again (a texture kept
/// as it was) leaves no temporary behind either.
std::size_t remove_stale_temporaries(const std::filesystem::path& dir, const std::vector<std::string>& names);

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
  /// twice or after commit(). A symbolic link is followed, as atomic_write_file does.
  void add(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
  void add(const std::filesystem::path& path, std::string_view text);
  /// Renames every file into place. Throws FileError, with nothing replaced, when a target is a folder;
  /// when a rename fails half-way, the files already replaced are put back (kept as hard links meanwhile)
  /// and the error says so.
  void commit();

 private:
  std::mutex mutex_;  // guards pending_ and committed_
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> pending_;  // temporary, target
  std::vector<std::filesystem::path> given_;  ///< each pending target as it was named (a link, perhaps)
  bool committed_ = false;
};

/// A folder held by one writer at a time (an advisory lock on the folder itself, released when the lock is
/// destroyed or the process ends): two commands saving the same mesh folder at once would each keep only
/// their own edit. Movable, not copyable.
class FolderLock {
 public:
  /// Locks `dir` (which must exist). Throws FileError naming it when another process holds it.
  explicit FolderLock(const std::filesystem::path& dir);
  FolderLock(FolderLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  FolderLock& operator=(FolderLock&&) = delete;
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  ~FolderLock();

 private:
  int fd_ = -1;
};

/// What identifies a file's content: its size and its XXH3 128-bit hash (a CRC would not do: the
/// product's binary files end every section with its CRC-32, which makes the CRC of the whole file the same
/// for any content of one layout). A saved mesh records those of its scan, its lines and its state.
struct FileFingerprint {
  std::uint64_t bytes = 0;
  std::array<std::uint64_t, 2> xxh128{};  ///< high, low
  friend bool operator==(const FileFingerprint&, const FileFingerprint&) = default;
  std::string hash_hex() const;  ///< 32 lower-case hex digits
  /// Reads hash_hex()'s form; false (and unchanged) for anything else.
  bool set_hash_hex(std::string_view hex);
};
/// Reads the file in pieces (bounded memory). Throws FileError naming it when it cannot be read.
FileFingerprint fingerprint_file(const std::filesystem::path& path);
FileFingerprint fingerprint_bytes(std::span<const std::uint8_t> bytes);

/// Reads a whole regular file, refusing (FileError) one larger than max_bytes before allocating for it, and
/// anything that is not a regular file (a device such as /dev/zero, a FIFO, a socket, a folder).
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path, std::uint64_t max_bytes);
std::string read_file_text(const std::filesystem::path& path, std::uint64_t max_bytes);

}  // namespace scanmesh

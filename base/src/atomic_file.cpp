#include "scanmesh/base/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
#include <cctype>

#include <fmt/format.h>
#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/section_file.hpp"

namespace scanmesh {
namespace {

std::string errno_text() { return std::strerror(errno); }

// Closes a descriptor on scope exit.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// The prefix of the temporaries of `name`: ".<name>.tmp-", with the name cut so that a temporary's name
// (prefix, pid, random part) stays within the 255 bytes a file name may have.
std::string temporary_prefix(const std::string& name) {
  constexpr std::size_t kMaxName = 200;
  return "." + (name.size() <= kMaxName ? name : name.substr(0, kMaxName) + "~") + ".tmp-";
}

// Whether `entry` is a temporary of a file (its name starting with `prefix`) as write_temporary names them,
// "<prefix><pid>-<8 hex digits>", a regular file, written by a process that no longer runs.
bool stale_temporary(const std::filesystem::directory_entry& entry, const std::string& prefix) {
  const std::string file = entry.path().filename().string();
  if (file.rfind(prefix, 0) != 0) return false;
  std::error_code ec;
  if (!entry.is_regular_file(ec) || entry.is_symlink(ec)) return false;
  char* end = nullptr;
  const long pid = std::strtol(file.c_str() + prefix.size(), &end, 10);
  if (end == file.c_str() + prefix.size() || *end != '-') return false;
  const std::string tail(end + 1);
  if (tail.size() != 8 ||
      !std::all_of(tail.begin(), tail.end(), [](char c) { return std::isxdigit(c) != 0; }))
    return false;
  return pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH;
}

// Removes the temporaries of earlier saves of `name` in `dir` whose writing process no longer runs (it
// crashed or was killed mid-save); the file itself was never touched by them. Returns how many.
std::size_t remove_stale_temporaries_of(const std::filesystem::path& dir, const std::string& name) {
  const std::string prefix = temporary_prefix(name);
  std::size_t removed = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (stale_temporary(entry, prefix)) removed += std::filesystem::remove(entry.path(), ec) ? 1 : 0;
  }
  return removed;
}

// Writes `bytes` to a new temporary beside `path` (a file, not a link: see save_target) and flushes it to
// disk; returns its path.
std::filesystem::path write_temporary(const std::filesystem::path& path,
                                      std::span<const std::uint8_t> bytes) {
  namespace fs = std::filesystem;
  // Saving renames over the target: a device, pipe or socket there would be replaced by a plain file
  // (as root, /dev/null itself), so only a regular file or nothing is replaced.
  std::error_code status_error;
  const fs::file_status existing = fs::symlink_status(path, status_error);
  if (!status_error && fs::is_directory(existing)) throw FileError(path, "is a folder, not a file");
  if (!status_error && fs::exists(existing) && !fs::is_regular_file(existing))
    throw FileError(path, "is not a regular file (a device, pipe or socket is not replaced by a save)");
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  remove_stale_temporaries_of(dir, path.filename().string());
  std::random_device rd;
  fs::path tmp =
      dir / fmt::format("{}{}-{:08x}", temporary_prefix(path.filename().string()), ::getpid(), rd());
  Fd f{::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644)};
  if (f.fd < 0) throw FileError(path, "cannot create a temporary file beside it: " + errno_text());
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(f.fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = errno_text();
      ::unlink(tmp.c_str());
      throw FileError(path, "writing failed (" + why + "); the previous file is untouched");
    }
    done += std::size_t(n);
  }
  if (::fsync(f.fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw FileError(path, "flushing to disk failed (" + why + "); the previous file is untouched");
  }
  return tmp;
}

// Renames the temporary over `path` (removing the temporary when that fails).
void replace_with(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw FileError(path, "cannot replace the file (" + why + "); the previous file is untouched");
  }
}

void sync_folder(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  Fd d{::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)};
  if (d.fd >= 0) ::fsync(d.fd);  // best effort: the rename itself is already atomic
}

}  // namespace

std::filesystem::path save_target(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  fs::path p = path;
  for (int hops = 0;; ++hops) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec)) || ec) return p;
    if (hops == 40) throw FileError(path, "is a chain of more than 40 symbolic links (a loop?)");
    const fs::path to = fs::read_symlink(p, ec);
    if (ec) throw FileError(path, "cannot read the symbolic link: " + ec.message());
    p = to.is_absolute() ? to : (p.has_parent_path() ? p.parent_path() : fs::path(".")) / to;
  }
}

std::size_t remove_stale_temporaries(const std::filesystem::path& dir,
                                     const std::vector<std::string>& names) {
  std::size_t removed = 0;
  for (const std::string& name : names) removed += remove_stale_temporaries_of(dir, name);
  return removed;
}

void atomic_write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  const std::filesystem::path target = save_target(path);
  replace_with(write_temporary(target, bytes), target);
  sync_folder(target);
}

AtomicFileSet::~AtomicFileSet() {
  for (const auto& [tmp, path] : pending_) {
    if (!tmp.empty()) ::unlink(tmp.c_str());
  }
}

void AtomicFileSet::add(const std::filesystem::path& given, std::span<const std::uint8_t> bytes) {
  const std::filesystem::path path = save_target(given);
  {
    const std::lock_guard lock(mutex_);
    if (committed_) throw ArgumentError("AtomicFileSet: a file added after commit()");
    // The same file under another spelling ("./", an absolute path) is the same file.
    std::error_code ec;
    const std::filesystem::path key = std::filesystem::weakly_canonical(path, ec);
    for (std::size_t i = 0; i < pending_.size(); ++i) {
      std::error_code other_ec;
      if (pending_[i].second != path &&
          (ec || std::filesystem::weakly_canonical(pending_[i].second, other_ec) != key))
        continue;
      // Two names of one file, one of them a link: the save would write it twice, and one of the two
      // files the operator expects would not exist.
      if (given != path || given_[i] != path)
        throw FileError(given == path ? given_[i] : given,
                        fmt::format("leads to {}, which this save also writes: remove the link or write "
                                    "elsewhere",
                                    path.string()));
      throw ArgumentError(fmt::format("AtomicFileSet: {} added twice", path.string()));
    }
    pending_.emplace_back(std::filesystem::path(), path);  // reserves the target
    given_.push_back(given);
  }
  std::filesystem::path tmp;
  try {
    tmp = write_temporary(path, bytes);
  } catch (...) {
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < pending_.size(); ++i)
      if (pending_[i].second == path) {
        pending_.erase(pending_.begin() + std::ptrdiff_t(i));
        given_.erase(given_.begin() + std::ptrdiff_t(i));
        break;
      }
    throw;
  }
  const std::lock_guard lock(mutex_);
  for (auto& [t, target] : pending_) {
    if (target == path) t = tmp;
  }
}

void AtomicFileSet::add(const std::filesystem::path& path, std::string_view text) {
  add(path, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

void AtomicFileSet::commit() {
  namespace fs = std::filesystem;
  const std::lock_guard lock(mutex_);
  if (committed_) return;
  committed_ = true;
  auto pending = std::move(pending_);
  pending_.clear();
  given_.clear();
  auto drop_temporaries = [&](std::size_t from) {
    for (std::size_t k = from; k < pending.size(); ++k) ::unlink(pending[k].first.c_str());
  };
  // A target that cannot be replaced is found before anything is.
  for (const auto& [tmp, target] : pending) {
    std::error_code ec;
    if (fs::is_directory(target, ec)) {
      drop_temporaries(0);
      throw FileError(target, "is a folder, so it cannot be replaced; nothing was changed");
    }
  }
  // The previous files, kept as hard links until every rename is done, so a failed rename puts back the
  // ones already replaced. Where the file system has no hard links the renames go without that net.
  std::vector<fs::path> kept(pending.size());
  for (std::size_t i = 0; i < pending.size(); ++i) {
    std::error_code ec;
    if (!fs::exists(pending[i].second, ec)) continue;
    const fs::path keep = fs::path(pending[i].first).concat(".previous");
    if (::link(pending[i].second.c_str(), keep.c_str()) == 0) kept[i] = keep;
  }
  auto drop_kept = [&] {
    for (const auto& k : kept) {
      if (!k.empty()) ::unlink(k.c_str());
    }
  };
  std::vector<fs::path> folders;
  for (std::size_t i = 0; i < pending.size(); ++i) {
    try {
      replace_with(pending[i].first, pending[i].second);
    } catch (const FileError& e) {
      drop_temporaries(i + 1);
      std::size_t restored = 0;
      for (std::size_t k = 0; k < i; ++k) {
        if (kept[k].empty()) continue;
        if (::rename(kept[k].c_str(), pending[k].second.c_str()) == 0) {
          kept[k].clear();
          ++restored;
        }
      }
      drop_kept();
      throw FileError(e.path(), fmt::format("{}; {} of the {} files saved with it were put back as they were",
                                            e.problem(), restored, i));
    }
    const auto folder = pending[i].second.parent_path();
    if (std::find(folders.begin(), folders.end(), folder) == folders.end()) folders.push_back(folder);
  }
  drop_kept();
  for (const auto& folder : folders) sync_folder(folder / "x");
}

FolderLock::FolderLock(const std::filesystem::path& dir) {
  fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd_ < 0) throw FileError(dir, "cannot open the folder: " + errno_text());
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const bool busy = errno == EWOULDBLOCK;
    const std::string why = errno_text();
    ::close(fd_);
    fd_ = -1;
    throw FileError(
        dir, busy ? "another scanmesh is saving this folder right now; run this again when it has finished"
                  : "cannot lock the folder: " + why);
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the lock
}

FileFingerprint fingerprint_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw FileError(path, "is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open for reading: " + errno_text());
  XXH3_state_t* state = XXH3_createState();
  if (state == nullptr) throw Error("out of memory for a file fingerprint");
  XXH3_128bits_reset(state);
  FileFingerprint f;
  std::vector<char> buf(1u << 20);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const auto n = std::size_t(in.gcount());
    XXH3_128bits_update(state, buf.data(), n);
    f.bytes += n;
  }
  const XXH128_hash_t h = XXH3_128bits_digest(state);
  XXH3_freeState(state);
  if (in.bad()) throw FileError(path, "reading failed: " + errno_text());
  f.xxh128 = {h.high64, h.low64};
  return f;
}

FileFingerprint fingerprint_bytes(std::span<const std::uint8_t> bytes) {
  const XXH128_hash_t h = XXH3_128bits(bytes.data(), bytes.size());
  return {bytes.size(), {h.high64, h.low64}};
}

std::string FileFingerprint::hash_hex() const { return fmt::format("{:016x}{:016x}", xxh128[0], xxh128[1]); }

bool FileFingerprint::set_hash_hex(std::string_view hex) {
  if (hex.size() != 32) return false;
  std::array<std::uint64_t, 2> h{};
  for (std::size_t i = 0; i < 32; ++i) {
    const char c = hex[i];
    const int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (d < 0) return false;
    h[i / 16] = (h[i / 16] << 4U) | std::uint64_t(d);
  }
  xxh128 = h;
  return true;
}

void atomic_write_file(const std::filesystem::path& path, std::string_view text) {
  atomic_write_file(path, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

namespace {
template <typename Container>
Container read_bounded(const std::filesystem::path& path, std::uint64_t max_bytes) {
  // Only a regular file (or a link to one) is read: /dev/zero would otherwise read as empty and a FIFO
  // would block the open for ever. The file is opened without blocking, checked again on the open
  // descriptor (it may have been swapped since), and read up to one byte past the bound, so a file that
  // grows while it is read is still refused rather than read without end.
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(status)) throw FileError(path, "is a folder, not a file");
  if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw FileError(path, "is not a regular file (a device, pipe or socket cannot be read as one)");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) throw FileError(path, "cannot open for reading: " + errno_text());
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode))
    throw FileError(path, "is not a regular file (a device, pipe or socket cannot be read as one)");
  const auto too_big = [&](std::uint64_t size) {
    return FileError(path, fmt::format("is {} bytes, more than the {} bytes accepted for this kind of file",
                                       size, max_bytes));
  };
  if (std::uint64_t(st.st_size) > max_bytes) throw too_big(std::uint64_t(st.st_size));
  Container data(std::size_t(st.st_size), 0);
  std::size_t have = 0;
  for (;;) {
    if (have == data.size()) {
      if (have > max_bytes) throw too_big(have);
      data.resize(std::min<std::size_t>(std::size_t(max_bytes) + 1, have + 4096));
    }
    const ssize_t n = ::read(fd, data.data() + have, data.size() - have);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw FileError(path, "reading failed: " + errno_text());
    if (n == 0) break;
    have += std::size_t(n);
  }
  if (have > max_bytes) throw too_big(have);
  data.resize(have);
  return data;
}
}  // namespace

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path, std::uint64_t max_bytes) {
  return read_bounded<std::vector<std::uint8_t>>(path, max_bytes);
}

std::string read_file_text(const std::filesystem::path& path, std::uint64_t max_bytes) {
  return read_bounded<std::string>(path, max_bytes);
}

}  // namespace scanmesh

#include "scanmesh/base/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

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

// Removes temporaries of earlier saves of `path` whose writing process no longer runs (it crashed or was
// killed mid-save); the file itself was never touched by them.
void remove_stale_temporaries(const std::filesystem::path& dir, const std::string& name) {
  const std::string prefix = "." + name + ".tmp-";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string f = entry.path().filename().string();
    if (f.rfind(prefix, 0) != 0) continue;
    const long pid = std::strtol(f.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH) std::filesystem::remove(entry.path(), ec);
  }
}

// Writes `bytes` to a new temporary beside `path` and flushes it to disk; returns its path.
std::filesystem::path write_temporary(const std::filesystem::path& path,
                                      std::span<const std::uint8_t> bytes) {
  namespace fs = std::filesystem;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  remove_stale_temporaries(dir, path.filename().string());
  std::random_device rd;
  fs::path tmp = dir / fmt::format(".{}.tmp-{}-{:08x}", path.filename().string(), ::getpid(), rd());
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

void atomic_write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  replace_with(write_temporary(path, bytes), path);
  sync_folder(path);
}

AtomicFileSet::~AtomicFileSet() {
  for (const auto& [tmp, path] : pending_) {
    if (!tmp.empty()) ::unlink(tmp.c_str());
  }
}

void AtomicFileSet::add(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  {
    const std::lock_guard lock(mutex_);
    if (committed_) throw ArgumentError("AtomicFileSet: a file added after commit()");
    for (const auto& [tmp, target] : pending_) {
      if (target == path) throw ArgumentError(fmt::format("AtomicFileSet: {} added twice", path.string()));
    }
    pending_.emplace_back(std::filesystem::path(), path);  // reserves the target
  }
  std::filesystem::path tmp;
  try {
    tmp = write_temporary(path, bytes);
  } catch (...) {
    const std::lock_guard lock(mutex_);
    std::erase_if(pending_, [&](const auto& p) { return p.second == path; });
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
  const std::lock_guard lock(mutex_);
  if (committed_) return;
  committed_ = true;
  std::vector<std::filesystem::path> folders;
  auto pending = std::move(pending_);
  pending_.clear();
  for (std::size_t i = 0; i < pending.size(); ++i) {
    try {
      replace_with(pending[i].first, pending[i].second);
    } catch (...) {
      for (std::size_t k = i + 1; k < pending.size(); ++k) ::unlink(pending[k].first.c_str());
      throw;
    }
    const auto folder = pending[i].second.parent_path();
    if (std::find(folders.begin(), folders.end(), folder) == folders.end()) folders.push_back(folder);
  }
  for (const auto& folder : folders) sync_folder(folder / "x");
}

FileFingerprint fingerprint_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw FileError(path, "is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open for reading: " + errno_text());
  FileFingerprint f;
  std::vector<std::uint8_t> buf(1u << 20);
  f.crc32 = crc32_of({});
  while (in) {
    in.read(reinterpret_cast<char*>(buf.data()), std::streamsize(buf.size()));
    const auto n = std::size_t(in.gcount());
    f.crc32 = crc32_continue(f.crc32, {buf.data(), n});
    f.bytes += n;
  }
  if (in.bad()) throw FileError(path, "reading failed: " + errno_text());
  return f;
}

void atomic_write_file(const std::filesystem::path& path, std::string_view text) {
  atomic_write_file(path, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

namespace {
template <typename Container>
Container read_bounded(const std::filesystem::path& path, std::uint64_t max_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw FileError(path, "is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open for reading: " + errno_text());
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw FileError(path, "cannot determine its size");
  if (std::uint64_t(size) > max_bytes) {
    throw FileError(path, fmt::format("is {} bytes, more than the {} bytes accepted for this kind of file",
                                      size, max_bytes));
  }
  in.seekg(0);
  Container data(std::size_t(size), 0);
  in.read(reinterpret_cast<char*>(data.data()), size);
  if (in.gcount() != size) throw FileError(path, "reading stopped early");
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

#pragma once
// The checks every operation makes on the files it will write, before it does any work (private to app).
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <initializer_list>
#include <string_view>
#include <utility>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::app::detail {

/// Whether two paths name the same file, existing or not.
inline bool same_file(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  if (std::filesystem::equivalent(a, b, ec)) return true;
  return std::filesystem::weakly_canonical(a, ec) == std::filesystem::weakly_canonical(b, ec) && !ec;
}

/// Refuses a folder the operation could not write in (or create): the nearest part of it that exists must
/// be a folder this process may write. FileError naming `folder` and `what` it is for.
inline void check_writable_folder(const std::filesystem::path& folder, std::string_view what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path at = folder.empty() ? fs::path(".") : folder;
  while (!fs::exists(at, ec) && at.has_parent_path() && at.parent_path() != at) at = at.parent_path();
  if (!fs::exists(at, ec)) at = ".";
  if (!fs::is_directory(at, ec))
    throw FileError(folder, fmt::format("cannot hold {}: {} is not a folder", what, at.string()));
  if (::access(at.c_str(), W_OK | X_OK) != 0)
    throw FileError(folder, fmt::format("cannot hold {}: {} is not writable", what, at.string()));
}

/// Refuses an output that cannot be written as the operation will at its end: a folder, a device, pipe or
/// socket, a name without `extension` (when given), one of `inputs` (each with what it is, e.g.
/// {"calibration.json", "the calibration"}): ArgumentError naming `option`; or one in a folder this
/// process cannot write: FileError.
inline void check_output_file(
    const std::filesystem::path& out, std::string_view option, std::string_view extension,
    std::initializer_list<std::pair<std::filesystem::path, std::string_view>> inputs) {
  namespace fs = std::filesystem;
  if (out.empty()) throw ArgumentError(fmt::format("{} is an empty path", option));
  if (!extension.empty() && out.extension() != extension)
    throw ArgumentError(fmt::format("{} {}: the file must end in {}", option, out.string(), extension));
  std::error_code ec;
  const fs::file_status st = fs::status(out, ec);
  if (fs::is_directory(st))
    throw ArgumentError(fmt::format("{} {} is a folder: give a file in it", option, out.string()));
  if (fs::exists(st) && !fs::is_regular_file(st))
    throw ArgumentError(fmt::format("{} {} is not a regular file (a device, pipe or socket): give a file",
                                    option, out.string()));
  for (const auto& [input, what] : inputs)
    if (!input.empty() && same_file(out, input))
      throw ArgumentError(
          fmt::format("{} {} is {}: it would be overwritten; give another file", option, out.string(), what));
  // The save writes where a link leads: that folder must be writable.
  check_writable_folder(save_target(out).parent_path(),
                        fmt::format("{} {}", option, out.filename().string()));
}

}  // namespace scanmesh::app::detail

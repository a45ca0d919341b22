#pragma once
// The checks every operation makes on the files it will write, before it does any work (private to app).
#include <fmt/format.h>

#include <filesystem>
#include <initializer_list>
#include <string_view>
#include <utility>

#include "scanmesh/base/error.hpp"

namespace scanmesh::app::detail {

/// Whether two paths name the same file, existing or not.
inline bool same_file(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  if (std::filesystem::equivalent(a, b, ec)) return true;
  return std::filesystem::weakly_canonical(a, ec) == std::filesystem::weakly_canonical(b, ec) && !ec;
}

/// Refuses an output that cannot be written as the operation will at its end: a folder, a device, pipe or
/// socket, a name without `extension` (when given), or one of `inputs` (each with what it is, e.g.
/// {"calibration.json", "the calibration"}). ArgumentError naming `option`.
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
}

}  // namespace scanmesh::app::detail

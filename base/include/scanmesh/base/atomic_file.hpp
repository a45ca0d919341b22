#pragma once
// Crash-safe file writing and bounded file reading shared by every saver and loader.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace scanmesh {

/// Writes `bytes` to `path` so that a crash at any moment leaves either the previous file or the new one,
/// never a mix: the data goes to a temporary file in the same folder, is flushed to disk, then renamed over
/// `path`, and the folder entry is flushed. Throws FileError naming `path` on failure; the previous file is
/// then untouched and the temporary removed. Temporaries left by a save that crashed are removed by the
/// next save of the same file.
void atomic_write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
void atomic_write_file(const std::filesystem::path& path, std::string_view text);

/// Reads a whole file, refusing (FileError) one larger than max_bytes before allocating for it.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path, std::uint64_t max_bytes);
std::string read_file_text(const std::filesystem::path& path, std::uint64_t max_bytes);

}  // namespace scanmesh

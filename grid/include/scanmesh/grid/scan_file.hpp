#pragma once
// The native .scan file: a ScanGrid stored losslessly with texture, mask and metadata (docs/formats.md).
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

inline constexpr std::uint32_t kScanFormatVersion = 1;

/// Serializes a grid into .scan bytes.
std::vector<std::uint8_t> encode_scan(const ScanGrid& grid);
/// Parses .scan bytes. `source` names the input in errors. Throws FileError for anything truncated,
/// oversized, inconsistent or corrupt (checksums); never allocates more than the input's size implies.
ScanGrid decode_scan(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);

/// Saves atomically: a crash mid-save leaves the previous file intact.
void save_scan(const ScanGrid& grid, const std::filesystem::path& path);
ScanGrid load_scan(const std::filesystem::path& path);

}  // namespace scanmesh

#pragma once
// Cyberware "Echo" cylindrical range files (docs/formats.md, "Echo"), the historic interchange format for
// cylindrical scans: an ASCII header from "Cyberware Digitizer Data" to "DATA=", then big-endian int16
// radii stored longitude-major, radius in um = value << RSHIFT, void = 0x8000.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

struct EchoExport {
  std::vector<std::uint8_t> bytes;
  /// What the grid held that Echo cannot: one sentence each (texture, sub-step radius precision, ...).
  std::vector<std::string> losses;
};

EchoExport encode_echo(const ScanGrid& grid);
/// Parses an Echo file. Throws FileError naming `source` and the problem (missing magic line, unknown or
/// malformed key, sizes out of range, data shorter than NLG * NLT * 2 bytes, ...).
ScanGrid decode_echo(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);

/// Writes atomically and returns what was lost.
std::vector<std::string> save_echo(const ScanGrid& grid, const std::filesystem::path& path);
ScanGrid load_echo(const std::filesystem::path& path);

}  // namespace scanmesh

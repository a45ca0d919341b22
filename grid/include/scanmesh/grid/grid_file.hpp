#pragma once
// Loading and saving a ScanGrid in any format the product knows, chosen by content (load) or by the file
// name's extension (save): .scan (native, lossless) and .echo (Cyberware Echo).
#include <filesystem>
#include <string>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

enum class GridFormat { scan, echo };

/// The format of a file from its first bytes; throws FileError when it is neither.
GridFormat sniff_grid_format(const std::filesystem::path& path);
/// The format a file name asks for; throws FileError for an extension other than .scan or .echo.
GridFormat grid_format_for_name(const std::filesystem::path& path);

ScanGrid load_grid(const std::filesystem::path& path);
/// Saves atomically in the format the extension names; returns what the format could not hold.
std::vector<std::string> save_grid(const ScanGrid& grid, const std::filesystem::path& path);

}  // namespace scanmesh

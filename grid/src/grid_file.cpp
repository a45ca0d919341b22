#include "scanmesh/grid/grid_file.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>

#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/echo_file.hpp"
#include "scanmesh/grid/scan_file.hpp"

namespace scanmesh {

GridFormat sniff_grid_format(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw FileError(path, "is a folder, not a scan file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, std::string("cannot open for reading: ") + std::strerror(errno));
  char head[24] = {};
  in.read(head, sizeof head);
  const std::string_view h(head, std::size_t(in.gcount()));
  if (h.starts_with("\x89SCAN")) return GridFormat::scan;
  if (h.starts_with("Cyberware Digitizer Data")) return GridFormat::echo;
  throw FileError(path, "is neither a .scan file nor a Cyberware Echo file");
}

GridFormat grid_format_for_name(const std::filesystem::path& path) {
  const auto ext = path.extension();
  if (ext == ".scan") return GridFormat::scan;
  if (ext == ".echo") return GridFormat::echo;
  throw FileError(path,
                  "unknown extension \"" + ext.string() + "\": use .scan (native) or .echo (Cyberware Echo)");
}

ScanGrid load_grid(const std::filesystem::path& path) {
  return sniff_grid_format(path) == GridFormat::scan ? load_scan(path) : load_echo(path);
}

std::vector<std::string> save_grid(const ScanGrid& grid, const std::filesystem::path& path) {
  if (grid_format_for_name(path) == GridFormat::echo) return save_echo(grid, path);
  save_scan(grid, path);
  return {};
}

}  // namespace scanmesh

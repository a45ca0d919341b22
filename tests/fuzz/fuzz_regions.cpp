// libFuzzer target: any line set that parses decomposes into a consistent region map, never a crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "meshing/region_checks.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/meshing/regions.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  scanmesh::LineSet set;
  try {
    set = scanmesh::parse_line_set(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
  } catch (const scanmesh::Error&) {
    return 0;
  }
  // Keep each run short: the cell raster is proportional to the grid size.
  if (std::size_t(set.n_angle) * std::size_t(set.n_height) > 128 * 128) return 0;
  try {
    const auto map = scanmesh::meshing::decompose_regions(set);
    if (!scanmesh::meshing::testing::check_consistent(map).empty()) __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

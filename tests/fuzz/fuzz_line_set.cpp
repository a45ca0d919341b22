// libFuzzer target: parse_line_set must reject any input with scanmesh::Error, never crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/line_set.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto set =
        scanmesh::parse_line_set(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    // Whatever parses must format and parse back to the same set.
    if (!(scanmesh::parse_line_set(scanmesh::format_line_set(set), "round-trip") == set)) __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

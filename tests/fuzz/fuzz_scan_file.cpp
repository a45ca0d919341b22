// libFuzzer target: decode_scan must reject any input with scanmesh::Error, never crash or over-allocate.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/scan_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)scanmesh::decode_scan(std::span(data, size), "fuzz-input");
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

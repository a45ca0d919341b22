// libFuzzer target: decode_png_bytes must reject any input with scanmesh::Error, never crash or
// over-allocate.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)scanmesh::decode_png_bytes(std::span(data, size), "fuzz-input");
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

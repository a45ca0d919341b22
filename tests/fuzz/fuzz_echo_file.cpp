// libFuzzer target: decode_echo must reject any input with scanmesh::Error, never crash or over-allocate.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/echo_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)scanmesh::decode_echo(std::span(data, size), "fuzz-input");
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

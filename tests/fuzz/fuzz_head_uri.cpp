// libFuzzer target: parse_head_uri must accept or reject any string with scanmesh::ArgumentError, never
// crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/head_client.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)scanmesh::drivers::parse_head_uri(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const scanmesh::ArgumentError&) {
  }
  return 0;
}

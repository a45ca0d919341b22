// libFuzzer target: parse_modbus_uri must reject any input with scanmesh::Error, never crash; what parses
// must print canonically and parse back to the same endpoint.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto endpoint =
        scanmesh::drivers::parse_modbus_uri(std::string_view(reinterpret_cast<const char*>(data), size));
    if (!(scanmesh::drivers::parse_modbus_uri(scanmesh::drivers::to_uri(endpoint)) == endpoint))
      __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

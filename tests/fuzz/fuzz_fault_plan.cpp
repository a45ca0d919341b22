// libFuzzer target: parse_motion_fault_plan must reject any input with scanmesh::Error, never crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto plan = scanmesh::sim::parse_motion_fault_plan(
        std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    for (const auto& fault : plan.faults)
      if (fault.times < 1 || fault.skip < 0) __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

#include "scanmesh/protocol/device_error.hpp"

namespace scanmesh {

const char* to_string(DeviceFault fault) noexcept {
  switch (fault) {
    case DeviceFault::unreachable:
      return "unreachable";
    case DeviceFault::timeout:
      return "timeout";
    case DeviceFault::corrupt:
      return "corrupt";
    case DeviceFault::refused:
      return "refused";
    case DeviceFault::motion:
      return "motion";
    case DeviceFault::safety:
      return "safety";
    case DeviceFault::protocol:
      return "protocol";
    case DeviceFault::in_use:
      return "in use";
  }
  return "unknown";
}

}  // namespace scanmesh

#pragma once
// Errors at the device boundary: what a motion-controller or sensor-head client reports when the machine or
// the wire does not do what was asked. Shared by the drivers and the simulator's servers.
#include <string>

#include "scanmesh/base/error.hpp"

namespace scanmesh {

/// What went wrong with a device, in terms an operator can act on.
enum class DeviceFault {
  unreachable,  ///< the transport could not be opened or was lost (cable, address, power)
  timeout,      ///< no reply within the bound
  corrupt,      ///< a reply failed its CRC or framing check
  refused,      ///< the device answered with an exception / error status
  motion,       ///< an axis stalled, hit a limit or did not reach its target in time
  safety,       ///< e-stop pressed, door open or watchdog expired: motion stopped, laser off
  protocol,     ///< the device's answer makes no sense under the protocol (wrong identity, bad value)
  in_use,       ///< another session or host controls the device; it answers that session only
};
const char* to_string(DeviceFault fault) noexcept;

/// A device failure. what() is one line naming the device, what was asked and what to check.
class DeviceError : public Error {
 public:
  DeviceError(DeviceFault fault, const std::string& message) : Error(message), fault_(fault) {}
  DeviceFault fault() const noexcept { return fault_; }

 private:
  DeviceFault fault_;
};

}  // namespace scanmesh

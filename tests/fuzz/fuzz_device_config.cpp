// libFuzzer target: parse_device_config must reject any input with scanmesh::Error, never crash; whatever
// it accepts must write and read back to the same configuration.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/device_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanmesh::drivers;
  try {
    const DeviceConfig c =
        parse_device_config(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    const DeviceConfig b = parse_device_config(device_config_toml(c), "round-trip");
    if (b.motion.uri != c.motion.uri || b.motion.response_timeout_ms != c.motion.response_timeout_ms ||
        b.motion.read_retries != c.motion.read_retries || b.motion.heartbeat_ms != c.motion.heartbeat_ms ||
        b.motion.watchdog_ms != c.motion.watchdog_ms || b.head.uri != c.head.uri ||
        b.head.timeout_ms != c.head.timeout_ms)
      __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

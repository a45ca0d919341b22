#pragma once
// The device configuration: which motion controller and which sensor head the software talks to, and the
// bounds of every wait (docs/devices.md). A TOML file; unknown keys are errors, not silent defaults.
#include <filesystem>
#include <string>
#include <string_view>

namespace scanmesh::drivers {

/// The motion controller's transport and timing.
struct MotionSettings {
  /// modbus-tcp://HOST:PORT?unit=N, modbus-rtu:///dev/PATH?baud=N&parity=N|E|O&unit=N, or sim:// (the
  /// simulated scanner, in process).
  std::string uri = "sim://";
  int response_timeout_ms = 200;  ///< per Modbus request, 10..10000
  int read_retries = 2;           ///< reads only; a command that moves is never retried blindly. 0..10
  int heartbeat_ms = 250;         ///< how often the host writes the watchdog heartbeat, 20..10000
  int watchdog_ms = 1000;  ///< the controller's watchdog timeout, 50..10000; see worst_heartbeat_gap_ms
};

/// The longest the controller may go without a heartbeat while the link works: one heartbeat lost, and
/// the next one waiting behind another request that waits out its response timeout (and, on RTU, as long
/// again for a late reply to pass). The watchdog must be at least this, or a healthy session trips it.
constexpr int worst_heartbeat_gap_ms(int heartbeat_ms, int response_timeout_ms) {
  return 2 * heartbeat_ms + 2 * response_timeout_ms;
}

/// The sensor head's transport and timing.
struct HeadSettings {
  /// usb://VID:PID[?serial=S], tcp://HOST:PORT, or sim://.
  std::string uri = "sim://";
  int timeout_ms = 1000;  ///< per control request and per frame wait, 10..60000
};

struct DeviceConfig {
  MotionSettings motion;
  HeadSettings head;
};

/// Largest configuration file read; a larger one is refused before parsing.
inline constexpr std::size_t kMaxDeviceConfigBytes = 64 * 1024;

/// The default: both devices simulated, in process.
DeviceConfig default_device_config();

/// Parses a configuration (tables [motion] and [head], both optional; keys as above). Throws FileError
/// naming `source`, the line and the key for a syntax error, an unknown table or key, a value of the wrong
/// type or out of range, a URI whose scheme does not fit the device, or a watchdog shorter than
/// worst_heartbeat_gap_ms of the heartbeat and response timeout.
DeviceConfig parse_device_config(std::string_view text, const std::filesystem::path& source);

/// Reads and parses a configuration file (at most kMaxDeviceConfigBytes). Throws FileError.
DeviceConfig load_device_config(const std::filesystem::path& path);

/// The configuration as TOML that parse_device_config reads back to the same values.
std::string device_config_toml(const DeviceConfig& config);

}  // namespace scanmesh::drivers

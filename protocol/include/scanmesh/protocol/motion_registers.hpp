#pragma once
// The motion controller's Modbus register map, as data: the one definition the driver, the simulator and
// docs/protocol.md ("Motion controller (Modbus)") agree on. All registers are holding registers (function
// codes 0x03 read, 0x06 write single, 0x10 write multiple); addresses are 0-based protocol addresses.
// 32-bit values span two registers, HIGH WORD FIRST (at the lower address); encode/decode below is the only
// place that order is written.
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace scanmesh::motion {

enum class Access : std::uint8_t { read, read_write };

/// One register (count 1) or 32-bit register pair (count 2) of the map.
struct Register {
  std::string_view name;
  std::uint16_t address;
  std::uint16_t count;  ///< 1 (16 bit) or 2 (32 bit, high word first)
  Access access;
  bool is_signed;
  std::string_view unit;  ///< "counts", "counts/s", "ms", "bits", "code", "-" ...
  std::string_view description;
};

enum class Axis : std::uint8_t { turntable = 0, carriage = 1 };
inline constexpr std::array<Axis, 2> all_axes{Axis::turntable, Axis::carriage};
constexpr std::string_view axis_name(Axis axis) { return axis == Axis::turntable ? "turntable" : "carriage"; }

// Machine model (docs/hardware.md).
inline constexpr std::uint16_t vendor_id = 0x534D;         // "SM"
inline constexpr std::uint16_t model_id = 0x0C20;          // CLS-20 cylindrical laser scanner
inline constexpr std::uint16_t firmware_version = 0x0104;  // 1.4, major in the high byte
inline constexpr std::uint16_t protocol_version = 1;
// The CLS-20's machine constants: what the simulated controller reports by default. A host reads them from
// the controller (registers 8..15) instead of assuming them.
inline constexpr std::int32_t turntable_counts_per_rev = 51200;  // 200 full steps x 256 microsteps
inline constexpr std::int32_t carriage_counts_per_mm = 400;
inline constexpr double carriage_travel_mm = 400.0;
inline constexpr std::int32_t carriage_max_counts = 160000;     // 400 mm
inline constexpr std::int32_t max_velocity_counts = 1'000'000;  // |velocity| bound, counts/s
inline constexpr std::int32_t max_acceleration_counts = 4'000'000;
inline constexpr std::int32_t stop_deceleration_counts = 2'000'000;  // a stop command's ramp
inline constexpr std::uint16_t min_watchdog_ms = 50;
inline constexpr std::uint16_t max_watchdog_ms = 10000;
inline constexpr std::uint16_t default_watchdog_ms = 1000;

/// Per-axis register block: turntable at 64, carriage at 96; offsets below are relative to the block.
inline constexpr std::uint16_t axis_block_base(Axis axis) { return axis == Axis::turntable ? 64 : 96; }
inline constexpr std::uint16_t axis_block_size = 12;
namespace axis_offset {
inline constexpr std::uint16_t target = 0;
inline constexpr std::uint16_t velocity = 2;
inline constexpr std::uint16_t acceleration = 4;
inline constexpr std::uint16_t command = 6;
inline constexpr std::uint16_t status = 7;
inline constexpr std::uint16_t actual = 8;
inline constexpr std::uint16_t fault = 10;
inline constexpr std::uint16_t command_count = 11;
}  // namespace axis_offset

/// Values of an axis's command register.
enum class Command : std::uint16_t { none = 0, home = 1, move = 2, rotate = 3, stop = 4 };

/// Bits of an axis's status register.
namespace status_bit {
inline constexpr std::uint16_t homed = 1U << 0U;
inline constexpr std::uint16_t moving = 1U << 1U;
inline constexpr std::uint16_t in_position = 1U << 2U;
inline constexpr std::uint16_t at_home_switch = 1U << 3U;
inline constexpr std::uint16_t at_end_limit = 1U << 4U;
inline constexpr std::uint16_t stalled = 1U << 5U;
inline constexpr std::uint16_t fault = 1U << 6U;
inline constexpr std::uint16_t homing = 1U << 7U;
}  // namespace status_bit

/// Values of an axis's fault-code register (latched until a machine reset).
enum class AxisFault : std::uint16_t {
  none = 0,
  stall = 1,
  end_limit = 2,
  estop = 3,
  door = 4,
  watchdog = 5,
};

/// Values of the machine-command register.
enum class MachineCommand : std::uint16_t {
  none = 0,
  reset = 1,  ///< clear latched faults (refused while the e-stop is pressed or the door open)
  release =
      2,  ///< the host's orderly goodbye: both axes ramp to a stop, laser request off, watchdog disarmed
};

/// Modbus exception codes the controller answers with.
namespace exception_code {
inline constexpr std::uint8_t illegal_function = 0x01;  ///< function code other than 0x03, 0x06, 0x10
inline constexpr std::uint8_t illegal_address = 0x02;   ///< unmapped, read-only or half a 32-bit pair
inline constexpr std::uint8_t illegal_value = 0x03;     ///< out of range, unknown command
inline constexpr std::uint8_t device_failure = 0x04;    ///< motion refused: e-stop, door, watchdog, fault
inline constexpr std::uint8_t busy = 0x06;              ///< axis is homing, or another master holds control
}  // namespace exception_code

inline constexpr std::array<Register, 42> registers{{
    // identity
    {"vendor_id", 0, 1, Access::read, false, "-", "vendor id 0x534D"},
    {"model", 1, 1, Access::read, false, "-", "model id 0x0C20"},
    {"firmware_version", 2, 1, Access::read, false, "-", "firmware version, major in the high byte"},
    {"protocol_version", 3, 1, Access::read, false, "-", "register-map version, 1"},
    // machine
    {"estop", 16, 1, Access::read, false, "bool", "1 while the e-stop is pressed or its stop is latched"},
    {"door_open", 17, 1, Access::read, false, "bool", "1 while the door interlock is open"},
    {"watchdog_tripped", 18, 1, Access::read, false, "bool", "1 after the heartbeat watchdog expired"},
    {"laser_permit", 19, 1, Access::read, false, "bool", "interlock output the head's laser obeys"},
    {"laser_enable", 20, 1, Access::read_write, false, "bool", "host's laser request, cleared by any fault"},
    {"heartbeat", 21, 1, Access::read_write, false, "-", "host writes any value; arms the watchdog"},
    {"watchdog_timeout", 22, 1, Access::read_write, false, "ms", "heartbeat watchdog timeout, 50..10000"},
    {"machine_command", 23, 1, Access::read_write, false, "code", "1 = reset latched faults, 2 = release"},
    {"trigger_start", 24, 2, Access::read_write, true, "counts", "first turntable compare position"},
    {"trigger_interval", 26, 2, Access::read_write, true, "counts", "compare step, sign = direction"},
    {"trigger_count", 28, 2, Access::read_write, false, "-", "pulses to emit; writing re-arms"},
    {"trigger_counter", 30, 2, Access::read, false, "-", "pulses emitted since arming"},
    {"session", 32, 2, Access::read_write, false, "-", "the master's session key, random, nonzero"},
    {"control", 34, 1, Access::read, false, "code", "0 free, 1 held by the master reading it, 2 by another"},
    {"stop_deceleration", 36, 2, Access::read, false, "counts/s^2", "the ramp of a stop command, 2000000"},
    // turntable
    {"turntable_target", 64, 2, Access::read_write, true, "counts", "move target"},
    {"turntable_velocity", 66, 2, Access::read_write, true, "counts/s", "move speed; rotate speed+direction"},
    {"turntable_acceleration", 68, 2, Access::read_write, false, "counts/s^2", "ramp acceleration"},
    {"turntable_command", 70, 1, Access::read_write, false, "code", "1 home, 2 move, 3 rotate, 4 stop"},
    {"turntable_status", 71, 1, Access::read, false, "bits", "status bits"},
    {"turntable_actual", 72, 2, Access::read, true, "counts", "encoder position"},
    {"turntable_fault", 74, 1, Access::read, false, "code", "fault code"},
    {"turntable_command_count", 75, 1, Access::read, false, "-", "accepted commands, wraps at 65536"},
    // carriage
    {"carriage_target", 96, 2, Access::read_write, true, "counts", "move target, 0..160000"},
    {"carriage_velocity", 98, 2, Access::read_write, true, "counts/s", "move speed"},
    {"carriage_acceleration", 100, 2, Access::read_write, false, "counts/s^2", "ramp acceleration"},
    {"carriage_command", 102, 1, Access::read_write, false, "code", "1 home, 2 move, 4 stop"},
    {"carriage_status", 103, 1, Access::read, false, "bits", "status bits"},
    {"carriage_actual", 104, 2, Access::read, true, "counts", "encoder position"},
    {"carriage_fault", 106, 1, Access::read, false, "code", "fault code"},
    {"carriage_command_count", 107, 1, Access::read, false, "-", "accepted commands, wraps at 65536"},
    // spare identity words kept readable so a 16-register identity read works
    {"serial_high", 4, 2, Access::read, false, "-", "serial number"},
    {"build_date", 6, 2, Access::read, false, "yyyymmdd", "firmware build date"},
    {"turntable_counts_per_rev", 8, 2, Access::read, false, "counts", "51200"},
    {"carriage_counts_per_mm", 10, 1, Access::read, false, "counts/mm", "400"},
    {"carriage_travel", 11, 2, Access::read, false, "counts", "160000"},
    {"axis_count", 13, 1, Access::read, false, "-", "2"},
    {"max_velocity", 14, 2, Access::read, false, "counts/s", "fastest commanded speed, 1000000"},
}};

/// Highest mapped address + 1.
inline constexpr std::uint16_t register_space = 108;

constexpr std::optional<Register> find_register(std::string_view name) {
  for (const auto& r : registers)
    if (r.name == name) return r;
  return std::nullopt;
}
/// The register whose span contains `address`, if any.
constexpr std::optional<Register> register_at(std::uint16_t address) {
  for (const auto& r : registers)
    if (address >= r.address && address < r.address + r.count) return r;
  return std::nullopt;
}
constexpr std::uint16_t axis_register(Axis axis, std::uint16_t offset) {
  return static_cast<std::uint16_t>(axis_block_base(axis) + offset);
}

/// 32-bit word order: high word at the lower address.
constexpr void encode32(std::uint32_t value, std::uint16_t* words) {
  words[0] = static_cast<std::uint16_t>(value >> 16U);
  words[1] = static_cast<std::uint16_t>(value & 0xFFFFU);
}
constexpr std::uint32_t decode32(const std::uint16_t* words) {
  return (static_cast<std::uint32_t>(words[0]) << 16U) | words[1];
}
constexpr void encode_i32(std::int32_t value, std::uint16_t* words) {
  encode32(static_cast<std::uint32_t>(value), words);
}
constexpr std::int32_t decode_i32(const std::uint16_t* words) {
  return static_cast<std::int32_t>(decode32(words));
}

}  // namespace scanmesh::motion

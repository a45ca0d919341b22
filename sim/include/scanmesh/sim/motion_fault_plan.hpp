#pragma once
// The fault plan of the simulated motion controller: what goes wrong, on the wire (replies withheld,
// corrupted, refused, delayed, connections dropped) and in the machine (stall, limit, e-stop, door,
// watchdog). Faults are injected by the simulator, never by the client (STYLE.md, device code).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/protocol/motion_registers.hpp"

namespace scanmesh::sim {

enum class MotionFaultKind : std::uint8_t {
  // wire faults: matched against requests (optional address / function filter), `skip` matching requests
  // pass first, then `times` requests are hit
  no_reply,    ///< the request is received and ignored (the client times out); writes are not applied
  exception,   ///< answered with exception `code` instead of being applied
  slow_reply,  ///< applied, answered after `delay_ms` (wall time)
  crc_error,   ///< applied, the RTU reply's last CRC byte is flipped in the line (no effect over TCP)
  disconnect,  ///< not applied; the connection is dropped and the line dead for `duration_ms` (wall time)
  // machine faults: `after_move_ms` machine milliseconds after the next motion command starts (on `axis`,
  // or on any axis when none is given)
  stall,            ///< the axis stops dead and reports a stall
  limit_hit,        ///< the axis's end-limit switch closes where it is (an obstruction)
  estop,            ///< the e-stop is pressed; released again after `release_after_ms` if given
  door_open,        ///< the door opens; closes again after `release_after_ms` if given
  watchdog_expiry,  ///< heartbeats are ignored from then on until the watchdog has tripped
};
const char* to_string(MotionFaultKind kind) noexcept;

struct MotionFault {
  MotionFaultKind kind = MotionFaultKind::no_reply;
  std::optional<std::uint16_t> address;    ///< wire: requests whose register span contains it
  std::optional<std::uint8_t> function;    ///< wire: 3, 6 or 16
  int skip = 0;                            ///< wire: matching requests let through first
  int times = 1;                           ///< wire: matching requests hit
  std::uint8_t code = 0;                   ///< exception: the exception code
  int delay_ms = 0;                        ///< slow_reply
  int duration_ms = 0;                     ///< disconnect
  std::optional<motion::Axis> axis;        ///< machine faults
  double after_move_ms = 0.0;              ///< machine faults
  std::optional<double> release_after_ms;  ///< estop, door_open

  bool is_wire() const noexcept { return kind <= MotionFaultKind::disconnect; }
};

struct MotionFaultPlan {
  std::vector<MotionFault> faults;
};

/// Largest plan accepted, in bytes: a plan is a few dozen faults, and a bound keeps /dev/zero or a
/// runaway generator from exhausting memory.
inline constexpr std::size_t max_fault_plan_bytes = 1 << 20;

/// Parses the JSON form (docs/protocol.md, "Fault plan"): {"faults": [{"kind": "stall", ...}, ...]}.
/// Strict: unknown or misplaced keys, wrong types and out-of-range values throw scanmesh::Error whose
/// message starts with `source` and names the key, e.g. `plan.json: faults[1] (stall): unknown key "axs"`.
MotionFaultPlan parse_motion_fault_plan(std::string_view json, const std::string& source);
/// Reads and parses a plan file, which must be a regular file of at most max_fault_plan_bytes; FileError
/// when it is not or cannot be read, Error as above.
MotionFaultPlan load_motion_fault_plan(const std::filesystem::path& path);

}  // namespace scanmesh::sim

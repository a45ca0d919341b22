#pragma once
// Client of the scanner's motion controller (docs/protocol.md, "Motion controller (Modbus)") on libmodbus,
// over TCP or RTU: the axes in physical units (turntable degrees, carriage mm), the safety inputs, the laser
// permit and the position-compare trigger.
//
// Contract: every call is bounded in time (response timeout per request, computed bounds per wait). Reads
// are retried (bounded, reconnecting between attempts); a command that moves is never sent twice -- after a
// lost reply the client re-reads the axis's command counter to learn whether it was applied. Every failure
// throws scanmesh::DeviceError with an operator message, after the client has tried to stop both axes and
// switch the laser request off (the controller enforces the same on e-stop, door and watchdog).
// Thread-safe: calls are serialised on one connection; once a command armed the watchdog, a heartbeat
// thread keeps it fed.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "scanmesh/drivers/motion_endpoint.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/protocol/motion_registers.hpp"

struct _modbus;  // NOLINT(bugprone-reserved-identifier): libmodbus names its context so (modbus_t)

namespace scanmesh::drivers {

using motion::Axis;

struct MotionIdentity {
  std::uint16_t vendor_id = 0;
  std::uint16_t model = 0;
  std::uint16_t firmware_version = 0;  ///< major in the high byte
  std::uint16_t protocol_version = 0;
  std::uint32_t serial = 0;
};

/// What the controller reports of its build (registers 8..15): the host converts with these, never with
/// compiled-in numbers, so a machine with other gearing or a shorter carriage is driven right.
struct MachineConstants {
  std::int32_t turntable_counts_per_rev = 0;
  std::int32_t carriage_counts_per_mm = 0;
  std::int32_t carriage_travel_counts = 0;
  std::int32_t max_velocity_counts = 0;       ///< counts/s
  std::int32_t stop_deceleration_counts = 0;  ///< counts/s², the ramp of a stop command
  double carriage_travel_mm() const noexcept {
    return carriage_counts_per_mm > 0 ? double(carriage_travel_counts) / carriage_counts_per_mm : 0.0;
  }
};

struct AxisStatus {
  bool homed = false, moving = false, in_position = false, at_home_switch = false, at_end_limit = false,
       stalled = false, fault = false, homing = false;
  motion::AxisFault fault_code = motion::AxisFault::none;
  std::int32_t counts = 0;  ///< encoder position
  double position = 0.0;    ///< degrees (turntable) or mm (carriage)
  std::uint16_t command_count = 0;
};

struct MachineState {
  bool estop = false, door_open = false, watchdog_tripped = false, laser_permit = false, laser_enable = false;
};

struct MotionOptions {
  int read_attempts = 3;                                            ///< attempts per read (1 + retries), >= 1
  std::chrono::milliseconds heartbeat_period{100};                  ///< 0: no heartbeat thread
  std::uint16_t watchdog_timeout_ms = motion::default_watchdog_ms;  ///< written at connect
  std::chrono::milliseconds poll_period{5};                         ///< status polling while waiting
  /// The heartbeat proves the host's control loop is alive, not only its heartbeat thread: when no call
  /// was made on the client (or note_progress()) for this long, the heartbeat is withheld, so the
  /// controller's watchdog stops a machine whose control loop hung. 0: feed whatever the loop does.
  std::chrono::milliseconds liveness{2000};
};

/// Speed and ramp of one move, in the axis's units per second (and per second squared); 0 = default.
struct MoveProfile {
  double velocity = 0.0;
  double acceleration = 0.0;
};

class MotionController {
 public:
  /// Connects, reads and checks the identity. The first command that moves, lases or resets arms the
  /// watchdog (its timeout, a heartbeat) and starts the heartbeat thread; a client that only reads never
  /// writes to the controller. Throws
  /// ArgumentError for a watchdog shorter than worst_heartbeat_gap_ms of the heartbeat and the URI's
  /// response timeout.
  /// Throws DeviceError (unreachable, timeout, protocol).
  explicit MotionController(const ModbusEndpoint& endpoint, const MotionOptions& options = {});
  /// Stops the heartbeat and, when this client armed the watchdog, asks for laser off and both axes
  /// stopped, then releases the controller (its watchdog disarmed: machine_command 2), all best effort;
  /// closes the connection.
  ~MotionController();
  MotionController(const MotionController&) = delete;
  MotionController& operator=(const MotionController&) = delete;

  const MotionIdentity& identity() const noexcept { return identity_; }
  /// The machine constants read when the client was made.
  const MachineConstants& machine() const noexcept { return machine_; }
  const ModbusEndpoint& endpoint() const noexcept { return endpoint_; }

  MachineState machine_state();
  AxisStatus status(Axis axis);

  /// Homes the axis and waits (bound from the travel and homing speed).
  void home(Axis axis);
  /// Moves to `position` (degrees / mm) and waits until in position; the bound is 1.5x the profile's time
  /// plus 2 s. The axis must be homed.
  void move_absolute(Axis axis, double position, const MoveProfile& profile = {});
  void move_relative(Axis axis, double delta, const MoveProfile& profile = {});
  /// Starts a move and returns once the controller accepted it; wait_move() waits for it.
  void start_move_absolute(Axis axis, double position, const MoveProfile& profile = {});
  void wait_move(Axis axis);
  /// Turns the turntable continuously at `velocity` deg/s (sign = direction) until stop().
  void rotate_continuous(double velocity, double acceleration = 0.0);
  /// Decelerates both axes to rest and waits (bounded).
  void stop();
  /// Requests the laser (permit follows when the interlock is closed) or drops the request.
  void set_laser(bool on);
  /// Clears latched faults (e-stop released, door closed, watchdog, stall, limit). Throws DeviceError
  /// (safety) naming what still holds the machine.
  void reset();

  /// Position-compare trigger on the turntable: pulses at start + k * interval counts, k < count.
  void configure_trigger(std::int32_t start_counts, std::int32_t interval_counts, std::uint32_t count);
  /// The same in degrees; throws ArgumentError when interval is not a whole number of counts.
  void configure_trigger_degrees(double start, double interval, std::uint32_t count);
  std::uint32_t trigger_counter();

  /// A check every wait for motion (home and the moves; not stop's) calls as it polls: it throws to end the
  /// wait (a Ctrl-C's Cancelled), and the client then switches the laser off and stops both axes before the
  /// exception goes on. Set it before the waits it should interrupt; empty: none.
  void set_interrupt(std::function<void()> check) { interrupt_ = std::move(check); }

  /// The heartbeat thread's last failure, if its last write failed or it withheld the heartbeat.
  std::optional<std::string> heartbeat_error();
  /// Tells the client the control loop is alive without a request: a loop that spends a while on another
  /// device (the head's frames during a scan) calls it, so the heartbeat goes on (MotionOptions::liveness).
  void note_progress() noexcept;

  /// Whether this client armed the watchdog (it commanded something); only then do its faults and its
  /// close stop the machine.
  bool armed() const noexcept { return armed_; }

  /// Encoder counts per degree (turntable) or per mm (carriage), from the machine constants.
  double counts_per_unit(Axis axis) const noexcept;

 private:
  struct Pending {
    std::int32_t target = 0;
    double bound_s = 0.0;
    bool active = false;
  };

  void connect_locked();
  void stop_write_noexcept(std::uint16_t address, std::uint16_t value) noexcept;
  void check_machine_constants() const;
  void recover_locked();
  [[noreturn]] void throw_io(int error, const std::string& what, int attempts);
  void read(std::uint16_t address, std::uint16_t count, std::uint16_t* out, const std::string& what);
  void write(std::uint16_t address, std::uint16_t count, const std::uint16_t* values, const std::string& what,
             bool may_retry);
  void send_motion(Axis axis, motion::Command command, std::int32_t target, std::int32_t velocity,
                   std::uint32_t acceleration, const std::string& what);
  /// Whether the controller says another master holds control (register `control` = 2).
  bool held_by_another();
  /// "<what> refused: another session controls the scanner …".
  std::string another_holds_control(const std::string& what) const;
  [[noreturn]] void explain_refusal(Axis axis, motion::Command command, const std::string& what,
                                    const std::string& answer);
  void wait_for(Axis axis, std::int32_t target, double bound_s, bool homing);
  void safe_stop() noexcept;
  template <class F>
  auto guarded(F&& f) -> decltype(f());
  void heartbeat_loop();
  void arm();
  void release() noexcept;
  /// Between a request's attempts, with the connection held: writes the heartbeat when one is due.
  void feed_watchdog_locked() noexcept;
  std::string unit_text(Axis axis, double value) const;

  ModbusEndpoint endpoint_;
  MotionOptions options_;
  std::string uri_;
  MotionIdentity identity_;
  MachineConstants machine_;
  std::mutex io_;           // guards ctx_, connected_ and every request
  _modbus* ctx_ = nullptr;  // owned (modbus_free)
  bool connected_ = false;
  std::function<void()> interrupt_;
  std::uint32_t session_key_ = 0;  // written on every connection: control follows it across reconnects
  int last_exception_ = 0;         // the Modbus exception code of the last refusal (explain_refusal reads it)
  std::mutex arm_mutex_;
  std::atomic<bool> armed_{false};
  std::atomic<bool> key_wanted_{false};  // set by the first arm(): connections then write the session key
  std::uint16_t heartbeat_value_ = 0;
  std::chrono::steady_clock::time_point last_beat_{};  // the last heartbeat the controller answered; io_
  std::atomic<std::chrono::steady_clock::rep> last_progress_{0};  // the control loop's last call
  Pending pending_[2];
  std::mutex heartbeat_mutex_;  // guards stop_heartbeat_, heartbeat_error_
  std::condition_variable heartbeat_cv_;
  bool stop_heartbeat_ = false;
  std::optional<std::string> heartbeat_error_;
  std::thread heartbeat_;
};

}  // namespace scanmesh::drivers

#include "scanmesh/drivers/motion_controller.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <modbus/modbus.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <random>

#include "resolve.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/device_config.hpp"

namespace scanmesh::drivers {

namespace reg = motion;
namespace off = motion::axis_offset;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::uint16_t machine_base = 16;  // estop .. machine_command
constexpr std::uint16_t machine_words = 8;
constexpr std::uint16_t kHeartbeatRegister = 21;
constexpr std::uint16_t kSessionRegister = 32;
constexpr std::uint16_t kControlRegister = 34;

struct AxisDefaults {
  double velocity, acceleration, home_velocity, travel;
};
AxisDefaults defaults(Axis axis, const MachineConstants& m) {
  if (axis == Axis::turntable) return {90.0, 360.0, 180.0, 360.0};
  return {50.0, 200.0, 40.0, m.carriage_travel_mm()};
}

/// Time of a trapezoidal (or triangular) profile over `distance`.
double profile_seconds(double distance, double velocity, double acceleration) {
  distance = std::fabs(distance);
  if (distance * acceleration >= velocity * velocity) return distance / velocity + velocity / acceleration;
  return 2.0 * std::sqrt(distance / acceleration);
}

const char* exception_name(int code) {
  switch (code) {
    case reg::exception_code::illegal_function:
      return "illegal function";
    case reg::exception_code::illegal_address:
      return "illegal data address";
    case reg::exception_code::illegal_value:
      return "illegal data value";
    case reg::exception_code::device_failure:
      return "device failure";
    case reg::exception_code::busy:
      return "device busy";
    default:
      return "unknown exception";
  }
}

bool is_exception(int error) { return error > MODBUS_ENOBASE && error <= EMBXGTAR; }

AxisStatus decode_status(const std::uint16_t* block, double counts_per_unit) {
  namespace sb = reg::status_bit;
  AxisStatus s;
  const std::uint16_t bits = block[off::status];
  s.homed = (bits & sb::homed) != 0;
  s.moving = (bits & sb::moving) != 0;
  s.in_position = (bits & sb::in_position) != 0;
  s.at_home_switch = (bits & sb::at_home_switch) != 0;
  s.at_end_limit = (bits & sb::at_end_limit) != 0;
  s.stalled = (bits & sb::stalled) != 0;
  s.fault = (bits & sb::fault) != 0;
  s.homing = (bits & sb::homing) != 0;
  s.fault_code = static_cast<reg::AxisFault>(block[off::fault]);
  s.counts = reg::decode_i32(block + off::actual);
  s.position = s.counts / counts_per_unit;
  s.command_count = block[off::command_count];
  return s;
}

/// A random nonzero session key: two clients drawing the same one is a one-in-four-billion chance.
std::uint32_t new_session_key() {
  std::random_device entropy;
  std::uint32_t key = 0;
  while (key == 0) key = entropy();
  return key;
}

}  // namespace

double MotionController::counts_per_unit(Axis axis) const noexcept {
  return axis == Axis::turntable ? machine_.turntable_counts_per_rev / 360.0
                                 : static_cast<double>(machine_.carriage_counts_per_mm);
}

std::string MotionController::unit_text(Axis axis, double value) const {
  return axis == Axis::turntable ? fmt::format("{:.2f}°", value) : fmt::format("{:.2f} mm", value);
}

MotionController::MotionController(const ModbusEndpoint& endpoint, const MotionOptions& options)
    : endpoint_(endpoint), options_(options), uri_(to_uri(endpoint)), session_key_(new_session_key()) {
  if (options_.read_attempts < 1) throw ArgumentError("MotionOptions: read_attempts must be at least 1");
  if (options_.heartbeat_period.count() > 0) {
    const int gap = worst_heartbeat_gap_ms(int(options_.heartbeat_period.count()), endpoint_.timeout_ms);
    if (options_.watchdog_timeout_ms < gap)
      throw ArgumentError(fmt::format(
          "MotionOptions: a {} ms watchdog is shorter than the {} ms a {} ms heartbeat with a {} ms response "
          "timeout can leave it waiting",
          options_.watchdog_timeout_ms, gap, options_.heartbeat_period.count(), endpoint_.timeout_ms));
  }
  if (endpoint_.transport == ModbusEndpoint::Transport::tcp) {
    // libmodbus takes a dotted IPv4 address only (modbus_new_tcp) or resolves without a bound
    // (modbus_new_tcp_pi): the name is resolved here, within the response timeout.
    const sockaddr_in address = resolve_ipv4(endpoint_.host, static_cast<std::uint16_t>(endpoint_.port),
                                             std::chrono::milliseconds(endpoint_.timeout_ms),
                                             fmt::format("motion controller at {}", uri_));
    std::array<char, INET_ADDRSTRLEN> dotted{};
    ::inet_ntop(AF_INET, &address.sin_addr, dotted.data(), dotted.size());
    ctx_ = modbus_new_tcp(dotted.data(), endpoint_.port);
  } else {
    ctx_ = modbus_new_rtu(endpoint_.device.c_str(), endpoint_.baud, endpoint_.parity, endpoint_.data_bits,
                          endpoint_.stop_bits);
  }
  if (ctx_ == nullptr)
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("motion controller at {}: cannot set up the connection: {}", uri_,
                                  modbus_strerror(errno)));
  modbus_set_slave(ctx_, endpoint_.unit);
  const auto timeout_us = static_cast<std::uint32_t>(endpoint_.timeout_ms) * 1000U;
  modbus_set_response_timeout(ctx_, timeout_us / 1000000U, timeout_us % 1000000U);
  modbus_set_byte_timeout(ctx_, 0, 50000);
  try {
    std::array<std::uint16_t, 16> id{};
    read(0, 16, id.data(), "the identity and machine constants");
    identity_ = {id[0], id[1], id[2], id[3], reg::decode32(id.data() + 4)};
    if (identity_.vendor_id != reg::vendor_id || identity_.protocol_version != reg::protocol_version)
      throw DeviceError(
          DeviceFault::protocol,
          fmt::format("device at {} is not a scanmesh motion controller speaking protocol {} "
                      "(vendor 0x{:04X}, protocol {}): check the address and unit id",
                      uri_, reg::protocol_version, identity_.vendor_id, identity_.protocol_version));
    std::array<std::uint16_t, 2> stop{};
    read(36, 2, stop.data(), "the stop deceleration");
    machine_ = {static_cast<std::int32_t>(reg::decode32(id.data() + 8)), id[10],
                static_cast<std::int32_t>(reg::decode32(id.data() + 11)),
                static_cast<std::int32_t>(reg::decode32(id.data() + 14)),
                static_cast<std::int32_t>(reg::decode32(stop.data()))};
    check_machine_constants();
  } catch (...) {
    if (connected_) modbus_close(ctx_);
    modbus_free(ctx_);
    throw;
  }
}

void MotionController::check_machine_constants() const {
  // Sane bounds for any turntable scanner this protocol drives; outside them the registers are not what
  // this client takes them for, and converting with them would move the machine wrongly.
  const MachineConstants& m = machine_;
  const auto refuse = [&](const std::string& what) {
    throw DeviceError(DeviceFault::protocol,
                      fmt::format("motion controller at {} reports {}: not a machine this client can drive; "
                                  "check the controller's configuration",
                                  uri_, what));
  };
  if (m.turntable_counts_per_rev < 360 || m.turntable_counts_per_rev > 100'000'000)
    refuse(fmt::format("{} turntable counts per revolution (360 .. 100000000)", m.turntable_counts_per_rev));
  if (m.carriage_counts_per_mm < 1 || m.carriage_counts_per_mm > 100'000)
    refuse(fmt::format("{} carriage counts per mm (1 .. 100000)", m.carriage_counts_per_mm));
  if (m.carriage_travel_counts < 1)
    refuse(fmt::format("a carriage travel of {} counts", m.carriage_travel_counts));
  if (m.max_velocity_counts < 1) refuse(fmt::format("a top speed of {} counts/s", m.max_velocity_counts));
  if (m.stop_deceleration_counts < 1)
    refuse(fmt::format("a stop deceleration of {} counts/s²", m.stop_deceleration_counts));
}

// A session that only reads (a status from a second shell) writes nothing: it neither arms the watchdog,
// which would trip a second after it left, nor stops or releases anything another session runs.
void MotionController::arm() {
  const std::lock_guard once(arm_mutex_);
  if (armed_) return;
  if (!key_wanted_) {
    // From now on every connection names this client's session; this one too, before it takes control.
    key_wanted_ = true;
    std::array<std::uint16_t, 2> key{};
    reg::encode32(session_key_, key.data());
    write(kSessionRegister, 2, key.data(), "the session key", true);
  }
  const std::uint16_t timeout = options_.watchdog_timeout_ms;
  std::uint16_t beat = 0;
  {
    const std::lock_guard lock(io_);
    beat = static_cast<std::uint16_t>(heartbeat_value_ + 1);
  }
  try {
    write(22, 1, &timeout, "the watchdog timeout", true);
    write(21, 1, &beat, "the heartbeat", true);
  } catch (const DeviceError& e) {
    if (e.fault() == DeviceFault::refused && last_exception_ == reg::exception_code::busy &&
        held_by_another())
      throw DeviceError(DeviceFault::in_use, another_holds_control("taking control of the scanner"));
    throw;
  }
  {
    const std::lock_guard lock(io_);
    heartbeat_value_ = beat;
  }
  {
    const std::lock_guard lock(io_);
    last_beat_ = std::chrono::steady_clock::now();
  }
  armed_ = true;
  if (options_.heartbeat_period.count() > 0) heartbeat_ = std::thread([this] { heartbeat_loop(); });
}

MotionController::~MotionController() {
  {
    std::lock_guard lock(heartbeat_mutex_);
    stop_heartbeat_ = true;
  }
  heartbeat_cv_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
  if (armed_) {
    safe_stop();
    release();
  }
  std::lock_guard lock(io_);
  if (connected_) modbus_close(ctx_);
  modbus_free(ctx_);
}

void MotionController::release() noexcept {
  // The orderly goodbye: the controller disarms the watchdog, so the next session finds the machine ready
  // instead of latched in a watchdog fault a second after this one ended. Best effort: a controller that
  // does not hear it trips its watchdog instead, which stops it as well.
  const std::uint16_t release = static_cast<std::uint16_t>(reg::MachineCommand::release);
  try {
    write(23, 1, &release, "the release", false);
  } catch (const Error&) {
  }
}

void MotionController::heartbeat_loop() {
  std::unique_lock lock(heartbeat_mutex_);
  while (!stop_heartbeat_) {
    heartbeat_cv_.wait_for(lock, options_.heartbeat_period, [this] { return stop_heartbeat_; });
    if (stop_heartbeat_) break;
    lock.unlock();
    std::optional<std::string> failure;
    const auto idle =
        std::chrono::steady_clock::now() -
        std::chrono::steady_clock::time_point(std::chrono::steady_clock::duration(last_progress_));
    if (options_.liveness.count() > 0 && idle > options_.liveness) {
      // The control loop made no call for longer than the liveness window: it may have hung with the
      // laser permitted and an axis turning. No heartbeat, so the controller's watchdog stops the machine.
      lock.lock();
      heartbeat_error_ =
          fmt::format("heartbeat withheld: the control loop made no request for {:.1f} s (liveness {} ms)",
                      std::chrono::duration<double>(idle).count(), options_.liveness.count());
      continue;
    }
    try {
      std::uint16_t value = 0;
      {
        std::lock_guard io_lock(io_);
        value = ++heartbeat_value_;
      }
      write(21, 1, &value, "the heartbeat", false);
      std::lock_guard io_lock(io_);
      last_beat_ = std::chrono::steady_clock::now();
    } catch (const DeviceError& e) {
      failure = e.what();
    }
    lock.lock();
    heartbeat_error_ = failure;
  }
}

void MotionController::feed_watchdog_locked() noexcept {
  if (options_.heartbeat_period.count() <= 0 || !armed_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_beat_ < options_.heartbeat_period) return;
  try {
    connect_locked();
  } catch (const Error&) {
    return;  // the link is down: the retry that follows will say so
  }
  if (modbus_write_register(ctx_, 21, ++heartbeat_value_) == 1) {
    last_beat_ = now;
  } else {
    recover_locked();
  }
}

std::optional<std::string> MotionController::heartbeat_error() {
  std::lock_guard lock(heartbeat_mutex_);
  return heartbeat_error_;
}

void MotionController::connect_locked() {
  if (connected_) return;
  if (modbus_connect(ctx_) != 0) {
    const int error = errno;
    modbus_close(ctx_);
    errno = error;
    throw DeviceError(
        DeviceFault::unreachable,
        fmt::format("motion controller at {} is unreachable ({}): check the cable, the address and "
                    "that the controller is powered",
                    uri_, modbus_strerror(error)));
  }
  if (endpoint_.rs485 && modbus_rtu_set_serial_mode(ctx_, MODBUS_RTU_RS485) != 0) {
    const int error = errno;
    modbus_close(ctx_);
    throw DeviceError(
        DeviceFault::unreachable,
        fmt::format("motion controller at {}: the serial port cannot be put in RS-485 mode ({}): "
                    "use an RS-485 adapter whose driver supports it, or mode=rs232",
                    uri_, modbus_strerror(error)));
  }
  connected_ = true;
  if (endpoint_.transport == ModbusEndpoint::Transport::rtu) modbus_flush(ctx_);
  // Every connection of a client that commands first says whose it is, so control taken on one survives
  // a reconnect after a lost reply (docs/protocol.md, "One controlling master"); a client that only reads
  // writes nothing at all. Best effort: a device that refuses it is not a scanmesh controller, and the
  // identity check says so more clearly than this write would.
  if (!key_wanted_) return;
  std::array<std::uint16_t, 2> key{};
  reg::encode32(session_key_, key.data());
  if (modbus_write_registers(ctx_, kSessionRegister, 2, key.data()) != 2 && !is_exception(errno)) {
    // A lost reply or a dropped line: this connection is not usable, as if the connect had failed.
    const int error = errno;
    modbus_close(ctx_);
    connected_ = false;
    throw DeviceError(
        error == ETIMEDOUT ? DeviceFault::timeout : DeviceFault::unreachable,
        fmt::format("motion controller at {} did not answer on a new connection ({}): check the "
                    "cable and that the controller is powered",
                    uri_, modbus_strerror(error)));
  }
}

// After a failed request: TCP reconnects on the next request (a late reply dies with the old socket); RTU
// waits out one response timeout and flushes, so a late reply is not taken for the next one.
void MotionController::recover_locked() {
  if (!connected_) return;
  if (endpoint_.transport == ModbusEndpoint::Transport::tcp) {
    modbus_close(ctx_);
    connected_ = false;
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(endpoint_.timeout_ms));
    modbus_flush(ctx_);
  }
}

void MotionController::throw_io(int error, const std::string& what, int attempts) {
  const std::string tries = attempts == 1 ? "1 attempt" : fmt::format("{} attempts", attempts);
  if (error == ETIMEDOUT)
    throw DeviceError(
        DeviceFault::timeout,
        fmt::format("motion controller at {}: no reply to {} within {:.2f} s ({}): check the cable, "
                    "the unit id and the controller's power",
                    uri_, what, endpoint_.timeout_ms / 1000.0, tries));
  if (error == EMBBADCRC)
    throw DeviceError(
        DeviceFault::corrupt,
        fmt::format("motion controller at {}: the reply to {} failed its CRC check ({}): check the "
                    "RS-485 wiring, its termination and the baud rate",
                    uri_, what, tries));
  if (error == EMBBADDATA || error == EMBBADEXC || error == EMBUNKEXC || error == EMBMDATA ||
      error == EMBBADSLAVE)
    throw DeviceError(
        DeviceFault::protocol,
        fmt::format("motion controller at {}: malformed reply to {} ({}, {}): check that only one "
                    "device answers at this address",
                    uri_, what, modbus_strerror(error), tries));
  if (is_exception(error)) {
    const int code = error - MODBUS_ENOBASE;
    last_exception_ = code;
    throw DeviceError(DeviceFault::refused,
                      fmt::format("motion controller at {} refused {}: {} (exception {})", uri_, what,
                                  exception_name(code), code));
  }
  throw DeviceError(
      DeviceFault::unreachable,
      fmt::format("motion controller at {}: connection lost during {} ({}, {}): check the cable and "
                  "that the controller is powered",
                  uri_, what, modbus_strerror(error), tries));
}

void MotionController::read(std::uint16_t address, std::uint16_t count, std::uint16_t* out,
                            const std::string& what) {
  int error = 0;
  // The connection is held for one attempt at a time, and before each attempt a heartbeat that is due goes
  // out from here (a mutex is not fair: the heartbeat thread, waiting for it, need not get it), so neither
  // a request that waits out its retries nor a stream of slow requests starves the watchdog
  // (worst_heartbeat_gap_ms).
  for (int attempt = 1; attempt <= options_.read_attempts; ++attempt) {
    std::unique_lock lock(io_);
    try {
      connect_locked();
    } catch (const DeviceError&) {
      error = errno == 0 ? ECONNREFUSED : errno;
      if (attempt == options_.read_attempts) throw;
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(endpoint_.timeout_ms));
      continue;
    }
    feed_watchdog_locked();
    const int rc = modbus_read_registers(ctx_, address, count, out);
    if (rc == count) return;
    error = rc < 0 ? errno : EMBBADDATA;
    if (is_exception(error)) throw_io(error, what, attempt);  // an answer, not a transport failure
    recover_locked();
  }
  throw_io(error, what, options_.read_attempts);
}

void MotionController::write(std::uint16_t address, std::uint16_t count, const std::uint16_t* values,
                             const std::string& what, bool may_retry) {
  const int attempts = may_retry ? options_.read_attempts : 1;
  int error = 0;
  for (int attempt = 1; attempt <= attempts; ++attempt) {
    std::unique_lock lock(io_);  // one attempt at a time, as in read()
    try {
      connect_locked();
    } catch (const DeviceError&) {
      if (attempt == attempts) throw;
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(endpoint_.timeout_ms));
      continue;
    }
    if (address != kHeartbeatRegister) feed_watchdog_locked();
    const int rc = count == 1 ? modbus_write_register(ctx_, address, values[0])
                              : modbus_write_registers(ctx_, address, count, values);
    if (rc == count) return;
    error = rc < 0 ? errno : EMBBADDATA;
    if (is_exception(error)) throw_io(error, what, attempt);
    recover_locked();
  }
  throw_io(error, what, attempts);
}

void MotionController::safe_stop() noexcept {
  if (!armed_) return;  // this client commanded nothing: what runs is another session's
  const std::uint16_t stop_code = static_cast<std::uint16_t>(reg::Command::stop);
  const std::uint16_t off_value = 0;
  // The laser first: it is the hazard to a person, and the stops behind it could each wait out a timeout.
  // Best effort each: the controller's watchdog stops the machine on its own when the host is gone.
  stop_write_noexcept(20, off_value);
  for (const Axis axis : reg::all_axes)
    stop_write_noexcept(reg::axis_register(axis, off::command), stop_code);
}

// One write of the safe stop, sent whatever state the link is in. It does not wait for the session key
// (nor feed the watchdog) first: any connection may switch the laser request off and stop an axis, and a
// controller that does not answer the key may still take these. A connection opened here is closed after,
// so that the next command reconnects as this session (with its key, and on RTU its RS-485 mode and
// flush). A write that an open connection did not get answered goes once more on a new one: the old one
// may have died unnoticed (a controller that restarted).
void MotionController::stop_write_noexcept(std::uint16_t address, std::uint16_t value) noexcept {
  const std::lock_guard lock(io_);
  for (int attempt = 0; attempt < 2; ++attempt) {
    bool fresh = false;
    if (!connected_) {
      if (modbus_connect(ctx_) != 0 ||
          (endpoint_.rs485 && modbus_rtu_set_serial_mode(ctx_, MODBUS_RTU_RS485) != 0)) {
        modbus_close(ctx_);
        return;
      }
      connected_ = fresh = true;
      if (endpoint_.transport == ModbusEndpoint::Transport::rtu) modbus_flush(ctx_);
    }
    const bool answered = modbus_write_register(ctx_, address, value) == 1 || is_exception(errno);
    if (fresh || !answered) {
      modbus_close(ctx_);
      connected_ = false;
    }
    if (answered || fresh) return;
  }
}

void MotionController::note_progress() noexcept {
  last_progress_ = std::chrono::steady_clock::now().time_since_epoch().count();
}

template <class F>
auto MotionController::guarded(F&& f) -> decltype(f()) {
  note_progress();
  try {
    return f();
  } catch (...) {  // a device's failure, an interrupt, or anything else: the machine is left safe first
    safe_stop();
    throw;
  }
}

MachineState MotionController::machine_state() {
  return guarded([&] {
    std::array<std::uint16_t, machine_words> w{};
    read(machine_base, machine_words, w.data(), "the machine state");
    return MachineState{w[0] != 0, w[1] != 0, w[2] != 0, w[3] != 0, w[4] != 0};
  });
}

AxisStatus MotionController::status(Axis axis) {
  return guarded([&] {
    std::array<std::uint16_t, reg::axis_block_size> block{};
    read(reg::axis_block_base(axis), reg::axis_block_size, block.data(),
         fmt::format("the {} status", reg::axis_name(axis)));
    return decode_status(block.data(), counts_per_unit(axis));
  });
}

void MotionController::send_motion(Axis axis, reg::Command command, std::int32_t target,
                                   std::int32_t velocity, std::uint32_t acceleration,
                                   const std::string& what) {
  arm();
  std::array<std::uint16_t, reg::axis_block_size> block{};
  read(reg::axis_block_base(axis), reg::axis_block_size, block.data(),
       fmt::format("the {} status", reg::axis_name(axis)));
  const std::uint16_t before = block[off::command_count];
  std::array<std::uint16_t, 7> words{};
  reg::encode_i32(target, words.data() + off::target);
  reg::encode_i32(velocity, words.data() + off::velocity);
  reg::encode32(acceleration, words.data() + off::acceleration);
  words[off::command] = static_cast<std::uint16_t>(command);
  try {
    write(reg::axis_block_base(axis), 7, words.data(), what, false);
  } catch (const DeviceError& e) {
    if (e.fault() == DeviceFault::refused) explain_refusal(axis, command, what, e.what());
    // The reply was lost, not necessarily the command: re-read instead of sending it again.
    std::array<std::uint16_t, reg::axis_block_size> after{};
    read(reg::axis_block_base(axis), reg::axis_block_size, after.data(),
         fmt::format("the {} status", reg::axis_name(axis)));
    const bool applied = after[off::command_count] == static_cast<std::uint16_t>(before + 1) &&
                         after[off::command] == static_cast<std::uint16_t>(command);
    if (!applied)
      throw DeviceError(e.fault(),
                        fmt::format("{}; {} was not applied and was not repeated", e.what(), what));
  }
}

bool MotionController::held_by_another() {
  std::uint16_t control = 0;
  try {
    read(kControlRegister, 1, &control, "the control holder");
  } catch (const DeviceError&) {
    return false;  // the refusal is reported as it came
  }
  return control == 2;
}

std::string MotionController::another_holds_control(const std::string& what) const {
  return fmt::format(
      "{} refused: another session controls the scanner (it armed the controller's watchdog and feeds it); "
      "wait for it to finish, or stop it with `scanmesh device stop`",
      what);
}

void MotionController::explain_refusal(Axis axis, reg::Command command, const std::string& what,
                                       const std::string& answer) {
  std::array<std::uint16_t, machine_words> m{};
  read(machine_base, machine_words, m.data(), "the machine state");
  std::array<std::uint16_t, reg::axis_block_size> block{};
  read(reg::axis_block_base(axis), reg::axis_block_size, block.data(),
       fmt::format("the {} status", reg::axis_name(axis)));
  const AxisStatus s = decode_status(block.data(), counts_per_unit(axis));
  if (m[0] != 0)
    throw DeviceError(
        DeviceFault::safety,
        fmt::format("{} refused: the e-stop is pressed or latched; release it, then reset the machine",
                    what));
  if (m[1] != 0)
    throw DeviceError(DeviceFault::safety,
                      fmt::format("{} refused: the door is open; close it, then reset the machine", what));
  if (m[2] != 0)
    throw DeviceError(DeviceFault::safety,
                      fmt::format("{} refused: the watchdog expired; reset the machine", what));
  if (last_exception_ == reg::exception_code::busy && held_by_another())
    throw DeviceError(DeviceFault::in_use, another_holds_control(what));
  if (s.homing)
    throw DeviceError(DeviceFault::refused, fmt::format("{} refused: the {} is homing; wait for it to finish",
                                                        what, reg::axis_name(axis)));
  if (s.fault)
    throw DeviceError(
        DeviceFault::motion,
        fmt::format("{} refused: the {} has a latched fault (code {}); reset the machine and home it", what,
                    reg::axis_name(axis), static_cast<int>(s.fault_code)));
  if (!s.homed && command == reg::Command::move)
    throw DeviceError(DeviceFault::refused, fmt::format("{} refused: the {} is not homed; home it first",
                                                        what, reg::axis_name(axis)));
  // A value out of range or a command the controller does not know: its own answer says so.
  if (last_exception_ != reg::exception_code::device_failure) throw DeviceError(DeviceFault::refused, answer);
  // A device failure with none of the latches: the controller's watchdog is not armed. This client armed it
  // and its heartbeat keeps it so; another host's release (its session ending) disarms it until the next
  // beat.
  throw DeviceError(DeviceFault::refused,
                    fmt::format("{} refused: the controller's watchdog is not armed (another host released "
                                "it, or no heartbeat reached it); try again ({})",
                                what, answer));
}

void MotionController::wait_for(Axis axis, std::int32_t target, double bound_s, bool homing) {
  const std::string name(reg::axis_name(axis));
  const double cpu = counts_per_unit(axis);
  const std::string goal = homing ? std::string("its home switch") : unit_text(axis, target / cpu);
  const std::string action = homing ? fmt::format("{} homing", name) : fmt::format("the {} move", name);
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(bound_s));
  for (;;) {
    if (interrupt_) interrupt_();
    std::array<std::uint16_t, machine_words> m{};
    read(machine_base, machine_words, m.data(), "the machine state");
    std::array<std::uint16_t, reg::axis_block_size> block{};
    read(reg::axis_block_base(axis), reg::axis_block_size, block.data(), fmt::format("the {} status", name));
    const AxisStatus s = decode_status(block.data(), counts_per_unit(axis));
    if (m[0] != 0 || s.fault_code == reg::AxisFault::estop)
      throw DeviceError(
          DeviceFault::safety,
          fmt::format("e-stop pressed during {}: axes stopped, laser off; release the e-stop, then "
                      "reset the machine and home",
                      action));
    if (m[1] != 0 || s.fault_code == reg::AxisFault::door)
      throw DeviceError(
          DeviceFault::safety,
          fmt::format("door opened during {}: axes stopped, laser off; close the door, then reset the "
                      "machine",
                      action));
    if (m[2] != 0 || s.fault_code == reg::AxisFault::watchdog)
      throw DeviceError(
          DeviceFault::safety,
          fmt::format("watchdog expired during {}: the controller stopped the axes and dropped the "
                      "laser permit because the host's heartbeat did not arrive within {:.2f} s; "
                      "check the host's load and the cable, then reset the machine",
                      action, options_.watchdog_timeout_ms / 1000.0));
    if (s.stalled || s.fault_code == reg::AxisFault::stall)
      throw DeviceError(
          DeviceFault::motion,
          fmt::format("{} stalled at {} on the way to {}: check the belt and that nothing blocks the "
                      "{}, then reset the machine and home",
                      name, unit_text(axis, s.position), goal, name));
    if (s.fault_code == reg::AxisFault::end_limit)
      throw DeviceError(
          DeviceFault::motion,
          fmt::format("{} hit its end limit at {} on the way to {}: check for an obstruction above "
                      "the {}, then reset the machine and move it down",
                      name, unit_text(axis, s.position), goal, name));
    if (s.fault)
      throw DeviceError(DeviceFault::motion,
                        fmt::format("{} stopped with fault code {} at {}", name,
                                    static_cast<int>(s.fault_code), unit_text(axis, s.position)));
    if (!s.moving) {
      if (homing && s.homed) return;
      if (!homing && s.in_position && std::abs(s.counts - target) <= 1) return;
      throw DeviceError(DeviceFault::motion, fmt::format("{} stopped at {} before reaching {}", name,
                                                         unit_text(axis, s.position), goal));
    }
    if (Clock::now() > deadline)
      throw DeviceError(DeviceFault::motion,
                        fmt::format("{} did not reach {} within {:.1f} s: stall suspected; "
                                    "check the belt",
                                    name, goal, bound_s));
    std::this_thread::sleep_for(options_.poll_period);
  }
}

void MotionController::home(Axis axis) {
  guarded([&] {
    const AxisDefaults d = defaults(axis, machine_);
    const double cpu = counts_per_unit(axis);
    const double bound = 1.5 * (d.travel / d.home_velocity) + 2.0;
    send_motion(axis, reg::Command::home, 0, static_cast<std::int32_t>(std::lround(d.home_velocity * cpu)),
                static_cast<std::uint32_t>(std::lround(d.acceleration * cpu)),
                fmt::format("homing the {}", reg::axis_name(axis)));
    wait_for(axis, 0, bound, true);
  });
}

void MotionController::start_move_absolute(Axis axis, double position, const MoveProfile& profile) {
  guarded([&] {
    const AxisDefaults d = defaults(axis, machine_);
    const double cpu = counts_per_unit(axis);
    const double v = profile.velocity > 0 ? profile.velocity : d.velocity;
    const double a = profile.acceleration > 0 ? profile.acceleration : d.acceleration;
    if (!std::isfinite(position) || std::fabs(position * cpu) > 2.0e9)
      throw ArgumentError(fmt::format("{} target {} is out of range", reg::axis_name(axis), position));
    const auto target = static_cast<std::int32_t>(std::llround(position * cpu));
    std::array<std::uint16_t, reg::axis_block_size> block{};
    read(reg::axis_block_base(axis), reg::axis_block_size, block.data(),
         fmt::format("the {} status", reg::axis_name(axis)));
    const double from = reg::decode_i32(block.data() + off::actual) / cpu;
    const double bound = 1.5 * profile_seconds(position - from, v, a) + 2.0;
    send_motion(axis, reg::Command::move, target, static_cast<std::int32_t>(std::lround(v * cpu)),
                static_cast<std::uint32_t>(std::lround(a * cpu)),
                fmt::format("the {} move to {}", reg::axis_name(axis), unit_text(axis, position)));
    pending_[static_cast<std::size_t>(axis)] = {target, bound, true};
  });
}

void MotionController::wait_move(Axis axis) {
  guarded([&] {
    const Pending p = pending_[static_cast<std::size_t>(axis)];
    if (!p.active) throw ArgumentError(fmt::format("no {} move was started", reg::axis_name(axis)));
    pending_[static_cast<std::size_t>(axis)].active = false;
    wait_for(axis, p.target, p.bound_s, false);
  });
}

void MotionController::move_absolute(Axis axis, double position, const MoveProfile& profile) {
  start_move_absolute(axis, position, profile);
  wait_move(axis);
}

void MotionController::move_relative(Axis axis, double delta, const MoveProfile& profile) {
  const AxisStatus s = status(axis);
  move_absolute(axis, s.position + delta, profile);
}

void MotionController::rotate_continuous(double velocity, double acceleration) {
  guarded([&] {
    const double cpu = counts_per_unit(Axis::turntable);
    const double a = acceleration > 0 ? acceleration : defaults(Axis::turntable, machine_).acceleration;
    if (!std::isfinite(velocity) || velocity == 0.0 ||
        std::fabs(velocity * cpu) > machine_.max_velocity_counts)
      throw ArgumentError(fmt::format("turntable rotation speed {} deg/s is out of range", velocity));
    send_motion(Axis::turntable, reg::Command::rotate, 0,
                static_cast<std::int32_t>(std::lround(velocity * cpu)),
                static_cast<std::uint32_t>(std::lround(a * cpu)),
                fmt::format("turning the turntable at {:.2f}°/s", velocity));
  });
}

void MotionController::stop() {
  guarded([&] {
    const std::uint16_t code = static_cast<std::uint16_t>(reg::Command::stop);
    // The bound of the ramp-down: the speed each axis was last commanded (its velocity register) at the
    // controller's stop deceleration, with half again and 0.5 s of margin for the requests.
    double bound_s = 0.0;
    for (const Axis axis : reg::all_axes) {
      std::array<std::uint16_t, 2> v{};
      read(reg::axis_register(axis, off::velocity), 2, v.data(),
           fmt::format("the {} velocity", reg::axis_name(axis)));
      const double speed = std::fabs(static_cast<double>(reg::decode_i32(v.data())));
      bound_s = std::max(bound_s, speed / machine_.stop_deceleration_counts);
    }
    bound_s = 1.5 * bound_s + 0.5;
    for (const Axis axis : reg::all_axes)
      write(reg::axis_register(axis, off::command), 1, &code,
            fmt::format("stopping the {}", reg::axis_name(axis)), true);
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(bound_s));
    for (const Axis axis : reg::all_axes)
      while (status(axis).moving) {
        if (Clock::now() > deadline)
          throw DeviceError(DeviceFault::motion,
                            fmt::format("{} did not come to rest within {:.1f} s after stop (its stop ramp "
                                        "takes {:.2f} s): press the e-stop",
                                        reg::axis_name(axis), bound_s, (bound_s - 0.5) / 1.5));
        std::this_thread::sleep_for(options_.poll_period);
      }
  });
}

void MotionController::set_laser(bool on) {
  guarded([&] {
    if (on) arm();
    const std::uint16_t value = on ? 1 : 0;
    try {
      write(20, 1, &value, on ? "laser on" : "laser off", true);
    } catch (const DeviceError& e) {
      if (!on || e.fault() != DeviceFault::refused) throw;
      const MachineState m = machine_state();
      throw DeviceError(DeviceFault::safety, fmt::format("laser on refused: {}",
                                                         m.estop       ? "the e-stop is pressed or latched"
                                                         : m.door_open ? "the door is open"
                                                         : m.watchdog_tripped ? "the watchdog expired; reset"
                                                                              : "the interlock is open"));
    }
  });
}

void MotionController::reset() {
  guarded([&] {
    arm();
    const std::uint16_t value = static_cast<std::uint16_t>(reg::MachineCommand::reset);
    try {
      write(23, 1, &value, "the machine reset", true);
    } catch (const DeviceError& e) {
      if (e.fault() != DeviceFault::refused) throw;
      std::array<std::uint16_t, machine_words> m{};
      read(machine_base, machine_words, m.data(), "the machine state");
      throw DeviceError(DeviceFault::safety, fmt::format("machine reset refused: {}",
                                                         m[1] != 0 ? "the door is open; close it"
                                                                   : "the e-stop is pressed; release it"));
    }
    // Re-arm the watchdog at once so the laser may be requested again.
    std::uint16_t beat = 0;
    {
      std::lock_guard lock(io_);
      beat = ++heartbeat_value_;
    }
    write(21, 1, &beat, "the heartbeat", true);
  });
}

void MotionController::configure_trigger(std::int32_t start_counts, std::int32_t interval_counts,
                                         std::uint32_t count) {
  guarded([&] {
    if (interval_counts == 0 && count > 0) throw ArgumentError("trigger interval must not be 0");
    std::array<std::uint16_t, 6> words{};
    reg::encode_i32(start_counts, words.data());
    reg::encode_i32(interval_counts, words.data() + 2);
    reg::encode32(count, words.data() + 4);
    write(24, 6, words.data(), "the trigger set-up", true);
  });
}

void MotionController::configure_trigger_degrees(double start, double interval, std::uint32_t count) {
  const double cpu = counts_per_unit(Axis::turntable);
  const double interval_counts = interval * cpu;
  if (!std::isfinite(interval_counts) || std::fabs(interval_counts - std::round(interval_counts)) > 1e-6)
    throw ArgumentError(fmt::format(
        "trigger interval {}° is not a whole number of encoder counts ({} per degree)", interval, cpu));
  configure_trigger(static_cast<std::int32_t>(std::llround(start * cpu)),
                    static_cast<std::int32_t>(std::llround(interval_counts)), count);
}

std::uint32_t MotionController::trigger_counter() {
  return guarded([&] {
    std::array<std::uint16_t, 2> w{};
    read(30, 2, w.data(), "the trigger counter");
    return reg::decode32(w.data());
  });
}

}  // namespace scanmesh::drivers

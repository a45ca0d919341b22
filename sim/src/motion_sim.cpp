#include "scanmesh/sim/motion_sim.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <map>
#include <mutex>
#include <random>
#include <vector>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {

using motion::Axis;
using motion::AxisFault;
namespace ex = motion::exception_code;
namespace off = motion::axis_offset;

namespace {

enum class Mode : std::uint8_t { idle, move, rotate, home, stopping };

constexpr double step_ms = 1.0;
constexpr std::int32_t default_home_velocity = 25600;  // counts/s when the velocity register is 0
constexpr std::int32_t default_acceleration = 200000;
// The turntable's home switch closes about 50 counts before the encoder's index mark, at a point that
// wanders by up to +-20 counts from one homing to the next (a mechanical switch's repeatability); the index
// is exact. Homing seeks the switch at speed, then creeps to the index and sets zero there.
constexpr double switch_lead = 50.0, switch_wander = 20.0;
constexpr double index_creep = 1280.0;  // counts/s: 9 deg/s

struct AxisState {
  double pos = 0.0;     // physical position, counts (carriage: 0 at the home switch)
  double vel = 0.0;     // counts/s
  double offset = 0.0;  // encoder = pos + offset
  Mode mode = Mode::idle;
  bool homed = false;
  bool stalled = false;
  bool in_position = false;
  AxisFault fault = AxisFault::none;
  std::optional<double> limit_at;  // injected obstruction (physical counts)
  std::int32_t target = 0;         // registers as written (encoder frame)
  std::int32_t velocity = 0;
  std::uint32_t acceleration = 0;
  std::uint16_t command = 0;
  std::uint16_t command_count = 0;
  double cruise = 0.0;  // profile parameters latched at the command
  double accel = 0.0;
  double target_phys = 0.0;
  bool creeping = false;     // homing: the switch has closed, the index is being sought
  double switch_edge = 0.0;  // homing: where this homing's switch closes (physical counts)

  std::int32_t encoder() const { return static_cast<std::int32_t>(std::llround(pos + offset)); }
  bool active() const { return mode != Mode::idle; }
};

struct ArmedFault {
  MotionFault fault;
  double fire_at;
};
struct Release {
  MotionFaultKind kind;
  double at;
};

double approach(double value, double goal, double max_step) {
  if (value < goal) return std::min(goal, value + max_step);
  return std::max(goal, value - max_step);
}

}  // namespace

struct MotionSim::State {
  std::mutex mutex;
  double scale;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double now = 0.0;  // machine ms
  std::array<AxisState, 2> axes;
  bool estop_pressed = false, estop_latched = false, door_open = false, watchdog_tripped = false;
  bool laser_enable = false, heartbeat_armed = false, ignore_heartbeats = false;
  std::uint16_t heartbeat = 0, watchdog_timeout = motion::default_watchdog_ms;
  double last_heartbeat = 0.0;
  std::uint16_t machine_command = 0;
  Master owner = 0;   // the master whose heartbeat armed the watchdog; meaningful while heartbeat_armed
  Master reader = 0;  // the connection whose read is being answered (`session`, `control` are per reader)
  Master writer = 0;  // the connection whose write is being applied
  std::map<Master, std::uint32_t> session_keys;  // by connection

  /// The master a connection speaks for: its session key, or itself when it wrote none.
  Master master_of(Master connection) const {
    const auto it = session_keys.find(connection);
    return it != session_keys.end() ? it->second : (Master{1} << 40U) + connection;
  }
  MachineConstants machine;
  std::mt19937_64 jitter{1};  // the home switch's wander, seeded from the options
  std::int32_t trigger_start = 0, trigger_interval = 0;
  std::uint32_t trigger_count = 0, trigger_counter = 0;
  std::deque<MotionSim::TriggerLatch> latches;  // fired, not yet taken by the trigger line
  std::vector<MotionFault> wire_faults, pending_machine;
  std::vector<ArmedFault> armed;
  std::vector<Release> releases;

  AxisState& axis(Axis a) { return axes[static_cast<std::size_t>(a)]; }

  bool unsafe() const { return estop_pressed || estop_latched || door_open || watchdog_tripped; }
  bool permit() const { return laser_enable && heartbeat_armed && !unsafe(); }

  void stop_dead(AxisState& a) {
    a.vel = 0.0;
    a.mode = Mode::idle;
    a.in_position = false;
  }
  /// An axis fault (a stall, an end limit) stops that axis dead and, as every fault does (docs/protocol.md,
  /// `laser_enable`), clears the host's laser request: the laser stays off until the host asks again.
  void axis_fault(AxisState& a, AxisFault cause) {
    stop_dead(a);
    a.fault = cause;
    laser_enable = false;
  }
  void safety_stop(AxisFault cause) {
    for (auto& a : axes) {
      if (a.active() && a.fault == AxisFault::none) a.fault = cause;
      if (a.active()) stop_dead(a);
      if (cause == AxisFault::estop) a.homed = false;  // the drives lose power
    }
    laser_enable = false;
  }

  void advance() {
    const double wall_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const double target_now = wall_ms * scale;
    while (now < target_now) {
      const bool busy =
          std::any_of(axes.begin(), axes.end(), [](const AxisState& a) { return a.active(); }) ||
          !armed.empty() || !releases.empty() || heartbeat_armed;
      const double dt = busy ? std::min(step_ms, target_now - now) : target_now - now;
      step(dt);
      now += dt;
    }
  }

  void step(double dt_ms) {
    const double t = now + dt_ms;
    // scheduled faults and releases
    for (std::size_t i = 0; i < armed.size();) {
      if (armed[i].fire_at <= t) {
        const MotionFault f = armed[i].fault;
        armed.erase(armed.begin() + static_cast<std::ptrdiff_t>(i));
        fire(f, t);
      } else {
        ++i;
      }
    }
    for (std::size_t i = 0; i < releases.size();) {
      if (releases[i].at <= t) {
        if (releases[i].kind == MotionFaultKind::estop) estop_pressed = false;
        if (releases[i].kind == MotionFaultKind::door_open) door_open = false;
        releases.erase(releases.begin() + static_cast<std::ptrdiff_t>(i));
      } else {
        ++i;
      }
    }
    // The watchdog counts the host's time, the wall clock: a host's heartbeat period is wall time whatever
    // the machine's time scale, and a machine running 20 times faster must not trip 20 times sooner.
    if (heartbeat_armed && t - last_heartbeat > watchdog_timeout * scale) {
      heartbeat_armed = false;
      ignore_heartbeats = false;
      watchdog_tripped = true;
      safety_stop(AxisFault::watchdog);
    }
    const double dt = dt_ms / 1000.0;
    for (std::size_t i = 0; i < axes.size(); ++i) step_axis(static_cast<Axis>(i), axes[i], dt);
  }

  void fire(const MotionFault& f, double t) {
    switch (f.kind) {
      case MotionFaultKind::stall: {
        auto& a = axis(*f.axis);
        axis_fault(a, AxisFault::stall);
        a.stalled = true;
        a.homed = false;
        break;
      }
      case MotionFaultKind::limit_hit: {
        auto& a = axis(*f.axis);
        a.limit_at = a.pos;
        axis_fault(a, AxisFault::end_limit);
        break;
      }
      case MotionFaultKind::estop:
        estop_pressed = true;
        estop_latched = true;
        safety_stop(AxisFault::estop);
        if (f.release_after_ms) releases.push_back({f.kind, t + *f.release_after_ms});
        break;
      case MotionFaultKind::door_open:
        door_open = true;
        safety_stop(AxisFault::door);
        if (f.release_after_ms) releases.push_back({f.kind, t + *f.release_after_ms});
        break;
      case MotionFaultKind::watchdog_expiry:
        ignore_heartbeats = true;
        break;
      default:
        break;
    }
  }

  void step_axis(Axis which, AxisState& a, double dt) {
    if (!a.active()) return;
    const double before = a.pos;
    switch (a.mode) {
      case Mode::move: {
        const double d = a.target_phys - a.pos;
        if (std::fabs(d) <= std::max(0.5, a.accel * dt * dt) && std::fabs(a.vel) <= 2.0 * a.accel * dt) {
          a.pos = a.target_phys;
          finish_move(a);
          break;
        }
        const double dir = d > 0 ? 1.0 : -1.0;
        const double desired = dir * std::min(a.cruise, std::sqrt(2.0 * a.accel * std::fabs(d)));
        a.vel = approach(a.vel, desired, a.accel * dt);
        const double step = a.vel * dt;
        if ((d > 0 && step >= d) || (d < 0 && step <= d)) {
          a.pos = a.target_phys;
          finish_move(a);
        } else {
          a.pos += step;
        }
        break;
      }
      case Mode::rotate:
        a.vel = approach(a.vel, a.cruise, a.accel * dt);
        a.pos += a.vel * dt;
        break;
      case Mode::stopping:  // the controller's quick stop, whatever ramp the motion had
        a.vel = approach(a.vel, 0.0, machine.stop_deceleration_counts * dt);
        a.pos += a.vel * dt;
        if (a.vel == 0.0) a.mode = Mode::idle;
        break;
      case Mode::home: {
        const double step = a.cruise * dt;
        if (which == Axis::turntable) {
          const double rev = machine.turntable_counts_per_rev;
          const double index = std::ceil(a.pos / rev) * rev;  // the next index mark ahead
          if (!a.creeping) {
            if (a.pos + step >= a.switch_edge) {
              a.pos = std::max(a.pos, a.switch_edge);
              a.creeping = true;
            } else {
              a.pos += step;
            }
          } else {
            const double creep = std::min(a.cruise, index_creep) * dt;
            if (a.pos + creep >= index) {
              a.pos = index;
              a.creeping = false;
              finish_home(a, -index);
            } else {
              a.pos += creep;
            }
          }
        } else if (a.pos - step <= 0.0) {
          a.pos = 0.0;
          finish_home(a, 0.0);
        } else {
          a.pos -= step;
        }
        break;
      }
      case Mode::idle:
        break;
    }
    if (which == Axis::carriage) {
      const double limit = a.limit_at.value_or(machine.carriage_travel_counts + 200.0);
      if (a.vel > 0 && a.pos >= limit) {
        a.pos = limit;
        axis_fault(a, AxisFault::end_limit);
      }
    } else {
      fire_triggers(before + a.offset, a.pos + a.offset, dt);
    }
  }

  void finish_move(AxisState& a) {
    a.vel = 0.0;
    a.mode = Mode::idle;
    a.in_position = true;
  }
  void finish_home(AxisState& a, double offset) {
    a.offset = offset;
    a.vel = 0.0;
    a.mode = Mode::idle;
    a.homed = true;
    a.in_position = true;
  }

  // A pulse fires as the turntable moves through or away from a compare position in the interval's
  // direction: [before, after) for a positive interval, (after, before] for a negative one.
  // The compare is done in hardware, not once per control cycle: the crossing instant is interpolated in
  // the cycle, and the encoders are latched there (the turntable's is the compare position itself; the
  // carriage, stepped after the turntable, is interpolated along its velocity).
  void fire_triggers(double before, double after, double dt) {
    while (trigger_counter < trigger_count && trigger_interval != 0) {
      const double c =
          static_cast<double>(trigger_start) + static_cast<double>(trigger_counter) * trigger_interval;
      const bool crossed = trigger_interval > 0 ? (before <= c && c < after) : (after < c && c <= before);
      if (!crossed) break;
      ++trigger_counter;
      const double f = after != before ? std::clamp((c - before) / (after - before), 0.0, 1.0) : 0.0;
      const AxisState& carriage = axis(Axis::carriage);
      MotionSim::TriggerLatch latch;
      latch.number = trigger_counter;
      latch.turntable_counts = static_cast<std::int32_t>(std::llround(c));
      latch.carriage_counts =
          static_cast<std::int32_t>(std::llround(carriage.pos + carriage.offset + carriage.vel * f * dt));
      latch.machine_ms = now + f * dt * 1000.0;
      if (latches.size() >= 65536) latches.pop_front();
      latches.push_back(latch);
    }
  }

  std::uint16_t status(Axis which) const {
    const auto& a = axes[static_cast<std::size_t>(which)];
    std::uint16_t s = 0;
    namespace sb = motion::status_bit;
    if (a.homed) s |= sb::homed;
    if (a.active()) s |= sb::moving;
    if (a.in_position && !a.active()) s |= sb::in_position;
    if (a.mode == Mode::home) s |= sb::homing;
    if (a.stalled) s |= sb::stalled;
    if (a.fault != AxisFault::none) s |= sb::fault;
    if (which == Axis::turntable) {
      const double rev = machine.turntable_counts_per_rev;
      const double m = std::fmod(std::fmod(a.pos, rev) + rev, rev);
      if (m < 50.0 || m > rev - 50.0) s |= sb::at_home_switch;
    } else {
      if (a.pos <= 0.5) s |= sb::at_home_switch;
      const double limit = a.limit_at.value_or(machine.carriage_travel_counts + 200.0);
      if (a.pos >= limit - 0.5) s |= sb::at_end_limit;
    }
    return s;
  }

  std::uint16_t word(std::uint16_t address) const {
    std::uint16_t pair[2] = {0, 0};
    const auto r = motion::register_at(address);
    const auto half = static_cast<std::size_t>(r ? address - r->address : 0);
    auto value32 = [&](std::uint32_t v) {
      motion::encode32(v, pair);
      return pair[half];
    };
    if (!r) return 0;
    const std::string_view n = r->name;
    if (n == "vendor_id") return motion::vendor_id;
    if (n == "model") return motion::model_id;
    if (n == "firmware_version") return motion::firmware_version;
    if (n == "protocol_version") return motion::protocol_version;
    if (n == "serial_high") return value32(20260001U);
    if (n == "build_date") return value32(20261201U);
    if (n == "turntable_counts_per_rev")
      return value32(static_cast<std::uint32_t>(machine.turntable_counts_per_rev));
    if (n == "carriage_counts_per_mm") return machine.carriage_counts_per_mm;
    if (n == "carriage_travel") return value32(static_cast<std::uint32_t>(machine.carriage_travel_counts));
    if (n == "axis_count") return 2;
    if (n == "max_velocity") return value32(static_cast<std::uint32_t>(machine.max_velocity_counts));
    if (n == "stop_deceleration")
      return value32(static_cast<std::uint32_t>(machine.stop_deceleration_counts));
    if (n == "estop") return (estop_pressed || estop_latched) ? 1 : 0;
    if (n == "door_open") return door_open ? 1 : 0;
    if (n == "watchdog_tripped") return watchdog_tripped ? 1 : 0;
    if (n == "laser_permit") return permit() ? 1 : 0;
    if (n == "laser_enable") return laser_enable ? 1 : 0;
    if (n == "heartbeat") return heartbeat;
    if (n == "watchdog_timeout") return watchdog_timeout;
    if (n == "machine_command") return machine_command;
    if (n == "control") return !heartbeat_armed ? 0 : owner == master_of(reader) ? 1 : 2;
    if (n == "session") {
      const auto it = session_keys.find(reader);
      return value32(it != session_keys.end() ? it->second : 0U);
    }
    if (n == "trigger_start") return value32(static_cast<std::uint32_t>(trigger_start));
    if (n == "trigger_interval") return value32(static_cast<std::uint32_t>(trigger_interval));
    if (n == "trigger_count") return value32(trigger_count);
    if (n == "trigger_counter") return value32(trigger_counter);
    const Axis which = address >= motion::axis_block_base(Axis::carriage) ? Axis::carriage : Axis::turntable;
    const auto& a = axes[static_cast<std::size_t>(which)];
    switch (r->address - motion::axis_block_base(which)) {
      case off::target:
        return value32(static_cast<std::uint32_t>(a.target));
      case off::velocity:
        return value32(static_cast<std::uint32_t>(a.velocity));
      case off::acceleration:
        return value32(a.acceleration);
      case off::command:
        return a.command;
      case off::status:
        return status(which);
      case off::actual:
        return value32(static_cast<std::uint32_t>(a.encoder()));
      case off::fault:
        return static_cast<std::uint16_t>(a.fault);
      case off::command_count:
        return a.command_count;
      default:
        return 0;
    }
  }

  std::uint8_t command(Axis which, std::uint16_t code) {
    auto& a = axis(which);
    const auto cmd = static_cast<motion::Command>(code);
    if (cmd == motion::Command::stop) {
      if (a.active()) a.mode = Mode::stopping;
      a.in_position = false;
      accept(a, code);
      return 0;
    }
    if (cmd != motion::Command::home && cmd != motion::Command::move && cmd != motion::Command::rotate)
      return ex::illegal_value;
    if (cmd == motion::Command::rotate && which == Axis::carriage) return ex::illegal_value;
    if (a.mode == Mode::home) return ex::busy;
    // Nothing moves unwatched: motion needs the watchdog armed by a heartbeat, as the laser does.
    if (unsafe() || a.fault != AxisFault::none || !heartbeat_armed) return ex::device_failure;
    const double accel = a.acceleration == 0 ? default_acceleration : static_cast<double>(a.acceleration);
    if (a.acceleration > static_cast<std::uint32_t>(motion::max_acceleration_counts))
      return ex::illegal_value;
    const double speed = std::fabs(static_cast<double>(a.velocity));
    if (speed > machine.max_velocity_counts) return ex::illegal_value;
    if (cmd == motion::Command::home) {
      a.mode = Mode::home;
      a.homed = false;
      a.cruise = speed == 0.0 ? default_home_velocity : speed;
      a.vel = 0.0;
      if (which == Axis::turntable) {
        // Where the switch closes this time, before the next index the turntable reaches; an axis already
        // on the switch creeps to the index at once.
        const double rev = machine.turntable_counts_per_rev;
        const double index = std::ceil(a.pos / rev) * rev;
        std::uniform_real_distribution<double> wander(-switch_wander, switch_wander);
        a.switch_edge = index - switch_lead + wander(jitter);
        a.creeping = a.pos >= a.switch_edge;
      }
    } else if (cmd == motion::Command::move) {
      if (speed == 0.0) return ex::illegal_value;
      if (which == Axis::carriage && (a.target < 0 || a.target > machine.carriage_travel_counts))
        return ex::illegal_value;
      if (!a.homed) return ex::device_failure;
      const double target_phys = a.target - a.offset;
      if (which == Axis::carriage && a.limit_at && target_phys > a.pos) return ex::device_failure;
      a.target_phys = target_phys;
      a.cruise = speed;
      a.mode = Mode::move;
    } else {
      if (speed == 0.0) return ex::illegal_value;
      a.cruise = static_cast<double>(a.velocity);
      a.mode = Mode::rotate;
    }
    a.accel = accel;
    a.in_position = false;
    accept(a, code);
    for (std::size_t i = 0; i < pending_machine.size();) {
      if (!pending_machine[i].axis || *pending_machine[i].axis == which) {
        armed.push_back({pending_machine[i], now + pending_machine[i].after_move_ms});
        pending_machine.erase(pending_machine.begin() + static_cast<std::ptrdiff_t>(i));
      } else {
        ++i;
      }
    }
    return 0;
  }
  static void accept(AxisState& a, std::uint16_t code) {
    a.command = code;
    a.command_count = static_cast<std::uint16_t>(a.command_count + 1);
  }

  // The host's orderly goodbye: nothing is left running that no one watches. Axes ramp down as a stop
  // command does (no fault is latched), the laser request is cleared and the watchdog disarmed, so a
  // session that ended cleanly leaves the machine ready for the next one instead of tripped.
  void release() {
    for (auto& a : axes) {
      if (a.active()) a.mode = Mode::stopping;
    }
    laser_enable = false;
    heartbeat_armed = false;
  }

  std::uint8_t reset() {
    if (estop_pressed || door_open) return ex::device_failure;
    estop_latched = false;
    watchdog_tripped = false;
    for (auto& a : axes) {
      a.fault = AxisFault::none;
      a.stalled = false;
      a.limit_at.reset();
    }
    return 0;
  }

  // Applies one register (whole span, values in protocol word order).
  std::uint8_t apply(const motion::Register& r, const std::uint16_t* v) {
    const std::uint32_t v32 = r.count == 2 ? motion::decode32(v) : v[0];
    const std::string_view n = r.name;
    if (n == "laser_enable") {
      if (v[0] > 1) return ex::illegal_value;
      if (v[0] == 1 && (unsafe() || !heartbeat_armed)) return ex::device_failure;
      laser_enable = v[0] == 1;
      return 0;
    }
    if (n == "heartbeat") {
      heartbeat = v[0];
      if (!ignore_heartbeats) {
        if (!heartbeat_armed) owner = master_of(writer);  // arming takes control
        heartbeat_armed = true;
        last_heartbeat = now;
      }
      return 0;
    }
    if (n == "session") {
      if (v32 == 0) return ex::illegal_value;
      session_keys[writer] = v32;
      return 0;
    }
    if (n == "watchdog_timeout") {
      if (v[0] < motion::min_watchdog_ms || v[0] > motion::max_watchdog_ms) return ex::illegal_value;
      watchdog_timeout = v[0];
      return 0;
    }
    if (n == "machine_command") {
      if (v[0] == static_cast<std::uint16_t>(motion::MachineCommand::release)) {
        machine_command = v[0];
        release();
        return 0;
      }
      if (v[0] != static_cast<std::uint16_t>(motion::MachineCommand::reset)) return ex::illegal_value;
      machine_command = v[0];
      return reset();
    }
    if (n == "trigger_start") {
      trigger_start = static_cast<std::int32_t>(v32);
      return 0;
    }
    if (n == "trigger_interval") {
      trigger_interval = static_cast<std::int32_t>(v32);
      return 0;
    }
    if (n == "trigger_count") {
      trigger_count = v32;
      trigger_counter = 0;
      return 0;
    }
    const Axis which =
        r.address >= motion::axis_block_base(Axis::carriage) ? Axis::carriage : Axis::turntable;
    auto& a = axis(which);
    switch (r.address - motion::axis_block_base(which)) {
      case off::target:
        a.target = static_cast<std::int32_t>(v32);
        return 0;
      case off::velocity:
        a.velocity = static_cast<std::int32_t>(v32);
        return 0;
      case off::acceleration:
        a.acceleration = v32;
        return 0;
      case off::command:
        return command(which, v[0]);
      default:
        return ex::illegal_address;
    }
  }
};

MotionSim::MotionSim(const MotionSimOptions& options) : state_(std::make_unique<State>()) {
  if (!(options.time_scale > 0.0) || options.time_scale > 1000.0)
    throw ArgumentError("MotionSim: time_scale must be in (0, 1000]");
  state_->scale = options.time_scale;
  state_->machine = options.machine;
  state_->jitter.seed(options.seed + 1);
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> turn(0.0, options.machine.turntable_counts_per_rev);
  std::uniform_real_distribution<double> lift(1000.0, 40000.0);
  state_->axis(Axis::turntable).pos = std::round(turn(rng));
  state_->axis(Axis::turntable).offset = std::round(turn(rng));
  state_->axis(Axis::carriage).pos = std::round(lift(rng));
  state_->axis(Axis::carriage).offset = std::round(lift(rng));
}

MotionSim::~MotionSim() = default;

std::uint8_t MotionSim::read_registers(std::uint16_t address, std::uint16_t count, std::uint16_t* out,
                                       Master master) {
  std::lock_guard lock(state_->mutex);
  if (count == 0 || address + count > motion::register_space) return ex::illegal_address;
  for (std::uint16_t i = 0; i < count; ++i)
    if (!motion::register_at(static_cast<std::uint16_t>(address + i))) return ex::illegal_address;
  state_->advance();
  state_->reader = master;
  for (std::uint16_t i = 0; i < count; ++i) out[i] = state_->word(static_cast<std::uint16_t>(address + i));
  return 0;
}

std::uint8_t MotionSim::write_registers(std::uint16_t address, std::uint16_t count,
                                        const std::uint16_t* values, Master master) {
  std::lock_guard lock(state_->mutex);
  if (count == 0 || address + count > motion::register_space) return ex::illegal_address;
  // Whole registers only, writable only.
  std::vector<motion::Register> spans;
  for (std::uint16_t a = address; a < address + count;) {
    const auto r = motion::register_at(a);
    if (!r || r->address != a || r->access != motion::Access::read_write || a + r->count > address + count)
      return ex::illegal_address;
    spans.push_back(*r);
    a = static_cast<std::uint16_t>(a + r->count);
  }
  state_->advance();
  const bool only_the_key =
      std::all_of(spans.begin(), spans.end(), [](const motion::Register& r) { return r.name == "session"; });
  if (state_->heartbeat_armed && state_->owner != state_->master_of(master) && !only_the_key) {
    // Another master holds control: what makes the machine safer is still taken from anyone (the laser
    // request off, an axis stop); everything else is refused as busy.
    const auto makes_safe = [&](const motion::Register& r) {
      const std::uint16_t v = values[r.address - address];
      const std::string_view n = r.name;
      if (n == "laser_enable") return v == 0;
      return n.ends_with("_command") && n != "machine_command" &&
             v == static_cast<std::uint16_t>(motion::Command::stop);
    };
    if (!std::all_of(spans.begin(), spans.end(), makes_safe)) return ex::busy;
  }
  state_->writer = master;
  for (const auto& r : spans)
    if (const auto code = state_->apply(r, values + (r.address - address)); code != 0) return code;
  return 0;
}

void MotionSim::forget(Master master) {
  std::lock_guard lock(state_->mutex);
  state_->session_keys.erase(master);
}

void MotionSim::set_fault_plan(const MotionFaultPlan& plan) {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  state_->wire_faults.clear();
  state_->pending_machine.clear();
  state_->armed.clear();
  for (const auto& f : plan.faults)
    (f.is_wire() ? state_->wire_faults : state_->pending_machine).push_back(f);
}

std::optional<MotionFault> MotionSim::take_wire_fault(std::uint8_t function, std::uint16_t address,
                                                      std::uint16_t count) {
  std::lock_guard lock(state_->mutex);
  for (auto& f : state_->wire_faults) {
    if (f.times <= 0) continue;
    if (f.function && *f.function != function) continue;
    if (f.address && (*f.address < address || *f.address >= address + count)) continue;
    if (f.skip > 0) {
      --f.skip;
      continue;
    }
    --f.times;
    return f;
  }
  return std::nullopt;
}

void MotionSim::press_estop() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  state_->estop_pressed = true;
  state_->estop_latched = true;
  state_->safety_stop(AxisFault::estop);
}
void MotionSim::release_estop() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  state_->estop_pressed = false;
}
void MotionSim::open_door() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  state_->door_open = true;
  state_->safety_stop(AxisFault::door);
}
void MotionSim::close_door() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  state_->door_open = false;
}
bool MotionSim::laser_permit() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  return state_->permit();
}
bool MotionSim::axis_moving(Axis axis) {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  return state_->axis(axis).active();
}
double MotionSim::last_switch_edge() {
  std::lock_guard lock(state_->mutex);
  const double rev = state_->machine.turntable_counts_per_rev;
  const double edge = state_->axis(Axis::turntable).switch_edge;
  return edge - std::ceil(edge / rev) * rev;
}
double MotionSim::physical_counts(Axis axis) {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  return state_->axis(axis).pos;
}
std::int32_t MotionSim::actual_counts(Axis axis) {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  return state_->axis(axis).encoder();
}
std::uint16_t MotionSim::command_count(Axis axis) {
  std::lock_guard lock(state_->mutex);
  return state_->axis(axis).command_count;
}
std::uint32_t MotionSim::trigger_counter() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  return state_->trigger_counter;
}
std::vector<MotionSim::TriggerLatch> MotionSim::take_trigger_latches() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  std::vector<TriggerLatch> out(state_->latches.begin(), state_->latches.end());
  state_->latches.clear();
  return out;
}
double MotionSim::machine_ms() {
  std::lock_guard lock(state_->mutex);
  state_->advance();
  return state_->now;
}
double MotionSim::time_scale() const noexcept { return state_->scale; }

}  // namespace scanmesh::sim

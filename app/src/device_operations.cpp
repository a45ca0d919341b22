#include "scanmesh/app/device_operations.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <thread>

#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::app {
namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point after(double seconds) {
  return seconds > 0 ? Clock::now() +
                           std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds))
                     : Clock::time_point::max();
}

// Sleeps until `until` or a cancel; false when cancelled.
bool wait_until(Clock::time_point until, const Progress& progress) {
  while (Clock::now() < until) {
    if (progress.cancelled()) return false;
    std::this_thread::sleep_for(
        std::min<Clock::duration>(std::chrono::milliseconds(50), until - Clock::now()));
  }
  return !progress.cancelled();
}

}  // namespace

drivers::DeviceConfig device_config(const std::string& path) {
  return path.empty() ? drivers::default_device_config() : drivers::load_device_config(path);
}

Axis parse_axis(const std::string& name) {
  if (name == "turntable") return Axis::turntable;
  if (name == "carriage") return Axis::carriage;
  throw ArgumentError(fmt::format("unknown axis \"{}\": expected turntable or carriage", name));
}

drivers::AxisStatus home_axis(ScannerSession& session, Axis axis) {
  session.home(axis);
  return session.status().axis(axis);
}

drivers::AxisStatus move_axis(ScannerSession& session, Axis axis, double position, bool relative,
                              double speed) {
  drivers::MoveProfile profile;
  profile.velocity = speed;
  session.move(axis, position, relative, profile);
  return session.status().axis(axis);
}

namespace {

// Why the state a timed verb keeps ended before its time, in an operator's words.
std::string ended_because(const ScannerStatus& s) {
  const drivers::MachineState& m = s.machine;
  if (m.estop) return "the e-stop was pressed";
  if (m.door_open) return "the door was opened";
  if (m.watchdog_tripped) return "the controller's watchdog expired";
  if (s.turntable.fault) return fmt::format("the turntable faulted (code {})", int(s.turntable.fault_code));
  return "it was stopped from outside this session (another session's `scanmesh device stop`, or the "
         "controller's own panel)";
}

// Waits `seconds` (or until cancelled) while `holds` is true of the scanner, read every `period`. Throws
// DeviceError naming `what` when it stops holding before the time is up, and Cancelled saying when, when
// cancelled; `stop` runs first either way.
void keep_for(ScannerSession& session, double seconds, const Progress& progress, const std::string& what,
              const std::function<bool(const ScannerStatus&)>& holds, const std::function<void()>& stop) {
  constexpr auto period = std::chrono::milliseconds(200);
  const auto start = Clock::now();
  const auto until = after(seconds > 0 ? seconds : 1e-9);
  while (wait_until(std::min(until, Clock::now() + period), progress) && Clock::now() < until) {
    const ScannerStatus s = session.status();
    if (holds(s)) continue;
    stop();
    throw DeviceError(
        DeviceFault::motion,
        fmt::format("{} ended after {:.1f} s of {:g} s: {}", what,
                    std::chrono::duration<double>(Clock::now() - start).count(), seconds, ended_because(s)));
  }
  stop();
  // A signal ended it early: a supervisor's SIGTERM must not read as the whole time done.
  if (progress.cancelled())
    throw Cancelled(
        fmt::format("cancelled after {:.1f} s of {:g} s: the laser was switched off and both axes "
                    "stopped",
                    std::chrono::duration<double>(Clock::now() - start).count(), seconds));
}

}  // namespace

drivers::AxisStatus rotate_for(ScannerSession& session, double speed, double seconds,
                               const Progress& progress) {
  session.rotate(speed);
  keep_for(
      session, seconds, progress, "the rotation", [](const ScannerStatus& s) { return s.turntable.moving; },
      [&] { session.stop(); });
  return session.status().turntable;
}

ScannerStatus laser_for(ScannerSession& session, bool on, double seconds, const Progress& progress) {
  session.set_laser(on);
  ScannerStatus as_asked = session.status();
  if (on) {
    keep_for(
        session, seconds, progress, "the laser's time on",
        [](const ScannerStatus& s) { return s.machine.laser_permit && s.laser_emitting(); },
        [&] { session.set_laser(false); });
  }
  return as_asked;
}

ScannerStatus stop_all(ScannerSession& session) {
  session.stop();
  session.set_laser(false);
  return session.status();
}

StopReport stop_reachable(const drivers::DeviceConfig& config) {
  StopReport r;
  if (config.motion.uri == "sim://" || config.head.uri == "sim://") {
    const auto session = ScannerSession::open(config);
    r.machine = stop_all(*session).machine;
    r.motion_reached = r.head_reached = r.simulated = true;
    return r;
  }
  try {
    const auto motion = open_motion_controller(config);
    motion->set_laser(false);
    motion->stop();
    r.machine = motion->machine_state();
    r.motion_reached = true;
  } catch (const Error& e) {
    r.motion_problem = e.what();
  }
  try {
    drivers::SensorHead head = open_sensor_head(config);
    head.set_laser(false);
    head.stop_streaming();
    r.head_reached = true;
  } catch (const DeviceError& e) {
    r.head_in_use = e.fault() == DeviceFault::in_use;
    r.head_problem = e.what();
  } catch (const Error& e) {
    r.head_problem = e.what();
  }
  return r;
}

ScannerStatus reset_machine(ScannerSession& session) {
  session.reset();
  return session.status();
}

std::size_t watch(ScannerSession& session, double seconds, std::chrono::milliseconds interval,
                  const Progress& progress, const std::function<void(const WatchSample&)>& sample) {
  const auto start = Clock::now();
  const auto until = after(seconds);
  std::size_t n = 0;
  do {
    WatchSample s;
    s.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    s.status = session.status();
    sample(s);
    ++n;
  } while (Clock::now() < until && wait_until(std::min(until, Clock::now() + interval), progress));
  return n;
}

SimulatorEndpoints serve_simulator(const SimulatorServeOptions& options, const Progress& progress,
                                   const std::function<void(const SimulatorEndpoints&)>& started) {
  sim::ScannerSimOptions o;
  o.motion_port = std::uint16_t(options.motion_port);
  o.head_port = std::uint16_t(options.head_port);
  if (!options.config.empty()) {
    const drivers::DeviceConfig c = drivers::load_device_config(options.config);
    if (c.motion.uri.rfind("modbus-tcp://", 0) == 0) {
      o.motion_port = std::uint16_t(drivers::parse_modbus_uri(c.motion.uri).port);
    }
    if (c.head.uri.rfind("tcp://", 0) == 0) o.head_port = drivers::parse_head_uri(c.head.uri).port;
  }
  o.serial_line = options.serial;
  o.motion.time_scale = options.time_scale;
  if (!options.fault_plan.empty()) o.motion_faults = sim::load_motion_fault_plan(options.fault_plan);
  sim::ScannerSim scanner(o);
  SimulatorEndpoints e{scanner.motion_uri(), options.serial ? scanner.motion_serial_uri() : "",
                       scanner.head_uri()};
  started(e);
  wait_until(after(options.seconds), progress);
  return e;
}

DeviceCheck check_simulated_devices() {
  const auto t0 = Clock::now();
  sim::ScannerSimOptions o;
  o.motion.time_scale = 20.0;  // machine time runs 20x the wall clock: homing and a turn take a moment
  drivers::DeviceConfig timing;
  timing.motion.heartbeat_ms = 50;
  timing.motion.watchdog_ms = 2000;  // the watchdog counts wall time: forty of the 50 ms heartbeats
  const auto session = ScannerSession::open_simulator(std::make_unique<sim::ScannerSim>(o), timing);
  DeviceCheck check;
  const ScannerStatus s = session->status();
  check.motion_uri = s.motion_uri;
  check.head_uri = s.head_uri;
  check.head_serial = s.head_identity.serial;
  check.motion_serial = s.motion_identity.serial;
  for (const Axis axis : motion::all_axes) session->home(axis);
  session->motion().configure_trigger_degrees(0.0, 360.0 / 512.0, 512);
  session->move(Axis::turntable, 361.0, false);
  check.triggers = session->motion().trigger_counter();
  session->move(Axis::turntable, 0.0, false);
  check.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (check.triggers != 512) {
    throw DeviceError(
        DeviceFault::protocol,
        fmt::format("the simulated turntable gave {} trigger pulses in one turn, not 512", check.triggers));
  }
  return check;
}

}  // namespace scanmesh::app

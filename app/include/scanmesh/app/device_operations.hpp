#pragma once
// The operator's direct work with the scanner (docs/devices.md): status, homing, moves, the laser, a live
// watch, the simulator as a process of its own, and the demo's check of the devices. Each returns what
// happened and prints nothing; waits end early when the Progress passed is cancelled.
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include "scanmesh/app/scanner_session.hpp"
#include "scanmesh/base/progress.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"

namespace scanmesh::app {

/// The configuration in `path`, or the default (both devices simulated) for an empty path. Throws
/// FileError as drivers::load_device_config does.
drivers::DeviceConfig device_config(const std::string& path);

/// "turntable" or "carriage"; throws ArgumentError naming anything else.
Axis parse_axis(const std::string& name);

/// The axis after the call.
drivers::AxisStatus home_axis(ScannerSession& session, Axis axis);
drivers::AxisStatus move_axis(ScannerSession& session, Axis axis, double position, bool relative,
                              double speed);
/// Turns the turntable at `speed` deg/s for `seconds` (or until `progress` is cancelled), then stops it.
/// Returns the turntable after stopping. Throws DeviceError (motion) naming why when the turntable stops
/// before the time is up (another session's stop, a fault, an interlock).
drivers::AxisStatus rotate_for(ScannerSession& session, double speed, double seconds,
                               const Progress& progress);
/// Switches the laser; "on" stays on for `seconds` (or until cancelled) and is then switched off again,
/// since the laser needs a live host. Returns the status while it was as asked. Throws DeviceError
/// (motion) naming why when the laser goes off before the time is up.
ScannerStatus laser_for(ScannerSession& session, bool on, double seconds, const Progress& progress);
/// Laser off, axes stopped; the status after.
ScannerStatus stop_all(ScannerSession& session);
/// What `device stop` reached. Each device is tried on its own, so a head that is down does not keep the
/// axes running, nor a controller that is down the head's laser on.
struct StopReport {
  bool motion_reached = false;    ///< the laser request was cleared and both axes stopped
  std::string motion_problem;     ///< why not, when not
  drivers::MachineState machine;  ///< after the stop, when reached
  bool head_reached = false;      ///< the head's laser was switched off and its stream stopped
  bool head_in_use = false;       ///< not reached because another host holds it (it answers that host only)
  bool simulated = false;         ///< the configuration named sim://: the simulator this process started
  std::string head_problem;       ///< why not, when not
};
/// Stops whatever of the scanner `config` names can be reached, without taking control of it: the
/// controller takes a laser-off and a stop from any session (docs/protocol.md, "One controlling master").
/// The controller goes first: dropping its laser permit switches the head's laser off in hardware.
/// With a simulated device (sim://) the simulator this process starts is stopped.
StopReport stop_reachable(const drivers::DeviceConfig& config);
/// The controller's latched faults cleared (ScannerSession::reset); the status after.
ScannerStatus reset_machine(ScannerSession& session);

/// One line of `watch`.
struct WatchSample {
  double seconds = 0;  ///< since the watch began
  ScannerStatus status;
};
/// Calls `sample` every `interval` for `seconds` (0: until cancelled). Returns the number of samples.
std::size_t watch(ScannerSession& session, double seconds, std::chrono::milliseconds interval,
                  const Progress& progress, const std::function<void(const WatchSample&)>& sample);

struct SimulatorServeOptions {
  std::string config;  ///< a device configuration whose modbus-tcp:// and tcp:// URIs give the ports
  int motion_port = 1502, head_port = 7600;
  bool serial = false;
  double seconds = 0;  ///< 0: until cancelled
  double time_scale = 1.0;
  std::string fault_plan;  ///< a motion fault plan (JSON) to play
};
struct SimulatorEndpoints {
  std::string motion_uri, motion_serial_uri, head_uri;
};
/// Runs the simulated scanner on its ports until `seconds` pass or `progress` is cancelled; `started` is
/// called once it serves. Throws FileError for a bad configuration or fault plan, scanmesh::Error when a
/// port cannot be opened.
SimulatorEndpoints serve_simulator(const SimulatorServeOptions& options, const Progress& progress,
                                   const std::function<void(const SimulatorEndpoints&)>& started);

/// What the demo's device step saw: the simulated scanner reached over its real transports (Modbus TCP,
/// the head's TCP), both axes homed, one turn with the 512 position-compare triggers a scan uses.
struct DeviceCheck {
  std::string motion_uri, head_uri, head_serial;
  std::uint32_t motion_serial = 0;
  std::uint32_t triggers = 0;
  double ms = 0;
};
/// Throws DeviceError when the simulator does not behave as the machine should (no 512 triggers).
DeviceCheck check_simulated_devices();

}  // namespace scanmesh::app

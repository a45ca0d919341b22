#pragma once
// A connection to the scanner a device configuration names: the motion controller and the sensor head,
// the simulated scanner started in process when a device is sim://. What every device operation, the scan
// loop and the web server hold while they talk to the machine.
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "scanmesh/base/progress.hpp"
#include "scanmesh/drivers/device_config.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/protocol/motion_registers.hpp"

namespace scanmesh::sim {
class ScannerSim;
class ApplianceScene;
}  // namespace scanmesh::sim

namespace scanmesh::app {

using drivers::Axis;

/// Where a session is. `calibrated` and `scanning` come with acquisition; until then a session is never in
/// them.
enum class SessionState {
  connected,   ///< both devices answer; at least one axis is not homed
  homed,       ///< both axes homed, no fault latched
  calibrated,  ///< homed, with a valid calibration loaded (acquisition)
  scanning,    ///< a scan is under way (acquisition)
  faulted,     ///< the last call failed with a DeviceError, or the controller latched a fault
};
const char* to_string(SessionState state) noexcept;

/// Everything an operator sees of the scanner at one moment.
struct ScannerStatus {
  SessionState state = SessionState::connected;
  bool simulated = false;  ///< the configuration named sim://: the simulator runs in this process
  std::string motion_uri, head_uri;
  drivers::MotionIdentity motion_identity;
  drivers::MachineState machine;
  drivers::AxisStatus turntable, carriage;
  std::uint32_t trigger_counter = 0;
  head::Identity head_identity;
  head::DeviceStatus head;
  /// Empty, or why the head was not read: another session or host holds it (head_fault in_use: the head
  /// answers one host at a time), or it is not reached (unreachable). The controller is read either way.
  std::string head_unavailable;
  DeviceFault head_fault = DeviceFault::unreachable;  ///< with head_unavailable
  const drivers::AxisStatus& axis(Axis a) const noexcept {
    return a == Axis::turntable ? turntable : carriage;
  }
  bool laser_emitting() const noexcept { return (head.flags & head::DeviceStatus::laser_emitting) != 0; }
};

/// The motion controller and the sensor head `config` names, with its timeouts, retries and heartbeat
/// (URIs must be real ones, not sim://). Throw DeviceError when unreachable.
std::unique_ptr<drivers::MotionController> open_motion_controller(const drivers::DeviceConfig& config);
drivers::SensorHead open_sensor_head(const drivers::DeviceConfig& config);

/// One session with the scanner.
///
/// Ownership: the session owns its clients and, for sim://, the simulator they talk to; the simulator
/// outlives the clients so they can still switch the laser off and stop the axes on it.
///
/// Thread-safety: calls are serialised by the session, so any thread may call; a call that waits for
/// motion holds the session for the wait. safe_stop() does not wait for that: it goes straight to the
/// devices (the motion client serialises its own requests), so another thread can stop the machine while
/// a move is waited for.
///
/// Faults: every call but safe_stop() and state() throws DeviceError when a device fails or refuses
/// (DeviceFault says which: unreachable, timeout, corrupt, refused, motion, safety, protocol), after the
/// laser was switched off and the axes stopped; the session is faulted then. ArgumentError for a request
/// outside the machine's range.
class ScannerSession {
 public:
  /// Connects to both devices of `config`, starting the simulator for sim://. Throws DeviceError when a
  /// device cannot be reached or does not identify as expected, scanmesh::Error when the simulator cannot
  /// open its ports. A head held by another host or not reached is not an error here: the session goes on
  /// with the controller alone (status() says why), so a dead camera does not keep the axes from being
  /// homed, reset or stopped; every call that needs the head throws the DeviceError it gave.
  static std::unique_ptr<ScannerSession> open(const drivers::DeviceConfig& config);
  /// A session on an already running simulator that the session then owns (the demo's faster machine).
  static std::unique_ptr<ScannerSession> open_simulator(std::unique_ptr<sim::ScannerSim> simulator,
                                                        const drivers::DeviceConfig& timing);
  /// Laser off and axes stopped (best effort), then the devices closed and the simulator stopped.
  ~ScannerSession();
  ScannerSession(const ScannerSession&) = delete;
  ScannerSession& operator=(const ScannerSession&) = delete;

  ScannerStatus status();
  SessionState state();
  bool simulated() const noexcept { return simulator_ != nullptr; }
  /// For a simulated appliance, what stands before its camera (the simulated operator changes it when a
  /// calibration asks); null for a real scanner.
  sim::ApplianceScene* simulated_scene() noexcept;
  /// The simulator this session runs, for sim:// (its panel, its fault plans: the simulated machine's
  /// operator and the tests); null for a real scanner.
  sim::ScannerSim* simulator() noexcept { return simulator_.get(); }

  /// Homes the axis on its switch and waits (bounded by the controller's travel and homing speed).
  void home(Axis axis);
  /// Moves to `position` (degrees / mm), or by it when `relative`, and waits until in position.
  void move(Axis axis, double position, bool relative, const drivers::MoveProfile& profile = {});
  /// Turns the turntable continuously (deg/s, sign = direction) until stop().
  void rotate(double velocity);
  /// Decelerates both axes to rest.
  void stop();
  /// The laser request on the controller and the head.
  void set_laser(bool on);
  /// Clears the controller's latched faults (e-stop, watchdog, stall, end limit) and arms its watchdog
  /// again; refused, naming why, while the e-stop is pressed or the door is open.
  void reset();
  /// Lets `progress` interrupt the waits for motion (home, move): once it is cancelled (a Ctrl-C, SIGTERM,
  /// SIGHUP) the wait ends with Cancelled, after the laser was switched off and both axes stopped.
  /// `progress` must outlive the session's calls.
  void interrupt_with(const Progress& progress);
  /// Laser off first (head, then the controller's request), then both axes stopped; every step tried
  /// whatever the others do. Never throws.
  void safe_stop() noexcept;

  /// While the returned guard lives the host computes with the machine at rest (a calibration's fits, a
  /// scan's grid): the controller client is told the control loop is alive, so the watchdog does not stop
  /// a session that is only thinking. Hold it around computation only, never around a wait for motion.
  class HostWork {
   public:
    explicit HostWork(drivers::MotionController& motion);
    ~HostWork();
    HostWork(const HostWork&) = delete;
    HostWork& operator=(const HostWork&) = delete;

   private:
    std::jthread feeder_;
  };
  [[nodiscard]] std::unique_ptr<HostWork> host_work() { return std::make_unique<HostWork>(*motion_); }

  /// The clients, for work the session has no call for yet (the scan loop). Borrowed: valid while the
  /// session lives; calls on them bypass the session's serialisation.
  drivers::MotionController& motion() noexcept { return *motion_; }
  /// Throws the head's DeviceError (in_use, unreachable, ...) when the session has no head.
  drivers::SensorHead& head();

 private:
  ScannerSession() = default;
  void connect(const drivers::DeviceConfig& config);
  template <class F>
  auto guarded(F&& f) -> decltype(f());

  std::unique_ptr<sim::ScannerSim> simulator_;  // owned; declared first, so destroyed last
  std::unique_ptr<drivers::MotionController> motion_;
  std::unique_ptr<drivers::SensorHead> head_;  // null while the head is held elsewhere or not reached
  std::string head_unavailable_;               // why head_ is null
  DeviceFault head_fault_ = DeviceFault::unreachable;
  std::string head_uri_;
  std::mutex mutex_;  // serialises the calls (not safe_stop)
  bool faulted_ = false;
};

}  // namespace scanmesh::app

#include "scanmesh/app/scanner_session.hpp"

#include <algorithm>
#include <condition_variable>

#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::app {

const char* to_string(SessionState state) noexcept {
  switch (state) {
    case SessionState::connected:
      return "connected";
    case SessionState::homed:
      return "homed";
    case SessionState::calibrated:
      return "calibrated";
    case SessionState::scanning:
      return "scanning";
    case SessionState::faulted:
      return "faulted";
  }
  return "faulted";
}

std::unique_ptr<ScannerSession> ScannerSession::open(const drivers::DeviceConfig& config) {
  std::unique_ptr<ScannerSession> s(new ScannerSession());
  drivers::DeviceConfig resolved = config;
  if (config.motion.uri == "sim://" || config.head.uri == "sim://") {
    s->simulator_ = std::make_unique<sim::ScannerSim>(sim::appliance_options());
    if (resolved.motion.uri == "sim://") resolved.motion.uri = s->simulator_->motion_uri();
    if (resolved.head.uri == "sim://") {
      resolved.head.uri = s->simulator_->head_uri();
      // The simulated camera renders each frame on this machine's cores (55 ms on an idle 2-core one):
      // on a busy machine a frame can take seconds, which a real head's timeout would call a fault.
      resolved.head.timeout_ms = std::max(resolved.head.timeout_ms, 10000);
    }
  }
  s->connect(resolved);
  return s;
}

std::unique_ptr<ScannerSession> ScannerSession::open_simulator(std::unique_ptr<sim::ScannerSim> simulator,
                                                               const drivers::DeviceConfig& timing) {
  std::unique_ptr<ScannerSession> s(new ScannerSession());
  drivers::DeviceConfig config = timing;
  config.motion.uri = simulator->motion_uri();
  config.head.uri = simulator->head_uri();
  s->simulator_ = std::move(simulator);
  s->connect(config);
  return s;
}

std::unique_ptr<drivers::MotionController> open_motion_controller(const drivers::DeviceConfig& config) {
  drivers::ModbusEndpoint endpoint = drivers::parse_modbus_uri(config.motion.uri);
  endpoint.timeout_ms = config.motion.response_timeout_ms;
  drivers::MotionOptions motion;
  motion.read_attempts = 1 + config.motion.read_retries;
  motion.heartbeat_period = std::chrono::milliseconds(config.motion.heartbeat_ms);
  motion.watchdog_timeout_ms = std::uint16_t(config.motion.watchdog_ms);
  return std::make_unique<drivers::MotionController>(endpoint, motion);
}

drivers::SensorHead open_sensor_head(const drivers::DeviceConfig& config) {
  drivers::SensorHeadOptions head;
  head.control_timeout = std::chrono::milliseconds(config.head.timeout_ms);
  head.frame_timeout = std::chrono::milliseconds(config.head.timeout_ms);
  return drivers::SensorHead::open(config.head.uri, head);
}

void ScannerSession::connect(const drivers::DeviceConfig& config) {
  motion_ = open_motion_controller(config);
  head_uri_ = config.head.uri;
  try {
    head_ = std::make_unique<drivers::SensorHead>(open_sensor_head(config));
    (void)head_->identity();  // a head held by another host says so at the first request
  } catch (const DeviceError& e) {
    if (e.fault() != DeviceFault::in_use && e.fault() != DeviceFault::unreachable &&
        e.fault() != DeviceFault::timeout)
      throw;  // a device that answers wrongly is not the head this configuration names
    head_.reset();
    head_unavailable_ = e.what();
    head_fault_ = e.fault();
  }
}

ScannerSession::HostWork::HostWork(drivers::MotionController& motion)
    : feeder_([&motion](const std::stop_token& stop) {
        std::mutex m;
        std::condition_variable_any wake;
        while (!stop.stop_requested()) {
          motion.note_progress();
          std::unique_lock lock(m);
          wake.wait_for(lock, stop, std::chrono::milliseconds(200), [] { return false; });
        }
      }) {}

ScannerSession::HostWork::~HostWork() = default;  // the jthread asks its loop to stop, then joins it

sim::ApplianceScene* ScannerSession::simulated_scene() noexcept {
  return simulator_ ? simulator_->scene() : nullptr;
}

drivers::SensorHead& ScannerSession::head() {
  if (!head_) throw DeviceError(head_fault_, head_unavailable_);
  return *head_;
}

ScannerSession::~ScannerSession() {
  // The clients go first (each switches the laser off and stops what it drives), the simulator last.
  head_.reset();
  motion_.reset();
  simulator_.reset();
}

template <class F>
auto ScannerSession::guarded(F&& f) -> decltype(f()) {
  const std::lock_guard lock(mutex_);
  try {
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      faulted_ = false;
    } else {
      auto r = f();
      faulted_ = false;
      return r;
    }
  } catch (const DeviceError&) {
    faulted_ = true;
    safe_stop();
    throw;
  } catch (...) {
    safe_stop();
    throw;
  }
}

ScannerStatus ScannerSession::status() {
  return guarded([&] {
    ScannerStatus s;
    s.simulated = simulated();
    s.motion_uri = drivers::to_uri(motion_->endpoint());
    s.head_uri = head_ ? head_->uri() : head_uri_;
    s.motion_identity = motion_->identity();
    s.machine = motion_->machine_state();
    s.turntable = motion_->status(Axis::turntable);
    s.carriage = motion_->status(Axis::carriage);
    s.trigger_counter = motion_->trigger_counter();
    if (head_) {
      // A head whose link was lost (a fault during a scan) is reported as such, not as a failed status:
      // the controller's state is what an operator needs then.
      try {
        s.head_identity = head_->identity();
        s.head = head_->status();
      } catch (const DeviceError& e) {
        if (e.fault() != DeviceFault::unreachable && e.fault() != DeviceFault::timeout) throw;
        s.head_unavailable = e.what();
        s.head_fault = e.fault();
      }
    } else {
      s.head_unavailable = head_unavailable_;
      s.head_fault = head_fault_;
    }
    const bool latched =
        s.machine.estop || s.machine.watchdog_tripped || s.turntable.fault || s.carriage.fault;
    s.state = latched || faulted_                     ? SessionState::faulted
              : s.turntable.homed && s.carriage.homed ? SessionState::homed
                                                      : SessionState::connected;
    return s;
  });
}

SessionState ScannerSession::state() { return status().state; }

void ScannerSession::home(Axis axis) {
  guarded([&] { motion_->home(axis); });
}

void ScannerSession::move(Axis axis, double position, bool relative, const drivers::MoveProfile& profile) {
  guarded([&] {
    if (relative) {
      motion_->move_relative(axis, position, profile);
    } else {
      motion_->move_absolute(axis, position, profile);
    }
  });
}

void ScannerSession::rotate(double velocity) {
  guarded([&] { motion_->rotate_continuous(velocity); });
}

void ScannerSession::stop() {
  guarded([&] { motion_->stop(); });
}

void ScannerSession::set_laser(bool on) {
  guarded([&] {
    if (on) (void)head();  // refused before the controller is asked, while another host holds the head
    motion_->set_laser(on);
    if (head_) head_->set_laser(on);
  });
}

void ScannerSession::interrupt_with(const Progress& progress) {
  motion_->set_interrupt([&progress] { progress.check(); });
}

void ScannerSession::reset() {
  guarded([&] { motion_->reset(); });
}

void ScannerSession::safe_stop() noexcept {
  try {
    if (head_) head_->set_laser(false);
  } catch (...) {  // NOLINT(bugprone-empty-catch): the next step matters more than this failure
  }
  // Frames still on their way would otherwise reach the next operation of this session as its own.
  try {
    if (head_) head_->stop_streaming();
  } catch (...) {  // NOLINT(bugprone-empty-catch)
  }
  // The controller only where this session commanded it: a session that only read must not stop what
  // another session runs.
  try {
    if (motion_ && motion_->armed()) motion_->set_laser(false);
  } catch (...) {  // NOLINT(bugprone-empty-catch)
  }
  try {
    if (motion_ && motion_->armed()) motion_->stop();
  } catch (...) {  // NOLINT(bugprone-empty-catch)
  }
}

}  // namespace scanmesh::app

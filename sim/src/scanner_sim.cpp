#include "scanmesh/sim/scanner_sim.hpp"

#include <chrono>
#include <utility>

namespace scanmesh::sim {

ScannerSim::ScannerSim(ScannerSimOptions options) : motion_(std::make_unique<MotionSim>(options.motion)) {
  motion_->set_fault_plan(options.motion_faults);
  modbus_tcp_ = ModbusServer::tcp(*motion_, options.motion_port);
  if (options.serial_line) modbus_pty_ = ModbusServer::pty(*motion_);
  MotionSim* motion = motion_.get();
  options.head.laser_permitted = [motion] { return motion->laser_permit(); };
  options.head.axes_now = [motion] {
    return TriggerPulse{motion->actual_counts(motion::Axis::turntable),
                        motion->actual_counts(motion::Axis::carriage)};
  };
  head_ = std::make_unique<HeadTcpServer>(std::move(options.head), options.head_port);
  // The trigger line with its sync data: each pulse reaches the head with the encoder counts the
  // controller latched at the crossing, within a millisecond of it.
  trigger_line_ = std::thread([this] {
    (void)motion_->take_trigger_latches();  // pulses from before the head was listening
    while (!stop_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      for (const auto& latch : motion_->take_trigger_latches())
        head_->trigger({latch.turntable_counts, latch.carriage_counts});
    }
  });
}

// Servers first (they borrow the controller), the controller last.
ScannerSim::~ScannerSim() {
  stop_ = true;
  trigger_line_.join();
  head_.reset();
  modbus_pty_.reset();
  modbus_tcp_.reset();
}

std::string ScannerSim::motion_uri() const { return modbus_tcp_->uri(); }
std::string ScannerSim::motion_serial_uri() const { return modbus_pty_ ? modbus_pty_->uri() : std::string(); }
std::string ScannerSim::head_uri() const { return head_->uri(); }

}  // namespace scanmesh::sim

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
  head_ = std::make_unique<HeadTcpServer>(std::move(options.head), options.head_port);
  trigger_line_ = std::thread([this] {
    std::uint32_t seen = motion_->trigger_counter();
    while (!stop_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      const std::uint32_t now = motion_->trigger_counter();
      if (now < seen) seen = 0;  // the trigger was set up again: its counter restarted
      for (; seen < now; ++seen) head_->trigger();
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

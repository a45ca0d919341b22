#include "scanmesh/sim/scanner_sim.hpp"

#include <utility>

namespace scanmesh::sim {

ScannerSim::ScannerSim(ScannerSimOptions options) : motion_(std::make_unique<MotionSim>(options.motion)) {
  motion_->set_fault_plan(options.motion_faults);
  modbus_tcp_ = ModbusServer::tcp(*motion_, options.motion_port);
  if (options.serial_line) modbus_pty_ = ModbusServer::pty(*motion_);
  MotionSim* motion = motion_.get();
  options.head.laser_permitted = [motion] { return motion->laser_permit(); };
  head_ = std::make_unique<HeadTcpServer>(std::move(options.head), options.head_port);
}

// Servers first (they borrow the controller), the controller last.
ScannerSim::~ScannerSim() {
  head_.reset();
  modbus_pty_.reset();
  modbus_tcp_.reset();
}

std::string ScannerSim::motion_uri() const { return modbus_tcp_->uri(); }
std::string ScannerSim::motion_serial_uri() const { return modbus_pty_ ? modbus_pty_->uri() : std::string(); }
std::string ScannerSim::head_uri() const { return head_->uri(); }

}  // namespace scanmesh::sim

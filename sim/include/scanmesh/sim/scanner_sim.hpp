#pragma once
// The whole simulated scanner as devices on real transports: the motion controller served over Modbus TCP
// (and, if asked, RTU on a pty pair) and the sensor head over its framed TCP protocol, the head's laser
// wired to the controller's laser permit as the real machine's interlock is, and the controller's
// position-compare trigger output wired to the head's trigger input (docs/hardware.md). What
// `scanmesh sim serve` runs as its own process, and what a device configuration of sim:// starts in process.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "scanmesh/sim/appliance_scene.hpp"
#include "scanmesh/sim/head_sim.hpp"
#include "scanmesh/sim/modbus_server.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"
#include "scanmesh/sim/motion_sim.hpp"

namespace scanmesh::sim {

struct ScannerSimOptions {
  std::uint16_t motion_port = 0;  ///< Modbus TCP on 127.0.0.1; 0: a free port
  std::uint16_t head_port = 0;    ///< the head's framed protocol on 127.0.0.1; 0: a free port
  bool serial_line = false;       ///< also serve the controller as RTU on a pty pair
  MotionSimOptions motion;
  HeadSimConfig head;  ///< its laser_permitted is replaced by the controller's permit
  MotionFaultPlan motion_faults;
};

/// The appliance as it ships: the CLS-20 head (1280 x 1024) whose camera sees `figure` (a make_figure name)
/// on the turntable, rendered at each exposure; what sim:// runs. Throws ArgumentError for an unknown
/// figure.
ScannerSimOptions appliance_options(const std::string& figure = "head", std::uint64_t seed = 1);

class ScannerSim {
 public:
  /// Starts every server. Throws scanmesh::Error naming the port when one cannot be opened.
  explicit ScannerSim(ScannerSimOptions options = {});
  ~ScannerSim();
  ScannerSim(const ScannerSim&) = delete;
  ScannerSim& operator=(const ScannerSim&) = delete;

  MotionSim& motion() noexcept { return *motion_; }
  HeadDevice& head() noexcept { return head_->device(); }
  /// What stands before the camera, when the head renders an ApplianceScene (appliance_options); else
  /// null.
  ApplianceScene* scene() noexcept;
  std::string motion_uri() const;         ///< modbus-tcp://127.0.0.1:PORT?unit=1
  std::string motion_serial_uri() const;  ///< modbus-rtu://PTY?…, empty without serial_line
  std::string head_uri() const;           ///< tcp://127.0.0.1:PORT
  /// The Modbus TCP server at motion_uri(): what a client sent it (fault tests check the client's part).
  ModbusServer& modbus_tcp() noexcept { return *modbus_tcp_; }

 private:
  std::unique_ptr<MotionSim> motion_;  // owned; the servers below borrow it
  std::unique_ptr<ModbusServer> modbus_tcp_, modbus_pty_;
  std::unique_ptr<HeadTcpServer> head_;
  // The trigger line: pulses the controller counted since the last look go to the head, polled every
  // millisecond of wall time (pulses closer together than that arrive together, each still exposes a frame).
  std::atomic<bool> stop_{false};
  std::thread trigger_line_;
};

}  // namespace scanmesh::sim

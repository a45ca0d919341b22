#pragma once
// The in-process simulated motion controller behind a real Modbus server, and a client connected to it.
#include <chrono>
#include <functional>
#include <memory>
#include <thread>

#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/sim/modbus_server.hpp"
#include "scanmesh/sim/motion_sim.hpp"

namespace scanmesh::test {

enum class Wire { tcp, pty };

/// Machine time runs 20x faster than wall time. The watchdog counts wall time: at 1 s, twenty of the
/// 50 ms heartbeats, it keeps a wide margin under sanitizers and still trips within a test's patience.
struct MotionRig {
  explicit MotionRig(Wire wire, double time_scale = 20.0, std::uint64_t seed = 7,
                     sim::MachineConstants machine = {})
      : sim(sim::MotionSimOptions{time_scale, seed, machine}),
        server(wire == Wire::tcp ? sim::ModbusServer::tcp(sim) : sim::ModbusServer::pty(sim)) {
    connect();
  }
  void connect() {
    drivers::MotionOptions options;
    options.heartbeat_period = std::chrono::milliseconds(50);
    options.watchdog_timeout_ms = 1000;
    client = std::make_unique<drivers::MotionController>(drivers::parse_modbus_uri(server->uri()), options);
  }

  sim::MotionSim sim;
  std::unique_ptr<sim::ModbusServer> server;
  std::unique_ptr<drivers::MotionController> client;
};

/// Polls `condition` every 5 ms until it holds or `bound` passes; returns whether it held.
inline bool eventually(const std::function<bool()>& condition,
                       std::chrono::milliseconds bound = std::chrono::milliseconds(5000)) {
  const auto deadline = std::chrono::steady_clock::now() + bound;
  while (std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return condition();
}

}  // namespace scanmesh::test

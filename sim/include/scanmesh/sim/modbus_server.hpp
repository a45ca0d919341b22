#pragma once
// The simulated motion controller as a real Modbus device: a libmodbus server on loopback TCP, or on a
// serial line the simulator creates (two ptys whose masters a relay thread joins, as `socat pty pty` does;
// the server opens one slave with modbus_new_rtu, the client gets the other's path). Wire faults of the
// simulator's fault plan are applied here; crc_error flips the reply's last byte in the relay.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "scanmesh/sim/motion_sim.hpp"

namespace scanmesh::sim {

class ModbusServer {
 public:
  /// Serves `sim` on 127.0.0.1:`port` (0: a free port, see port()). `sim` is borrowed and must outlive the
  /// server. Throws scanmesh::Error when the socket cannot be opened.
  static std::unique_ptr<ModbusServer> tcp(MotionSim& sim, std::uint16_t port = 0, int unit = 1);
  /// Creates the pty pair and serves `sim` as RTU unit `unit` on it; the client opens client_path() with
  /// the same serial settings (a pty ignores the baud rate; libmodbus uses it for its frame timing).
  static std::unique_ptr<ModbusServer> pty(MotionSim& sim, int unit = 1, int baud = 115200,
                                           char parity = 'E');

  /// Stops the server thread (and relay), closes every descriptor.
  ~ModbusServer();
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;

  std::uint16_t port() const;       ///< TCP: the bound port; pty: 0
  std::string client_path() const;  ///< pty: the client's device path; TCP: empty
  std::string uri() const;          ///< the device URI a client connects with
  std::uint64_t requests() const;   ///< requests received (answered or not)

  /// One register write as it arrived on the wire, whatever the simulator or the fault plan made of it:
  /// what a client sent, for tests that check the client made the machine safe itself.
  struct Write {
    std::uint16_t address = 0;
    std::vector<std::uint16_t> values;
  };
  /// The writes received since the last clear_writes(), oldest first; at most the last 4096.
  std::vector<Write> writes() const;
  void clear_writes();

  struct Impl;

 private:
  explicit ModbusServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;  // owned
};

}  // namespace scanmesh::sim

// Modbus register round trips per second against the simulated motion controller, over loopback TCP and
// over the pty pair: the client's status() (one 12-register read with its checks, decoding and retry
// bookkeeping) against a raw libmodbus read loop of the same 12 registers on its own connection (the
// reference), in the same run.
#include <benchmark/benchmark.h>
#include <modbus/modbus.h>

#include <array>
#include <cstdint>
#include <memory>

#include "bench_main.hpp"
#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/sim/modbus_server.hpp"
#include "scanmesh/sim/motion_sim.hpp"

namespace {

using namespace scanmesh;

struct Device {
  explicit Device(bool pty) : server(pty ? sim::ModbusServer::pty(sim) : sim::ModbusServer::tcp(sim)) {}
  sim::MotionSim sim;
  std::unique_ptr<sim::ModbusServer> server;
};

Device& device(bool pty) {
  static Device tcp(false);
  static Device rtu(true);
  return pty ? rtu : tcp;
}

void BM_MotionClientStatus(benchmark::State& state) {
  const bool pty = state.range(0) == 1;
  drivers::MotionOptions options;
  options.heartbeat_period = std::chrono::milliseconds(0);  // only the measured requests on the line
  drivers::MotionController client(drivers::parse_modbus_uri(device(pty).server->uri()), options);
  for (auto _ : state) benchmark::DoNotOptimize(client.status(drivers::Axis::turntable));
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(pty ? "pty" : "tcp");
}
BENCHMARK(BM_MotionClientStatus)->Arg(0)->Arg(1)->UseRealTime();

// Reference: libmodbus's own read loop (as its bandwidth-client example), no checks beyond the return code.
void BM_RawModbusRead(benchmark::State& state) {
  const bool pty = state.range(0) == 1;
  const auto endpoint = drivers::parse_modbus_uri(device(pty).server->uri());
  modbus_t* ctx = pty ? modbus_new_rtu(endpoint.device.c_str(), endpoint.baud, endpoint.parity, 8, 1)
                      : modbus_new_tcp(endpoint.host.c_str(), endpoint.port);
  modbus_set_slave(ctx, endpoint.unit);
  if (modbus_connect(ctx) != 0) {
    state.SkipWithError("cannot connect");
    modbus_free(ctx);
    return;
  }
  std::array<std::uint16_t, motion::axis_block_size> block{};
  for (auto _ : state) {
    if (modbus_read_registers(ctx, motion::axis_block_base(motion::Axis::turntable), motion::axis_block_size,
                              block.data()) != motion::axis_block_size) {
      state.SkipWithError("read failed");
      break;
    }
    benchmark::DoNotOptimize(block);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(pty ? "pty" : "tcp");
  modbus_close(ctx);
  modbus_free(ctx);
}
BENCHMARK(BM_RawModbusRead)->Arg(0)->Arg(1)->UseRealTime();

SCANMESH_COMPARE("BM_MotionClientStatus/0/real_time", "BM_RawModbusRead/0/real_time", "tcp: within 1.2x");
SCANMESH_COMPARE("BM_MotionClientStatus/1/real_time", "BM_RawModbusRead/1/real_time", "pty: within 1.2x");

}  // namespace

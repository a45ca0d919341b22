// Sensor-head frame throughput: the SensorHead client over TCP and over the umockdev libusb path, each
// receiving 320 x 240 grey frames from the simulated head in free-run, against a raw loopback socket
// copying the same encoded frame bytes (no parsing, no CRC, no simulator) in the same run.
// The USB benchmark needs umockdev-wrapper (scripts/bench runs it so); without it it reports an error.
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <thread>

#include "bench_main.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/sim/head_sim.hpp"
#include "scanmesh/sim/head_usb_sim.hpp"

namespace {

using namespace scanmesh;
using namespace std::chrono_literals;

constexpr std::uint16_t width = 320;
constexpr std::uint16_t height = 240;

sim::HeadSimConfig bench_config() {
  sim::HeadSimConfig c;
  c.seed = 3;
  c.width = width;
  c.height = height;
  return c;
}

void stream_frames(benchmark::State& state, drivers::SensorHead& head) {
  head.set_laser(true);
  head.start_streaming();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const auto f = head.next_frame();
    bytes += f.pixels.size() + head::frame_header_length;
    benchmark::DoNotOptimize(f.pixels.data());
  }
  head.stop_streaming();
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_HeadTcpFrames(benchmark::State& state) {
  sim::HeadTcpServer server(bench_config());
  auto head = drivers::SensorHead::open(server.uri());
  stream_frames(state, head);
}
BENCHMARK(BM_HeadTcpFrames)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_HeadUsbFrames(benchmark::State& state) {
  if (!sim::HeadUsbSim::available()) {
    state.SkipWithError("not under umockdev-wrapper: run `umockdev-wrapper bench_head`");
    return;
  }
  sim::HeadUsbSim usb(bench_config());
  auto head = drivers::SensorHead::open("usb://1209:5CA9");
  stream_frames(state, head);
}
BENCHMARK(BM_HeadUsbFrames)->UseRealTime()->Unit(benchmark::kMicrosecond);

// Reference: the same encoded frame bytes written by a thread into a loopback TCP socket and read back
// into a buffer, one frame per iteration.
void BM_RawSocketFrames(benchmark::State& state) {
  const auto frame = head::encode_frame(head::FrameHeader{.width = width, .height = height},
                                        sim::HeadDevice::render(3, 0, width, height, true));
  int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  ::bind(listener, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::listen(listener, 1);
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&a), &len);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    const int out = ::accept(listener, nullptr, nullptr);
    while (!stop.load()) {
      std::size_t sent = 0;
      while (sent < frame.size()) {
        const ssize_t n = ::send(out, frame.data() + sent, frame.size() - sent, MSG_NOSIGNAL);
        if (n <= 0) break;
        sent += static_cast<std::size_t>(n);
      }
      if (sent < frame.size()) break;
    }
    ::close(out);
  });
  const int in = ::socket(AF_INET, SOCK_STREAM, 0);
  ::connect(in, reinterpret_cast<sockaddr*>(&a), sizeof a);
  std::vector<std::uint8_t> buffer(frame.size());
  for (auto _ : state) {
    std::size_t got = 0;
    while (got < buffer.size()) {
      const ssize_t n = ::recv(in, buffer.data() + got, buffer.size() - got, 0);
      if (n <= 0) break;
      got += static_cast<std::size_t>(n);
    }
    benchmark::DoNotOptimize(buffer.data());
  }
  stop = true;
  ::close(in);  // the writer's next send fails and it exits
  writer.join();
  ::close(listener);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * frame.size()));
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RawSocketFrames)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace

SCANMESH_COMPARE("BM_HeadTcpFrames/real_time", "BM_RawSocketFrames/real_time", "");
SCANMESH_COMPARE("BM_HeadUsbFrames/real_time", "BM_RawSocketFrames/real_time", "");

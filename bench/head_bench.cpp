// Sensor-head frame throughput at the camera's 1280 x 1024, in the same run:
// - BM_HeadClientTcpFrames: the SensorHead client over TCP (receive, parse, CRC check, counter checks) from
//   a peer that streams pre-encoded frames as fast as the socket takes them: the client's own cost;
// - BM_RawSocketFrames, its reference: the same frame bytes copied through a loopback socket into a buffer
//   (no parsing, no CRC);
// - BM_HeadTcpFrames and BM_HeadUsbFrames: end to end from the simulated head, whose frame rendering is part
//   of the time; the USB one needs umockdev-wrapper (scripts/bench runs it so), without it it reports an
//   error.
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <zlib.h>

#include <fmt/format.h>
#include <array>
#include <atomic>
#include <thread>

#include "bench_main.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/sim/head_sim.hpp"
#include "scanmesh/sim/head_usb_sim.hpp"

namespace {

using namespace scanmesh;
using namespace std::chrono_literals;

constexpr std::uint16_t width = 1280;
constexpr std::uint16_t height = 1024;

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
  auto head = drivers::SensorHead::open(fmt::format("usb://1209:5CA9?transfers={}", state.range(0)));
  stream_frames(state, head);
}
// One transfer at a time (the synchronous path the driver had), and the default four queued.
BENCHMARK(BM_HeadUsbFrames)->Arg(1)->Arg(4)->UseRealTime()->Unit(benchmark::kMicrosecond);

/// A listening socket on 127.0.0.1 and its address.
int listen_loopback(sockaddr_in& a) {
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  a = {};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  ::bind(listener, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::listen(listener, 1);
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&a), &len);
  return listener;
}

bool send_all(int fd, const std::uint8_t* data, std::size_t size) {
  std::size_t sent = 0;
  while (sent < size) {
    const ssize_t n = ::send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

/// A head stand-in that answers every request (status ok, zero bytes of the right length) and, between
/// START_STREAM and STOP_STREAM, sends one pre-rendered frame after another with consecutive counters.
/// Only the 52 header bytes change per frame; its CRC is carried on from the payload's with zlib's
/// crc32_combine, so the peer costs next to nothing beside the socket.
class FramePeer {
 public:
  FramePeer() : listener_(listen_loopback(address_)) {
    pixels_ = sim::HeadDevice::render(3, 0, width, height, true);
    pixels_crc_ = crc32(0L, pixels_.data(), static_cast<uInt>(pixels_.size()));
    thread_ = std::thread([this] { serve(); });
  }
  ~FramePeer() {
    stop_ = true;
    thread_.join();
    ::close(listener_);
  }
  FramePeer(const FramePeer&) = delete;
  FramePeer& operator=(const FramePeer&) = delete;
  std::string uri() const { return "tcp://127.0.0.1:" + std::to_string(ntohs(address_.sin_port)); }

 private:
  void serve() {
    pollfd p{listener_, POLLIN, 0};
    while (!stop_ && ::poll(&p, 1, 50) == 0) {
    }
    if (stop_) return;
    const int fd = ::accept(listener_, nullptr, nullptr);
    head::FrameHeader h{.laser_on = true, .width = width, .height = height};
    std::vector<std::uint8_t> header = head::encode_frame(h, pixels_);
    header.resize(head::frame_header_length);
    std::vector<std::uint8_t> in;
    bool streaming = false;
    while (!stop_) {
      pollfd q{fd, static_cast<short>(POLLIN | (streaming ? POLLOUT : 0)), 0};
      if (::poll(&q, 1, 20) <= 0) continue;
      if (q.revents & POLLIN) {
        std::array<std::uint8_t, 4096> chunk{};
        const ssize_t n = ::recv(fd, chunk.data(), chunk.size(), 0);
        if (n <= 0) break;
        in.insert(in.end(), chunk.begin(), chunk.begin() + n);
        while (in.size() >= head::message_header_length) {
          head::ControlMessage m;
          std::uint32_t length = 0;
          if (!head::decode_message_header(in, m, length) || in.size() < head::message_header_length + length)
            break;
          in.erase(in.begin(),
                   in.begin() + static_cast<std::ptrdiff_t>(head::message_header_length + length));
          const auto code = static_cast<head::Request>(m.code);
          if (code == head::Request::start_stream) streaming = true;
          if (code == head::Request::stop_stream) streaming = false;
          head::ControlMessage r;
          r.magic = head::reply_magic;
          r.code = m.code;
          r.sequence = m.sequence;
          const auto* info = head::find_request(m.code);
          if (info && info->direction == head::Direction::in) r.payload.assign(info->length, 0);
          const auto bytes = head::encode_message(r);
          if (!send_all(fd, bytes.data(), bytes.size())) break;
        }
        continue;
      }
      if (streaming) {
        h.frame_counter = counter_++;
        h.trigger_counter = h.frame_counter;
        // Counter fields in the header, then its CRC as if computed over header and payload.
        head::store_u32(header.data() + 8, h.frame_counter);
        head::store_u32(header.data() + 12, h.trigger_counter);
        const uLong crc = crc32_combine(crc32(0L, header.data(), head::frame_crc_offset), pixels_crc_,
                                        static_cast<z_off_t>(pixels_.size()));
        head::store_u32(header.data() + head::frame_crc_offset, static_cast<std::uint32_t>(crc));
        if (!send_all(fd, header.data(), header.size()) || !send_all(fd, pixels_.data(), pixels_.size()))
          break;
      }
    }
    ::close(fd);
  }

  sockaddr_in address_{};
  int listener_;
  std::vector<std::uint8_t> pixels_;
  uLong pixels_crc_ = 0;
  std::uint32_t counter_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

void BM_HeadClientTcpFrames(benchmark::State& state) {
  FramePeer peer;
  auto head = drivers::SensorHead::open(peer.uri());
  stream_frames(state, head);
}
BENCHMARK(BM_HeadClientTcpFrames)->UseRealTime()->Unit(benchmark::kMicrosecond);

// Reference: the same encoded frame bytes written by a thread into a loopback TCP socket and read back
// into a buffer, one frame per iteration.
void BM_RawSocketFrames(benchmark::State& state) {
  const auto frame = head::encode_frame(head::FrameHeader{.width = width, .height = height},
                                        sim::HeadDevice::render(3, 0, width, height, true));
  sockaddr_in a{};
  const int listener = listen_loopback(a);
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

SCANMESH_COMPARE("BM_HeadClientTcpFrames/real_time", "BM_RawSocketFrames/real_time", "<= 1.25x (80 %)");
SCANMESH_COMPARE("BM_HeadTcpFrames/real_time", "BM_RawSocketFrames/real_time", "");
SCANMESH_COMPARE("BM_HeadUsbFrames/4/real_time", "BM_HeadUsbFrames/1/real_time", "<= 0.2x (5x faster)");

// libFuzzer target: the sensor-head client over its TCP transport, against a peer that sends whatever the
// input holds. Whatever arrives (garbage, truncated or stale replies, frames in any split, a silent or a
// closed connection), every call returns or throws scanmesh::Error within its bound, and every frame it
// hands out has the pixels its header announces.
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/head_client.hpp"

namespace {

using Clock = std::chrono::steady_clock;
constexpr auto timeout = std::chrono::milliseconds(20);
// What a call may take beyond its timeout: the scheduling of two threads on a loaded fuzzing machine, and
// the laser-off and stream stop a failure is followed by (each bounded by the timeout too).
constexpr auto slack = std::chrono::milliseconds(400);

int listening_socket(std::uint16_t& port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, 4) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    std::abort();
  port = ntohs(a.sin_port);
  return fd;
}

// The fake head: takes one connection, sends `bytes` in chunks of `chunk` while reading off whatever the
// client sends, then closes or (`hold`) keeps the connection open, silent, until the client closes it.
void peer(int listen_fd, std::span<const std::uint8_t> bytes, std::size_t chunk, bool hold) {
  pollfd p{listen_fd, POLLIN, 0};
  if (::poll(&p, 1, 1000) <= 0) return;
  const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) return;
  std::array<std::uint8_t, 4096> sink{};
  const auto drain = [&](int wait_ms) {
    pollfd q{fd, POLLIN, 0};
    if (::poll(&q, 1, wait_ms) <= 0) return true;
    return ::recv(fd, sink.data(), sink.size(), MSG_DONTWAIT) > 0;
  };
  for (std::size_t at = 0; at < bytes.size(); at += chunk) {
    const std::size_t n = std::min(chunk, bytes.size() - at);
    if (::send(fd, bytes.data() + at, n, MSG_NOSIGNAL) != static_cast<ssize_t>(n)) break;
    if (!drain(0)) break;
  }
  if (hold) {
    const auto until = Clock::now() + std::chrono::seconds(2);
    while (Clock::now() < until && drain(10)) {
    }
  }
  ::close(fd);
}

template <class F>
void bounded(F&& call) {
  const auto start = Clock::now();
  try {
    call();
  } catch (const scanmesh::Error&) {  // every failure is one of ours, with its message
  }
  if (Clock::now() - start > timeout + slack) std::abort();  // a wait that ignored its bound
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static std::uint16_t port = 0;
  static const int listen_fd = listening_socket(port);
  // The first byte: the chunk size of the peer's sends, and whether it hangs up or falls silent after.
  const std::size_t chunk = 1 + (data[0] >> 1);
  const bool hold = (data[0] & 1) != 0;
  std::thread fake(peer, listen_fd, std::span(data + 1, size - 1), chunk, hold);
  {
    scanmesh::drivers::SensorHeadOptions options;
    options.control_timeout = timeout;
    options.frame_timeout = timeout;
    std::optional<scanmesh::drivers::SensorHead> head;
    bounded([&] {
      head.emplace(scanmesh::drivers::SensorHead::open("tcp://127.0.0.1:" + std::to_string(port), options));
    });
    if (head) {
      bounded([&] { (void)head->identity(); });
      bounded([&] { (void)head->status(); });
      bounded([&] { head->start_streaming(); });
      for (int i = 0; i < 3; ++i) {
        bounded([&] {
          const auto frame = head->next_frame();
          if (frame.pixels.size() != std::size_t(frame.header.width) * frame.header.height *
                                         scanmesh::head::bytes_per_pixel(frame.header.pixel_format))
            std::abort();
        });
      }
      bounded([&] { head->close(); });
    }
  }
  fake.join();
  return 0;
}

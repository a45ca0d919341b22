// Every wait on a TCP link is bounded, whatever the peer does: a peer that floods bytes, one that trickles
// its reply a byte at a time and one that never answers all end in a timeout within the caller's bound.
// Host names resolve for both links, and a lookup whose name server never answers is bounded too. The
// peers are small hostile servers written here, not the simulator.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <mutex>
#include <thread>

#include "base/test_files.hpp"
#include "drivers/motion_rig.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/protocol/device_error.hpp"

namespace scanmesh::test {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

/// A TCP server on loopback that accepts one connection and runs `behaviour` on it until told to stop.
class HostilePeer {
 public:
  using Behaviour = std::function<void(int fd, const std::atomic<bool>& stop)>;

  explicit HostilePeer(Behaviour behaviour) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(listen_fd_, 4), 0);
    socklen_t len = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this, behaviour = std::move(behaviour)] {
      pollfd p{listen_fd_, POLLIN, 0};
      while (!stop_ && ::poll(&p, 1, 50) == 0) {
      }
      if (stop_) return;
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) return;
      behaviour(fd, stop_);
      ::close(fd);
    });
  }
  ~HostilePeer() {
    stop_ = true;
    thread_.join();
    ::close(listen_fd_);
  }
  HostilePeer(const HostilePeer&) = delete;
  HostilePeer& operator=(const HostilePeer&) = delete;

  std::uint16_t port() const { return port_; }

 private:
  int listen_fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// Reads exactly `n` bytes unless `stop` is raised or the client closes; false then.
bool read_exactly(int fd, std::uint8_t* out, std::size_t n, const std::atomic<bool>& stop) {
  std::size_t have = 0;
  while (have < n && !stop) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    const ssize_t r = ::recv(fd, out + have, n - have, 0);
    if (r <= 0) return false;
    have += std::size_t(r);
  }
  return have == n;
}

/// The next request the client sent, or nothing once it closed or `stop` was raised.
std::optional<head::ControlMessage> read_request(int fd, const std::atomic<bool>& stop) {
  std::array<std::uint8_t, head::message_header_length> header{};
  if (!read_exactly(fd, header.data(), header.size(), stop)) return std::nullopt;
  head::ControlMessage m;
  std::uint32_t length = 0;
  if (!head::decode_message_header(header, m, length)) return std::nullopt;
  m.payload.resize(length);
  if (length > 0 && !read_exactly(fd, m.payload.data(), length, stop)) return std::nullopt;
  return m;
}

/// The correct reply to `request`: status ok with the payload length the request's direction needs.
std::vector<std::uint8_t> reply_to(const head::ControlMessage& request) {
  head::ControlMessage reply;
  reply.magic = head::reply_magic;
  reply.code = request.code;
  reply.sequence = request.sequence;
  const auto* info = head::find_request(request.code);
  if (info != nullptr && info->direction == head::Direction::in) reply.payload.assign(info->length, 0);
  return head::encode_message(reply);
}

void flood(int fd, const std::atomic<bool>& stop) {
  // Garbage with no message or frame magic in it, as fast as the link takes it, for at most 20 s (so a
  // client without a bound ends the test late instead of never).
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  const std::vector<std::uint8_t> junk(4096, 0xA5);
  const auto until = Clock::now() + 20s;
  while (!stop && Clock::now() < until) {
    std::array<std::uint8_t, 4096> sink{};
    while (::recv(fd, sink.data(), sink.size(), 0) > 0) {
    }
    if (::send(fd, junk.data(), junk.size(), MSG_NOSIGNAL) < 0 && errno != EAGAIN) return;
    pollfd p{fd, POLLOUT, 0};
    ::poll(&p, 1, 5);
  }
}

drivers::SensorHeadOptions tight() {
  drivers::SensorHeadOptions o;
  o.control_timeout = 300ms;
  o.frame_timeout = 300ms;
  return o;
}

/// Runs `f`, which must throw DeviceError, and returns it with the time it took.
template <typename F>
std::pair<DeviceError, Clock::duration> timed_error(F&& f) {
  const auto start = Clock::now();
  try {
    f();
  } catch (const DeviceError& e) {
    return {e, Clock::now() - start};
  }
  ADD_FAILURE() << "no DeviceError thrown";
  return {DeviceError(DeviceFault::protocol, "none"), Clock::now() - start};
}

// A request's wait, and the laser-off and stream stop that follow its failure, are 300 ms each: three of
// them, with room for a loaded machine, stay well inside 2 s. Before each transport loop checked its
// deadline on every pass, the flooding peer held the client for its whole 20 s.
constexpr auto request_bound = 2s;

TEST(HeadLinkBounds, AFloodingHeadCannotStretchARequest) {
  HostilePeer peer(flood);
  auto head = drivers::SensorHead::open(fmt::format("tcp://127.0.0.1:{}", peer.port()), tight());
  const auto [error, took] = timed_error([&] { head.identity(); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_NE(std::string(error.what()).find("did not answer GET_IDENTITY within the timeout"),
            std::string::npos)
      << error.what();
  EXPECT_LT(took, request_bound);
}

TEST(HeadLinkBounds, AFloodingHeadCannotStretchTheWaitForAFrame) {
  HostilePeer peer([](int fd, const std::atomic<bool>& stop) {
    // Answers every request until streaming starts, then floods.
    while (auto r = read_request(fd, stop)) {
      const auto reply = reply_to(*r);
      ::send(fd, reply.data(), reply.size(), MSG_NOSIGNAL);
      if (r->code == static_cast<std::uint8_t>(head::Request::start_stream)) return flood(fd, stop);
    }
  });
  auto head = drivers::SensorHead::open(fmt::format("tcp://127.0.0.1:{}", peer.port()), tight());
  head.start_streaming();
  const auto [error, took] = timed_error([&] { head.next_frame(); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_LT(took, request_bound);
}

TEST(HeadLinkBounds, ATricklingReplyTimesOutAtTheBoundInsteadOfArrivingLate) {
  // The identity reply (60 bytes) one byte every 25 ms takes 1.5 s: five times the bound. Without the
  // check on every pass, each byte renewed the wait and the request succeeded after 1.5 s.
  HostilePeer peer([](int fd, const std::atomic<bool>& stop) {
    while (auto r = read_request(fd, stop)) {
      for (const std::uint8_t byte : reply_to(*r)) {
        if (stop) return;
        ::send(fd, &byte, 1, MSG_NOSIGNAL);
        std::this_thread::sleep_for(25ms);
      }
    }
  });
  auto head = drivers::SensorHead::open(fmt::format("tcp://127.0.0.1:{}", peer.port()), tight());
  const auto [error, took] = timed_error([&] { head.identity(); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_LT(took, request_bound) << "the reply was waited for past its bound";
}

TEST(HeadLinkBounds, ASilentHeadTimesOut) {
  HostilePeer peer([](int fd, const std::atomic<bool>& stop) {
    while (read_request(fd, stop)) {
    }
  });
  auto head = drivers::SensorHead::open(fmt::format("tcp://127.0.0.1:{}", peer.port()), tight());
  const auto [error, took] = timed_error([&] { head.status(); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_LT(took, request_bound);
}

TEST(HeadLaserOff, ALaserOnWhoseReplyIsLostIsFollowedByLaserOff) {
  // The head may have switched the laser on and lost only its reply: the client must not leave it at that.
  // The peer answers every request but SET_LASER(1), and records what the client sent.
  std::mutex mutex;
  std::vector<std::pair<std::uint8_t, int>> sent;  // code, first payload byte (-1: none)
  HostilePeer peer([&](int fd, const std::atomic<bool>& stop) {
    while (auto r = read_request(fd, stop)) {
      {
        const std::lock_guard lock(mutex);
        sent.emplace_back(r->code, r->payload.empty() ? -1 : r->payload[0]);
      }
      if (r->code == static_cast<std::uint8_t>(head::Request::set_laser) &&
          r->payload == std::vector<std::uint8_t>{1})
        continue;
      const auto reply = reply_to(*r);
      ::send(fd, reply.data(), reply.size(), MSG_NOSIGNAL);
    }
  });
  auto head = drivers::SensorHead::open(fmt::format("tcp://127.0.0.1:{}", peer.port()), tight());
  const auto [error, took] = timed_error([&] { head.set_laser(true); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_LT(took, request_bound);
  const auto set_laser = static_cast<std::uint8_t>(head::Request::set_laser);
  const auto stop_stream = static_cast<std::uint8_t>(head::Request::stop_stream);
  ASSERT_TRUE(eventually([&] {
    const std::lock_guard lock(mutex);
    return sent.size() >= 3;
  }));
  const std::lock_guard lock(mutex);
  const std::vector<std::pair<std::uint8_t, int>> want{{set_laser, 1}, {set_laser, 0}, {stop_stream, -1}};
  EXPECT_EQ(std::vector(sent.begin(), sent.begin() + 3), want);
}

// The motion controller's Modbus TCP link against the same peers. Each request waits the URI's response
// timeout (200 ms here) for the first byte and 50 ms for each next one, and a read is tried three times:
// connecting (the identity read) ends within 3 x 250 ms plus reconnects, whatever the peer does.
constexpr auto modbus_bound = 2s;

drivers::ModbusEndpoint hostile_controller(const HostilePeer& peer) {
  return drivers::parse_modbus_uri(
      fmt::format("modbus-tcp://127.0.0.1:{}?unit=1&timeout_ms=200", peer.port()));
}

TEST(MotionLinkBounds, ASilentControllerTimesOut) {
  HostilePeer peer([](int fd, const std::atomic<bool>& stop) {
    std::array<std::uint8_t, 512> sink{};
    while (!stop) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 20) > 0 && ::recv(fd, sink.data(), sink.size(), 0) <= 0) return;
    }
  });
  const auto [error, took] =
      timed_error([&] { drivers::MotionController c(hostile_controller(peer), drivers::MotionOptions{}); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_NE(std::string(error.what()).find("the identity and machine constants"), std::string::npos)
      << error.what();
  EXPECT_LT(took, modbus_bound);
}

TEST(MotionLinkBounds, AFloodingControllerCannotStretchARequest) {
  HostilePeer peer(flood);
  const auto [error, took] =
      timed_error([&] { drivers::MotionController c(hostile_controller(peer), drivers::MotionOptions{}); });
  EXPECT_NE(std::string(error.what()).find("motion controller at modbus-tcp://127.0.0.1:"), std::string::npos)
      << error.what();
  EXPECT_LT(took, modbus_bound) << error.what();
}

TEST(MotionLinkBounds, ATricklingReplyEndsAtTheByteTimeout) {
  // The reply's first bytes (its transaction id echoed, as a real one begins) one every 80 ms, slower than
  // the 50 ms allowed between bytes: each attempt ends at the byte timeout instead of waiting the reply out.
  HostilePeer peer([](int fd, const std::atomic<bool>& stop) {
    std::array<std::uint8_t, 260> request{};
    while (!stop) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      if (::recv(fd, request.data(), request.size(), 0) <= 0) return;
      const std::array<std::uint8_t, 9> start{request[0], request[1], 0, 0, 0, 35, 1, 3, 32};
      for (const std::uint8_t byte : start) {
        if (stop) return;
        ::send(fd, &byte, 1, MSG_NOSIGNAL);
        std::this_thread::sleep_for(80ms);
      }
    }
  });
  const auto [error, took] =
      timed_error([&] { drivers::MotionController c(hostile_controller(peer), drivers::MotionOptions{}); });
  EXPECT_EQ(error.fault(), DeviceFault::timeout) << error.what();
  EXPECT_LT(took, modbus_bound) << "a trickled reply held the request past its bound";
}

TEST(LinkNames, TheMotionControllerIsReachedByHostName) {
  // libmodbus takes a dotted address only; the URI's host name is resolved by the driver.
  MotionRig rig(Wire::tcp);
  std::string uri = rig.server->uri();
  const auto at = uri.find("127.0.0.1");
  ASSERT_NE(at, std::string::npos) << uri;
  uri.replace(at, 9, "localhost");
  drivers::MotionController by_name(drivers::parse_modbus_uri(uri), drivers::MotionOptions{});
  EXPECT_EQ(by_name.identity().vendor_id, rig.client->identity().vendor_id);
}

TEST(LinkNames, AHeadNameThatDoesNotResolveIsNamed) {
  const auto [error, took] =
      timed_error([] { drivers::SensorHead::open("tcp://no-such-head.invalid:7600", tight()); });
  EXPECT_EQ(error.fault(), DeviceFault::unreachable);
  EXPECT_NE(std::string(error.what()).find("cannot resolve host 'no-such-head.invalid'"), std::string::npos)
      << error.what();
}

TEST(LinkNames, ALookupWhoseNameServerNeverAnswersIsBounded) {
  // In a private mount namespace the child points the resolver at a loopback UDP port that swallows every
  // query: glibc would wait its own 5 s per try (and try twice) with no way to stop it.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (::unshare(CLONE_NEWNS) != 0) ::_exit(77);
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) ::_exit(77);
    const int dns = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(53);
    ::inet_pton(AF_INET, "127.83.77.1", &a.sin_addr);
    if (::bind(dns, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ::_exit(77);
    const std::string conf = fmt::format("/tmp/scanmesh-resolv-{}.conf", ::getpid());
    std::ofstream(conf) << "nameserver 127.83.77.1\noptions timeout:5 attempts:2\n";
    if (::mount(conf.c_str(), "/etc/resolv.conf", nullptr, MS_BIND, nullptr) != 0) ::_exit(77);
    drivers::SensorHeadOptions o;
    o.control_timeout = 400ms;
    const auto start = Clock::now();
    int code = 1;
    try {
      drivers::SensorHead::open("tcp://scanner-head.example:7600", o);
    } catch (const DeviceError& e) {
      const bool named = std::string(e.what()).find("cannot resolve host 'scanner-head.example' within") !=
                         std::string::npos;
      code = !named ? 2 : (Clock::now() - start < 2s ? 0 : 3);
    }
    ::unlink(conf.c_str());
    ::_exit(code);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "no private mount namespace here (needs CAP_SYS_ADMIN)";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: no error, 2: the error does not name the lookup, 3: not bounded";
}

}  // namespace
}  // namespace scanmesh::test

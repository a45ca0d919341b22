// The sensor head over TCP: frames and control replies share the socket; requests are small framed
// messages. Every wait is a poll() bounded by the caller's deadline.
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <deque>

#include "head_transports.hpp"
#include "resolve.hpp"

namespace scanmesh::drivers {

namespace {

/// Bound on frames queued while waiting for a control reply; older ones are dropped (and then reported
/// as dropped by their counters).
constexpr std::size_t max_queued_events = 64;
/// Bytes asked of the socket per receive, straight into the parser's buffer.
constexpr std::size_t receive_chunk = 256 * 1024;

class HeadTcpTransport final : public HeadTransport {
 public:
  HeadTcpTransport(const HeadEndpoint& e, HeadDeadline deadline)
      : endpoint_(e), uri_(fmt::format("tcp://{}:{}", e.host, e.port)) {
    connect(deadline);
  }
  ~HeadTcpTransport() override { close(); }
  HeadTcpTransport(const HeadTcpTransport&) = delete;
  HeadTcpTransport& operator=(const HeadTcpTransport&) = delete;

  std::vector<std::uint8_t> control(head::Request code, std::span<const std::uint8_t> data,
                                    HeadDeadline deadline) override {
    const auto* info = head::find_request(static_cast<std::uint8_t>(code));
    const std::string_view name = info ? info->name : "?";
    head::ControlMessage m;
    m.magic = head::request_magic;
    m.code = static_cast<std::uint8_t>(code);
    m.sequence = ++sequence_;
    m.payload.assign(data.begin(), data.end());
    send_all(head::encode_message(m), deadline, name);
    for (;;) {
      while (auto e = parser_.next()) {
        if (e->kind != HeadStreamEvent::Kind::reply) {
          queue(std::move(*e));
          continue;
        }
        refuse_if_in_use(e->reply);
        if (e->reply.sequence != m.sequence || e->reply.code != m.code) continue;  // a stale reply
        if (e->reply.status != head::Status::ok) {
          throw DeviceError(DeviceFault::refused, fmt::format("sensor head at {} refused {}: {}", uri_, name,
                                                              head::to_string(e->reply.status)));
        }
        return std::move(e->reply.payload);
      }
      // The deadline is checked on every pass, not only when the socket is empty: a head that floods
      // bytes (frames, garbage) or trickles its reply a byte at a time must not stretch the bound.
      if (HeadClock::now() >= deadline || !receive(deadline)) {
        throw DeviceError(DeviceFault::timeout,
                          fmt::format("sensor head at {} did not answer {} within the timeout (head busy or "
                                      "hung; power-cycle it)",
                                      uri_, name));
      }
    }
  }

  std::optional<HeadStreamEvent> next_event(HeadDeadline deadline) override {
    for (;;) {
      if (!events_.empty()) {
        HeadStreamEvent e = std::move(events_.front());
        events_.pop_front();
        return e;
      }
      while (auto e = parser_.next()) {
        if (e->kind != HeadStreamEvent::Kind::reply) return e;
        refuse_if_in_use(e->reply);
      }
      if (HeadClock::now() >= deadline || !receive(deadline)) return std::nullopt;
    }
  }

  void discard_stream() override {
    events_.clear();
    // Bytes after the last reply are frames sent after STOP_STREAM was handled: there are none, so whatever
    // the parser still holds is a partial frame from before it.
    parser_.reset();
  }

  void reopen(HeadDeadline deadline) override {
    close();
    connect(deadline);
  }

  void close() noexcept override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    events_.clear();
    parser_.reset();
  }

  const std::string& uri() const noexcept override { return uri_; }

 private:
  [[noreturn]] void lost(std::string_view what) {
    close();
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("sensor head at {}: {} (check the network cable and the head's power, then "
                                  "reconnect)",
                                  uri_, what));
  }

  /// The head's answer to a second host: it names the holder and hangs up.
  void refuse_if_in_use(const head::ControlMessage& reply) {
    if (reply.status != head::Status::in_use || reply.sequence != head::head_in_use_sequence) return;
    std::string holder;
    for (const std::uint8_t c : reply.payload) holder += (c >= 0x20 && c < 0x7F) ? static_cast<char>(c) : '?';
    close();
    throw DeviceError(
        DeviceFault::in_use,
        fmt::format("sensor head at {} is in use by the host at {} (another scanmesh session or "
                    "program): end that session first, or stop the machine with `scanmesh "
                    "device stop`",
                    uri_, holder.empty() ? std::string("an unknown address") : holder));
  }

  void connect(HeadDeadline deadline) {
    const sockaddr_in address =
        resolve_ipv4(endpoint_.host, endpoint_.port, std::chrono::milliseconds(head_ms_left(deadline)),
                     fmt::format("sensor head at {}", uri_));
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) lost(fmt::format("socket() failed: {}", std::strerror(errno)));
    const int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
      if (errno != EINPROGRESS) lost(fmt::format("connect failed: {}", std::strerror(errno)));
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, head_ms_left(deadline)) <= 0) lost("connect timed out");
      int error = 0;
      socklen_t len = sizeof error;
      ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &error, &len);
      if (error != 0) lost(fmt::format("connect failed: {}", std::strerror(error)));
    }
  }

  void send_all(const std::vector<std::uint8_t>& bytes, HeadDeadline deadline, std::string_view name) {
    if (fd_ < 0) lost("not connected");
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n > 0) {
        sent += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        lost(fmt::format("sending {} failed: {}", name, std::strerror(errno)));
      }
      pollfd p{fd_, POLLOUT, 0};
      if (HeadClock::now() >= deadline || ::poll(&p, 1, head_ms_left(deadline)) == 0) {
        // Half a request on the wire would make the head read the next one as its tail: the stream is
        // torn, so the link is closed and must be reopened.
        if (sent > 0) lost(fmt::format("sending {} stopped half way (the head stopped reading)", name));
        throw DeviceError(DeviceFault::timeout,
                          fmt::format("sensor head at {} does not accept {} (send buffer full)", uri_, name));
      }
    }
  }

  /// Reads what is available into the parser; false when the deadline passed with nothing read.
  bool receive(HeadDeadline deadline) {
    if (fd_ < 0) lost("not connected");
    for (;;) {
      const std::span<std::uint8_t> room = parser_.prepare(receive_chunk);
      const ssize_t n = ::recv(fd_, room.data(), room.size(), 0);
      if (n > 0) {
        parser_.commit(static_cast<std::size_t>(n));
        return true;
      }
      if (n == 0) lost("connection closed by the head");
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK)
        lost(fmt::format("receive failed: {}", std::strerror(errno)));
      if (HeadClock::now() >= deadline) return false;
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, head_ms_left(deadline));
      if (r == 0) return false;
      if (r < 0 && errno != EINTR) lost(fmt::format("poll failed: {}", std::strerror(errno)));
    }
  }

  void queue(HeadStreamEvent e) {
    if (events_.size() >= max_queued_events) events_.pop_front();
    events_.push_back(std::move(e));
  }

  HeadEndpoint endpoint_;
  std::string uri_;
  int fd_ = -1;
  std::uint16_t sequence_ = 0;
  HeadStreamParser parser_{true};
  std::deque<HeadStreamEvent> events_;
};

}  // namespace

std::unique_ptr<HeadTransport> open_head_tcp(const HeadEndpoint& endpoint, HeadDeadline deadline) {
  return std::make_unique<HeadTcpTransport>(endpoint, deadline);
}

}  // namespace scanmesh::drivers

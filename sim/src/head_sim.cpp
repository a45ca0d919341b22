#include "scanmesh/sim/head_sim.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace scanmesh::sim {

namespace {

/// Whether the peer of `fd` has closed its end (an end of stream or an error is all that is queued).
bool peer_closed(int fd) {
  std::uint8_t byte = 0;
  const ssize_t n = ::recv(fd, &byte, 1, MSG_PEEK | MSG_DONTWAIT);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

std::string address_text(const sockaddr_in& a) {
  std::array<char, INET_ADDRSTRLEN> ip{};
  ::inet_ntop(AF_INET, &a.sin_addr, ip.data(), ip.size());
  return fmt::format("{}:{}", ip.data(), ntohs(a.sin_port));
}

/// A host that vanished without closing (power lost, cable cut) is found within about 10 s, so it does not
/// hold the head for ever.
void keep_alive(int fd) {
  const int on = 1, idle = 5, interval = 1, probes = 5;
  ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &on, sizeof on);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof interval);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &probes, sizeof probes);
}

/// Tells a second host who holds the head and hangs up. The write side is shut first and what the host
/// sent is read off, so the close does not reset the connection under the refusal before it is read.
void refuse(int fd, const std::string& holder) {
  head::ControlMessage m;
  m.magic = head::reply_magic;
  m.code = 0;
  m.sequence = head::head_in_use_sequence;
  m.status = head::Status::in_use;
  m.payload.assign(holder.begin(), holder.end());
  const auto bytes = head::encode_message(m);
  [[maybe_unused]] const ssize_t sent = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(fd, SHUT_WR);
  std::array<std::uint8_t, 512> sink{};
  for (int round = 0; round < 20; ++round) {  // at most 100 ms: the host's request, then its close
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 5) <= 0) continue;
    if (::recv(fd, sink.data(), sink.size(), MSG_DONTWAIT) <= 0) break;
  }
  ::close(fd);
}

using Clock = std::chrono::steady_clock;

std::uint64_t splitmix(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

bool take(std::set<std::uint32_t>& set, std::uint32_t counter) { return set.erase(counter) > 0; }

}  // namespace

// --- HeadDevice ------------------------------------------------------------------------------------------

HeadDevice::HeadDevice(HeadSimConfig config) : config_(std::move(config)) {
  if (!config_.frames) config_.frames = std::make_shared<SyntheticFrameSource>(config_.seed);
  status_.exposure_us = 1000;
  // At most 4096 x 4096 (docs/hardware.md), so that a colour frame stays within what a client accepts.
  if (config_.width == 0 || config_.height == 0 || config_.width > 4096 || config_.height > 4096) {
    throw std::invalid_argument("head simulator: frame size out of range");
  }
}

bool HeadDevice::permitted() const { return !config_.laser_permitted || config_.laser_permitted(); }

std::vector<std::uint8_t> HeadDevice::render(std::uint64_t seed, std::uint32_t counter, std::uint16_t width,
                                             std::uint16_t height, bool laser_on) {
  return SyntheticFrameSource::render(seed, counter, width, height, laser_on);
}

std::vector<std::uint8_t> SyntheticFrameSource::colour_of(const std::vector<std::uint8_t>& grey) {
  std::vector<std::uint8_t> rgb(grey.size() * 3);
  for (std::size_t i = 0; i < grey.size(); ++i) {
    rgb[3 * i] = grey[i];
    rgb[3 * i + 1] = static_cast<std::uint8_t>(255 - grey[i]);
    rgb[3 * i + 2] = static_cast<std::uint8_t>(grey[i] / 2);
  }
  return rgb;
}

std::vector<std::uint8_t> SyntheticFrameSource::render(std::uint64_t seed, std::uint32_t counter,
                                                       std::uint16_t width, std::uint16_t height,
                                                       bool laser_on) {
  std::vector<std::uint8_t> image(std::size_t(width) * height);
  std::uint64_t state = seed ^ (std::uint64_t(counter) << 32);
  for (std::size_t i = 0; i < image.size(); i += 8) {
    std::uint64_t bits = splitmix(state);
    for (std::size_t k = i; k < std::min(i + 8, image.size()); ++k, bits >>= 8) {
      image[k] = static_cast<std::uint8_t>(8 + (bits & 31));  // ambient light and sensor noise
    }
  }
  if (laser_on) {
    for (std::uint16_t row = 0; row < height; ++row) {
      const double centre =
          width / 2.0 + width / 5.0 * std::sin(2 * std::numbers::pi * row / height + 0.05 * counter);
      const int first = std::max(0, static_cast<int>(centre) - 4);
      const int last = std::min(width - 1, static_cast<int>(centre) + 4);
      for (int col = first; col <= last; ++col) {
        const double d = col - centre;
        const double v = image[std::size_t(row) * width + col] + 215.0 * std::exp(-d * d / 2.88);
        image[std::size_t(row) * width + col] = static_cast<std::uint8_t>(std::min(255.0, v));
      }
    }
  }
  return image;
}

head::Status HeadDevice::control(std::uint8_t code, std::span<const std::uint8_t> data,
                                 std::vector<std::uint8_t>& reply) {
  std::lock_guard lock(mutex_);
  reply.clear();
  const head::RequestInfo* info = head::find_request(code);
  head::Status result = head::Status::ok;
  if (!info) {
    result = head::Status::unknown_request;
  } else if (info->direction == head::Direction::out && data.size() != info->length) {
    result = head::Status::bad_length;
  } else {
    switch (info->code) {
      case head::Request::get_identity: {
        head::Identity id;
        id.firmware_major = 1;
        id.firmware_minor = 2;
        id.sensor_width = config_.width;
        id.sensor_height = config_.height;
        id.max_frame_rate_dfps =
            std::uint16_t(std::lround(std::clamp(config_.max_frame_rate, 0.0, 6000.0) * 10));
        id.serial = config_.serial;
        id.model = "scanmesh SH-1 sim";
        const auto b = head::encode_identity(id);
        reply.assign(b.begin(), b.end());
        break;
      }
      case head::Request::set_exposure: {
        const std::uint32_t us = head::load_u32(data.data());
        if (us < head::exposure_min_us || us > head::exposure_max_us) {
          result = head::Status::out_of_range;
        } else {
          status_.exposure_us = us;
        }
        break;
      }
      case head::Request::set_laser:
        if (data[0] > 1) {
          result = head::Status::out_of_range;
        } else {
          laser_requested_ = data[0] == 1;
        }
        break;
      case head::Request::set_trigger_mode:
        if (data[0] > static_cast<std::uint8_t>(head::TriggerMode::external_strobed)) {
          result = head::Status::out_of_range;
        } else {
          mode_ = static_cast<head::TriggerMode>(data[0]);
          pending_triggers_.clear();
        }
        break;
      case head::Request::set_gain: {
        const std::uint16_t gain = head::load_u16(data.data());
        if (gain > head::gain_max_db10) {
          result = head::Status::out_of_range;
        } else {
          status_.gain_db10 = gain;
        }
        break;
      }
      case head::Request::set_pixel_format:
        if (head::bytes_per_pixel(data[0]) == 0 || (data[0] == head::pixel_format_rgb8 && !config_.colour)) {
          result = head::Status::out_of_range;
        } else {
          status_.pixel_format = data[0];
        }
        break;
      case head::Request::start_stream:
        streaming_ = true;
        stream_start_trigger_ = status_.triggers_seen;
        next_due_ = Clock::now();
        break;
      case head::Request::stop_stream:
        stop_locked();
        break;
      case head::Request::get_status: {
        head::DeviceStatus s = status_;
        s.flags = (streaming_ ? head::DeviceStatus::streaming : 0u) |
                  (laser_requested_ ? head::DeviceStatus::laser_requested : 0u) |
                  (permitted() ? head::DeviceStatus::laser_permitted : 0u) |
                  (laser_requested_ && permitted() ? head::DeviceStatus::laser_emitting : 0u) |
                  (mode_ != head::TriggerMode::free_run ? head::DeviceStatus::external_trigger : 0u);
        s.trigger_mode = mode_;
        const auto b = head::encode_status(s);
        reply.assign(b.begin(), b.end());
        break;
      }
    }
  }
  status_.last_error = result;
  return result;
}

void HeadDevice::stop_locked() {
  streaming_ = false;
  ready_.clear();
  sent_ = 0;
  late_.reset();
  slow_.reset();
  hold_until_.reset();
  pending_triggers_.clear();
}

void HeadDevice::trigger(TriggerPulse pulse) {
  std::lock_guard lock(mutex_);
  ++status_.triggers_seen;
  if (streaming_ && mode_ != head::TriggerMode::free_run) {
    // The sensor still reads out the last exposure: the pulse is seen and missed, as a real camera misses
    // it (the next frame's trigger counter skips it).
    if ((config_.max_frame_rate > 0 && pulse.machine_ms >= 0 && last_exposure_ms_ >= 0 &&
         pulse.machine_ms - last_exposure_ms_ < 1000.0 / config_.max_frame_rate) ||
        take(config_.faults.missed_pulses, status_.triggers_seen - stream_start_trigger_)) {
      ++status_.frames_dropped;
      return;
    }
    if (pulse.machine_ms >= 0) last_exposure_ms_ = pulse.machine_ms;
    constexpr std::size_t kMaxPendingTriggers = 4096;
    if (pending_triggers_.size() >= kMaxPendingTriggers) {
      pending_triggers_.pop_front();
      ++status_.frames_dropped;
    }
    pending_triggers_.push_back({status_.triggers_seen, pulse});
  }
}

std::vector<std::uint8_t> HeadDevice::make_frame(std::uint32_t counter) {
  head::FrameHeader h;
  h.frame_counter = counter;
  // Latched at exposure: the pulse that made this frame and its encoder counts (external modes), the count
  // so far and the axes' position now (free run).
  const bool triggered = mode_ != head::TriggerMode::free_run;
  const TriggerPulse at = triggered          ? exposure_trigger_.pulse
                          : config_.axes_now ? config_.axes_now()
                                             : TriggerPulse{};
  h.trigger_counter = triggered ? exposure_trigger_.number : status_.triggers_seen;
  // The device clock at the exposure: the pulse's machine time where the line carries it (the renderer may
  // make the frame later), else the time now.
  h.timestamp_us =
      triggered && at.machine_ms >= 0
          ? static_cast<std::uint64_t>(std::llround(at.machine_ms * 1000.0))
          : static_cast<std::uint64_t>(
                std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - created_).count());
  // Strobed: the laser emits on the odd pulses since START_STREAM only, so on and off frames alternate.
  const bool strobe_on = mode_ != head::TriggerMode::external_strobed ||
                         (exposure_trigger_.number - stream_start_trigger_) % 2 == 1;
  h.laser_on = laser_requested_ && permitted() && strobe_on;
  h.width = config_.width;
  h.height = config_.height;
  h.turntable_counts = at.turntable_counts;
  h.carriage_counts = at.carriage_counts;
  h.exposure_us = status_.exposure_us;
  h.gain_db10 = status_.gain_db10;
  h.pixel_format = status_.pixel_format;
  const bool colour = h.pixel_format == head::pixel_format_rgb8;
  const auto pixels =
      config_.frames->expose({counter, h.trigger_counter, h.laser_on, h.width, h.height, h.turntable_counts,
                              h.carriage_counts, h.exposure_us, h.gain_db10, colour});
  if (pixels.size() != std::size_t(h.width) * h.height * head::bytes_per_pixel(h.pixel_format)) {
    throw std::logic_error("head simulator: the frame source made an image of the wrong size");
  }
  if (const auto skew = config_.faults.skewed_frames.find(counter);
      skew != config_.faults.skewed_frames.end()) {
    h.turntable_counts += skew->second;
    config_.faults.skewed_frames.erase(skew);
  }
  auto bytes = head::encode_frame(h, pixels);
  if (take(config_.faults.corrupt_frames, counter))
    bytes[head::frame_header_length + pixels.size() / 2] ^= 0x5A;
  ++status_.frames_sent;
  return bytes;
}

void HeadDevice::produce_locked(std::chrono::microseconds& retry_in) {
  using std::chrono::microseconds;
  const auto now = Clock::now();
  retry_in = microseconds(10000);
  while (ready_.empty() && streaming_) {
    if (hold_until_) {
      if (now < *hold_until_) {
        retry_in = std::chrono::duration_cast<microseconds>(*hold_until_ - now) + microseconds(1);
        return;
      }
      ready_.push_back(std::move(*slow_));
      slow_.reset();
      hold_until_.reset();
      return;
    }
    if (mode_ != head::TriggerMode::free_run) {
      if (pending_triggers_.empty()) return;
      exposure_trigger_ = pending_triggers_.front();
      pending_triggers_.pop_front();
    } else {
      if (now < next_due_) {
        retry_in = std::chrono::duration_cast<microseconds>(next_due_ - now) + microseconds(1);
        return;
      }
      next_due_ = std::max(next_due_ + config_.frame_period, now - config_.frame_period);
    }
    const std::uint32_t counter = next_counter_++;
    if (config_.faults.disconnect_at_frame == counter) {
      config_.faults.disconnect_at_frame.reset();
      disconnect_pending_ = true;
      laser_requested_ = false;
      stop_locked();
      return;
    }
    if (take(config_.faults.drop_frames, counter)) {
      ++status_.frames_dropped;
      continue;
    }
    if (take(config_.faults.slow_frames, counter)) {
      slow_ = make_frame(counter);
      hold_until_ = now + config_.faults.slow_delay;
      continue;
    }
    if (take(config_.faults.late_frames, counter)) {
      late_ = make_frame(counter);
      continue;
    }
    ready_.push_back(make_frame(counter));
    if (late_) {
      ready_.push_back(std::move(*late_));
      late_.reset();
    }
  }
  retry_in = microseconds(0);
}

std::vector<std::uint8_t> HeadDevice::take_stream(std::size_t max, std::chrono::microseconds& retry_in) {
  std::lock_guard lock(mutex_);
  retry_in = std::chrono::microseconds(0);
  if (ready_.empty()) produce_locked(retry_in);
  if (ready_.empty()) return {};
  const auto& frame = ready_.front();
  const std::size_t n = std::min(max, frame.size() - sent_);
  std::vector<std::uint8_t> out(frame.begin() + static_cast<std::ptrdiff_t>(sent_),
                                frame.begin() + static_cast<std::ptrdiff_t>(sent_ + n));
  sent_ += n;
  if (sent_ == frame.size()) {
    ready_.pop_front();
    sent_ = 0;
  }
  return out;
}

bool HeadDevice::take_disconnect() {
  std::lock_guard lock(mutex_);
  return std::exchange(disconnect_pending_, false);
}

void HeadDevice::link_lost() {
  std::lock_guard lock(mutex_);
  laser_requested_ = false;
  stop_locked();
}

void HeadDevice::set_fault_plan(HeadFaultPlan plan) {
  std::lock_guard lock(mutex_);
  config_.faults = std::move(plan);
}

head::DeviceStatus HeadDevice::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

bool HeadDevice::laser_emitting() const {
  std::lock_guard lock(mutex_);
  return laser_requested_ && permitted();
}

// --- HeadTcpServer ----------------------------------------------------------------------------------------

HeadTcpServer::HeadTcpServer(HeadSimConfig config, std::uint16_t port) : device_(std::move(config)) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0)
    throw std::runtime_error(fmt::format("head simulator: socket(): {}", std::strerror(errno)));
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = htons(port);
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0 ||
      ::listen(listen_fd_, 4) != 0) {
    const std::string why = std::strerror(errno);
    ::close(listen_fd_);
    throw std::runtime_error(fmt::format("head simulator: cannot listen on 127.0.0.1:{}: {}", port, why));
  }
  socklen_t len = sizeof address;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&address), &len);
  port_ = ntohs(address.sin_port);
  if (::pipe2(wake_fds_, O_NONBLOCK | O_CLOEXEC) != 0) {
    ::close(listen_fd_);
    throw std::runtime_error(fmt::format("head simulator: pipe(): {}", std::strerror(errno)));
  }
  thread_ = std::thread([this] { run(); });
}

HeadTcpServer::~HeadTcpServer() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake();
  thread_.join();
  ::close(listen_fd_);
  ::close(wake_fds_[0]);
  ::close(wake_fds_[1]);
}

std::string HeadTcpServer::uri() const { return fmt::format("tcp://127.0.0.1:{}", port_); }

void HeadTcpServer::wake() {
  const char b = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fds_[1], &b, 1);
}

void HeadTcpServer::trigger(TriggerPulse pulse) {
  device_.trigger(pulse);
  wake();
}

int HeadTcpServer::connections() const {
  std::lock_guard lock(mutex_);
  return connections_;
}

void HeadTcpServer::run() {
  int client = -1;
  std::string holder;  // the client's address, named to a host that is refused
  std::vector<std::uint8_t> out;
  std::size_t out_pos = 0;
  std::vector<std::uint8_t> in;
  std::vector<std::uint8_t> reply;
  std::array<std::uint8_t, 4096> buffer{};
  const auto drop_client = [&] {
    if (client >= 0) ::close(client);
    client = -1;
    out.clear();
    out_pos = 0;
    in.clear();
    device_.link_lost();  // a head switches its laser off when the host goes away
  };
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) break;
    }
    std::chrono::microseconds retry{10000};
    if (client >= 0 && out_pos == out.size()) {
      out.clear();
      out_pos = 0;
      out = device_.take_stream(std::numeric_limits<std::size_t>::max(), retry);
      if (device_.take_disconnect()) {
        drop_client();
        continue;
      }
    }
    std::array<pollfd, 3> fds{};
    fds[0] = {wake_fds_[0], POLLIN, 0};
    fds[1] = {listen_fd_, POLLIN, 0};
    fds[2] = {client, static_cast<short>(POLLIN | (out_pos < out.size() ? POLLOUT : 0)), 0};
    const int timeout_ms = out_pos < out.size()
                               ? 50
                               : static_cast<int>(std::clamp<long long>((retry.count() + 999) / 1000, 0, 50));
    if (::poll(fds.data(), client >= 0 ? 3 : 2, timeout_ms) < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      while (::read(wake_fds_[0], buffer.data(), buffer.size()) > 0) {
      }
    }
    if (fds[1].revents & POLLIN) {
      sockaddr_in peer{};
      socklen_t peer_length = sizeof peer;
      const int fresh = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&peer), &peer_length,
                                  SOCK_NONBLOCK | SOCK_CLOEXEC);
      // One host at a time. A holder that closed is gone (its end of stream is already queued); a live
      // one keeps the head, and the newcomer is told who holds it instead of cutting a running scan.
      if (fresh >= 0 && client >= 0 && !peer_closed(client)) {
        refuse(fresh, holder);
      } else if (fresh >= 0) {
        drop_client();
        client = fresh;
        holder = address_text(peer);
        const int one = 1;
        ::setsockopt(client, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        keep_alive(client);
        std::lock_guard lock(mutex_);
        ++connections_;
      }
      continue;
    }
    if (client < 0) continue;
    if (fds[2].revents & (POLLIN | POLLHUP | POLLERR)) {
      const ssize_t n = ::recv(client, buffer.data(), buffer.size(), 0);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        drop_client();
        continue;
      }
      if (n > 0) in.insert(in.end(), buffer.begin(), buffer.begin() + n);
      bool bad = false;
      while (in.size() >= head::message_header_length) {
        head::ControlMessage m;
        std::uint32_t length = 0;
        if (!head::decode_message_header(in, m, length) || m.magic != head::request_magic) {
          bad = true;  // not our protocol: hang up, as the firmware does
          break;
        }
        if (in.size() < head::message_header_length + length) break;
        const std::span<const std::uint8_t> data(in.data() + head::message_header_length, length);
        head::ControlMessage r;
        r.magic = head::reply_magic;
        r.code = m.code;
        r.sequence = m.sequence;
        r.status = device_.control(m.code, data, reply);
        r.payload = reply;
        const auto bytes = head::encode_message(r);
        out.insert(out.end(), bytes.begin(), bytes.end());
        in.erase(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(head::message_header_length + length));
      }
      if (bad) {
        drop_client();
        continue;
      }
    }
    while (out_pos < out.size()) {
      const ssize_t n =
          ::send(client, out.data() + out_pos, out.size() - out_pos, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) {
        out_pos += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) break;
      drop_client();
      break;
    }
  }
  if (client >= 0) ::close(client);
}

}  // namespace scanmesh::sim

#include "scanmesh/drivers/head_client.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

#include "head_transports.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::drivers {

namespace {

[[noreturn]] void bad_uri(std::string_view uri, std::string_view problem) {
  throw ArgumentError(fmt::format("sensor head URI '{}': {}", uri, problem));
}

bool parse_hex16(std::string_view text, std::uint16_t& value) {
  if (text.size() != 4) return false;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value, 16);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

std::string_view request_name(head::Request code) {
  const auto* info = head::find_request(static_cast<std::uint8_t>(code));
  return info ? info->name : std::string_view("?");
}

}  // namespace

int head_ms_left(HeadDeadline deadline) noexcept {
  const auto left =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - HeadClock::now()).count();
  return static_cast<int>(std::clamp<long long>(left, 1, 1 << 30));
}

HeadEndpoint parse_head_uri(std::string_view uri) {
  HeadEndpoint e;
  std::string_view rest;
  if (uri.starts_with("usb://")) {
    e.kind = HeadEndpoint::Kind::usb;
    rest = uri.substr(6);
    std::string_view query;
    if (const auto q = rest.find('?'); q != std::string_view::npos) {
      query = rest.substr(q + 1);
      rest = rest.substr(0, q);
    }
    const auto colon = rest.find(':');
    if (colon == std::string_view::npos || !parse_hex16(rest.substr(0, colon), e.vendor_id) ||
        !parse_hex16(rest.substr(colon + 1), e.product_id)) {
      bad_uri(uri, "expected usb://VID:PID with 4 hex digits each, e.g. usb://1209:5CA9");
    }
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view item = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
      const auto eq = item.find('=');
      const std::string_view key = item.substr(0, eq);
      if (key == "transfers") {
        const std::string_view v = eq == std::string_view::npos ? std::string_view() : item.substr(eq + 1);
        int n = 0;
        const auto r = std::from_chars(v.data(), v.data() + v.size(), n);
        if (v.empty() || r.ec != std::errc() || r.ptr != v.data() + v.size() || n < 1 || n > 16)
          bad_uri(uri, "transfers must be a whole number from 1 to 16");
        e.transfers = n;
        continue;
      }
      if (key != "serial")
        bad_uri(uri, fmt::format("unknown query key '{}' (usb:// accepts serial and transfers)", key));
      if (!e.serial.empty()) bad_uri(uri, "serial given twice");
      if (eq == std::string_view::npos || eq + 1 == item.size()) bad_uri(uri, "empty serial");
      e.serial = std::string(item.substr(eq + 1));
      if (e.serial.size() > 16) bad_uri(uri, "serial longer than 16 characters");
    }
    return e;
  }
  if (uri.starts_with("tcp://")) {
    e.kind = HeadEndpoint::Kind::tcp;
    rest = uri.substr(6);
    if (rest.find_first_of("?/") != std::string_view::npos) {
      bad_uri(uri, "tcp:// takes HOST:PORT only, no path or query");
    }
    const auto colon = rest.rfind(':');
    if (colon == std::string_view::npos) bad_uri(uri, "missing port (tcp://HOST:PORT)");
    const std::string_view host = rest.substr(0, colon);
    const std::string_view port = rest.substr(colon + 1);
    if (host.empty()) bad_uri(uri, "missing host (tcp://HOST:PORT)");
    if (!std::all_of(host.begin(), host.end(), [](char c) {
          return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                 c == '-';
        })) {
      bad_uri(uri, "host must be a name or IPv4 address");
    }
    unsigned value = 0;
    const auto r = std::from_chars(port.data(), port.data() + port.size(), value);
    if (port.empty() || r.ec != std::errc() || r.ptr != port.data() + port.size() || value == 0 ||
        value > 65535) {
      bad_uri(uri, "port must be a number in 1..65535");
    }
    e.host = std::string(host);
    e.port = static_cast<std::uint16_t>(value);
    return e;
  }
  bad_uri(uri, "expected usb://VID:PID[?serial=S&transfers=N] or tcp://HOST:PORT");
}

std::unique_ptr<HeadTransport> open_head_transport(const HeadEndpoint& endpoint, HeadDeadline deadline) {
  return endpoint.kind == HeadEndpoint::Kind::usb ? open_head_usb(endpoint, deadline)
                                                  : open_head_tcp(endpoint, deadline);
}

// --- SensorHead ----------------------------------------------------------------------------------------

SensorHead::SensorHead(std::unique_ptr<HeadTransport> transport, SensorHeadOptions options)
    : transport_(std::move(transport)), options_(options) {}

SensorHead SensorHead::open(std::string_view uri, SensorHeadOptions options) {
  const HeadEndpoint e = parse_head_uri(uri);
  return SensorHead(open_head_transport(e, HeadClock::now() + options.control_timeout), options);
}

SensorHead::SensorHead(SensorHead&&) noexcept = default;
SensorHead& SensorHead::operator=(SensorHead&& other) noexcept {
  if (this != &other) {
    close();
    transport_ = std::move(other.transport_);
    options_ = other.options_;
    counters_ = other.counters_;
    expected_counter_ = other.expected_counter_;
    link_lost_ = other.link_lost_;
  }
  return *this;
}

SensorHead::~SensorHead() { close(); }

const std::string& SensorHead::uri() const noexcept {
  static const std::string closed = "(closed)";
  return transport_ ? transport_->uri() : closed;
}

void SensorHead::close() noexcept {
  if (!transport_) return;
  make_safe();
  transport_->close();
  transport_.reset();
}

void SensorHead::make_safe() noexcept {
  if (!transport_ || link_lost_) return;
  try {
    const std::uint8_t off = 0;
    transport_->control(head::Request::set_laser, std::span(&off, 1),
                        HeadClock::now() + options_.control_timeout);
    transport_->control(head::Request::stop_stream, {}, HeadClock::now() + options_.control_timeout);
    transport_->discard_stream();
  } catch (const DeviceError& e) {
    if (e.fault() == DeviceFault::unreachable) link_lost_ = true;
  }
  expected_counter_.reset();
}

void SensorHead::fail(DeviceFault fault, const std::string& what) {
  make_safe();
  throw DeviceError(fault, fmt::format("sensor head at {}: {}", uri(), what));
}

std::vector<std::uint8_t> SensorHead::request(head::Request code, std::span<const std::uint8_t> data) {
  if (!transport_) {
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("sensor head is closed; cannot send {}", request_name(code)));
  }
  if (link_lost_) {
    throw DeviceError(
        DeviceFault::unreachable,
        fmt::format("sensor head at {}: link lost; reconnect before {}", uri(), request_name(code)));
  }
  try {
    return transport_->control(code, data, HeadClock::now() + options_.control_timeout);
  } catch (const DeviceError& e) {
    // A request that failed may still have been carried out: a SET_LASER(1) whose reply was lost may
    // have switched the laser on. Every failure but a lost link is therefore followed by laser-off and
    // stream stop, except the failure of those two themselves when they asked for the safe state.
    const bool asked_for_safe = (code == head::Request::set_laser && !data.empty() && data[0] == 0) ||
                                code == head::Request::stop_stream;
    if (e.fault() == DeviceFault::unreachable) {
      link_lost_ = true;
    } else if (!asked_for_safe) {
      make_safe();
    }
    throw;
  }
}

head::Identity SensorHead::identity() {
  const auto reply = request(head::Request::get_identity, {});
  if (reply.size() != head::identity_length) {
    fail(DeviceFault::protocol,
         fmt::format("GET_IDENTITY returned {} bytes, expected {}", reply.size(), head::identity_length));
  }
  return head::decode_identity(
      std::span<const std::uint8_t, head::identity_length>(reply.data(), reply.size()));
}

head::DeviceStatus SensorHead::status() {
  const auto reply = request(head::Request::get_status, {});
  if (reply.size() != head::status_length) {
    fail(DeviceFault::protocol,
         fmt::format("GET_STATUS returned {} bytes, expected {}", reply.size(), head::status_length));
  }
  return head::decode_status(std::span<const std::uint8_t, head::status_length>(reply.data(), reply.size()));
}

void SensorHead::set_exposure(std::chrono::microseconds exposure) {
  if (exposure.count() < head::exposure_min_us || exposure.count() > head::exposure_max_us) {
    throw ArgumentError(fmt::format("exposure {} µs outside {}..{} µs", exposure.count(),
                                    head::exposure_min_us, head::exposure_max_us));
  }
  std::array<std::uint8_t, 4> b{};
  head::store_u32(b.data(), static_cast<std::uint32_t>(exposure.count()));
  request(head::Request::set_exposure, b);
}

void SensorHead::set_gain(double db) {
  const double max_db = head::gain_max_db10 / 10.0;
  if (!(db >= 0.0 && db <= max_db))
    throw ArgumentError(fmt::format("gain {} dB outside 0..{:g} dB", db, max_db));
  std::array<std::uint8_t, 2> b{};
  head::store_u16(b.data(), static_cast<std::uint16_t>(std::lround(db * 10.0)));
  request(head::Request::set_gain, b);
}

bool SensorHead::set_pixel_format(std::uint8_t format) {
  if (head::bytes_per_pixel(format) == 0)
    throw ArgumentError(
        fmt::format("pixel format {} is not one of the head protocol's (1 grey, 2 RGB)", format));
  try {
    request(head::Request::set_pixel_format, std::span(&format, 1));
  } catch (const DeviceError& e) {
    if (e.fault() != DeviceFault::refused) throw;
    // The refusal's reason (out of range, unknown request) is in GET_STATUS; either way the head cannot.
    return false;
  }
  return true;
}

void SensorHead::set_laser(bool on) {
  const std::uint8_t v = on ? 1 : 0;
  request(head::Request::set_laser, std::span(&v, 1));
}

void SensorHead::set_trigger_mode(head::TriggerMode mode) {
  const auto v = static_cast<std::uint8_t>(mode);
  request(head::Request::set_trigger_mode, std::span(&v, 1));
}

void SensorHead::start_streaming() {
  request(head::Request::start_stream, {});
  expected_counter_.reset();
}

void SensorHead::stop_streaming() {
  request(head::Request::stop_stream, {});
  transport_->discard_stream();
  expected_counter_.reset();
}

HeadFrame SensorHead::next_frame() {
  if (!transport_ || link_lost_) {
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("sensor head at {}: link lost; reconnect", uri()));
  }
  const auto wait = [&]() -> std::optional<HeadStreamEvent> {
    try {
      return transport_->next_event(HeadClock::now() + options_.frame_timeout);
    } catch (const DeviceError& e) {
      if (e.fault() == DeviceFault::unreachable) link_lost_ = true;
      make_safe();
      throw;
    }
  };
  auto event = wait();
  if (!event) {
    fail(DeviceFault::timeout,
         fmt::format("no frame within {} ms{}; laser switched off and streaming stopped (check the trigger "
                     "wiring from the motion controller and the exposure)",
                     options_.frame_timeout.count(),
                     expected_counter_ ? fmt::format(" (waiting for frame {})", *expected_counter_) : ""));
  }
  if (event->kind == HeadStreamEvent::Kind::corrupt) {
    ++counters_.corrupt;
    fail(DeviceFault::corrupt,
         fmt::format("{}; laser switched off and streaming stopped (check the cable, then "
                     "restart streaming)",
                     event->problem));
  }
  if (event->kind != HeadStreamEvent::Kind::frame) {
    fail(DeviceFault::protocol, "unexpected control reply on the frame stream");
  }
  const std::uint32_t got = event->header.frame_counter;
  if (expected_counter_ && got != *expected_counter_) {
    const std::uint32_t expected = *expected_counter_;
    if (got < expected) {
      ++counters_.out_of_order;
      fail(DeviceFault::protocol,
           fmt::format(
               "frame {} arrived after frame {} (out of order); laser switched off and streaming stopped",
               got, expected - 1));
    }
    // A gap: either frames were dropped or they come late. The next frame tells which.
    auto late = wait();
    if (late && late->kind == HeadStreamEvent::Kind::frame && late->header.frame_counter >= expected &&
        late->header.frame_counter < got) {
      ++counters_.out_of_order;
      fail(DeviceFault::protocol,
           fmt::format(
               "frame {} arrived after frame {} (out of order); laser switched off and streaming stopped",
               late->header.frame_counter, got));
    }
    counters_.dropped += got - expected;
    fail(DeviceFault::protocol,
         fmt::format(
             "{} frame(s) dropped (frame {} followed frame {}); laser switched off and streaming stopped "
             "(lower the frame rate or check the link)",
             got - expected, got, expected - 1));
  }
  expected_counter_ = got + 1;
  ++counters_.frames;
  return HeadFrame{event->header, std::move(event->payload)};
}

void SensorHead::reconnect() {
  if (!transport_) {
    throw DeviceError(DeviceFault::unreachable,
                      "sensor head is closed; open it again instead of reconnecting");
  }
  make_safe();
  transport_->reopen(HeadClock::now() + options_.control_timeout);
  link_lost_ = false;
  expected_counter_.reset();
}

}  // namespace scanmesh::drivers

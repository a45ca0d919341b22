#pragma once
// The sensor-head client: one API (SensorHead) over USB (libusb) or TCP, the transport behind a small
// interface so the head protocol never knows whether frames arrive over USB bulk or a socket.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/drivers/head_stream.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/protocol/head_protocol.hpp"

namespace scanmesh::drivers {

using HeadClock = std::chrono::steady_clock;
using HeadDeadline = HeadClock::time_point;

/// Where a sensor head is reached: `usb://VID:PID[?serial=S]` (4 hex digits each) or `tcp://HOST:PORT`.
struct HeadEndpoint {
  enum class Kind { usb, tcp };
  Kind kind = Kind::tcp;
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;  ///< usb: empty = any
  /// usb: bulk IN transfers kept queued while frames stream (1 .. 16); more hide the host's latency
  /// between transfers.
  int transfers = 4;
  std::string host;  ///< tcp
  std::uint16_t port = 0;
};
/// Parses a head URI; throws ArgumentError naming the URI and what is wrong with it.
HeadEndpoint parse_head_uri(std::string_view uri);

/// Byte transport to a head. Throws DeviceError (unreachable when the link is gone, timeout, refused).
class HeadTransport {
 public:
  virtual ~HeadTransport() = default;
  /// Sends request `code` with `data` (OUT requests); returns the reply data (IN requests). Refusals
  /// throw DeviceFault::refused with the head's status.
  virtual std::vector<std::uint8_t> control(head::Request code, std::span<const std::uint8_t> data,
                                            HeadDeadline deadline) = 0;
  /// The next frame or corruption seen on the frame stream, or nullopt when `deadline` passes first.
  virtual std::optional<HeadStreamEvent> next_event(HeadDeadline deadline) = 0;
  /// Forgets stream bytes received so far (after STOP_STREAM was acknowledged).
  virtual void discard_stream() = 0;
  /// Closes the link (if open) and opens it again.
  virtual void reopen(HeadDeadline deadline) = 0;
  virtual void close() noexcept = 0;
  /// The endpoint as a URI, for messages.
  virtual const std::string& uri() const noexcept = 0;
};

/// Opens the transport named by `endpoint` (connects / claims the interface).
std::unique_ptr<HeadTransport> open_head_transport(const HeadEndpoint& endpoint, HeadDeadline deadline);

struct SensorHeadOptions {
  std::chrono::milliseconds control_timeout{500};  ///< per control request, and to connect
  std::chrono::milliseconds frame_timeout{1000};   ///< longest wait for the next frame
};

struct HeadFrame {
  head::FrameHeader header;
  /// Row-major, header.pixel_format's: width x height bytes of 8-bit grey, or three per pixel (R, G, B).
  std::vector<std::uint8_t> pixels;
};

/// What the client saw on the stream since it was opened.
struct HeadStreamCounters {
  std::uint64_t frames = 0;        ///< valid frames delivered
  std::uint64_t dropped = 0;       ///< frame counters never seen
  std::uint64_t out_of_order = 0;  ///< frames older than one already seen
  std::uint64_t corrupt = 0;       ///< frames or bytes rejected by the header or CRC check
};

/// A sensor head. Every wait is bounded by the options; every fault switches the laser off where the link
/// still works (and the head itself switches it off when the host link is lost), then throws DeviceError.
class SensorHead {
 public:
  /// Takes ownership of an open transport.
  explicit SensorHead(std::unique_ptr<HeadTransport> transport, SensorHeadOptions options = {});
  /// Opens the head named by `uri` (see parse_head_uri).
  static SensorHead open(std::string_view uri, SensorHeadOptions options = {});
  SensorHead(SensorHead&&) noexcept;
  SensorHead& operator=(SensorHead&&) noexcept;
  ~SensorHead();  ///< laser off and streaming stopped, best effort

  head::Identity identity();
  head::DeviceStatus status();
  void set_exposure(std::chrono::microseconds exposure);
  /// Analogue gain, 0 .. 24 dB in steps of 0.1 dB; ArgumentError outside.
  void set_gain(double db);
  /// The pixel format of the frames that follow (head::pixel_format_grey8 or _rgb8). False when the head
  /// has no such format (a monochrome sensor refuses RGB, an older head the request): it then keeps
  /// sending what it sent. Other failures throw DeviceError as every request does.
  bool set_pixel_format(std::uint8_t format);
  void set_laser(bool on);
  void set_trigger_mode(head::TriggerMode mode);
  void start_streaming();
  void stop_streaming();
  /// The next frame in counter order. Throws DeviceError: timeout (none within frame_timeout), corrupt
  /// (CRC or header), protocol (frames dropped or out of order), unreachable (link lost).
  HeadFrame next_frame();

  /// Closes the link and opens it again (after a disconnect); the head starts with laser off, idle.
  void reconnect();
  /// Laser off, streaming stopped, link closed.
  void close() noexcept;

  const HeadStreamCounters& counters() const noexcept { return counters_; }
  const std::string& uri() const noexcept;

 private:
  std::vector<std::uint8_t> request(head::Request code, std::span<const std::uint8_t> data);
  /// Laser off and streaming stopped, ignoring failures: the fault being reported matters more.
  void make_safe() noexcept;
  [[noreturn]] void fail(DeviceFault fault, const std::string& what);

  std::unique_ptr<HeadTransport> transport_;
  SensorHeadOptions options_;
  HeadStreamCounters counters_;
  std::optional<std::uint32_t> expected_counter_;  ///< next frame counter, once streaming has started
  bool link_lost_ = false;
};

}  // namespace scanmesh::drivers

#pragma once
// The simulated sensor head: the device itself (settings, laser, trigger counting, synthetic frames,
// fault plan) and its TCP server of the framed protocol (docs/protocol.md, "Sensor head (USB and TCP)").
// The USB side is head_usb_sim.hpp. Only the protocol definitions are shared with the driver.
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "scanmesh/protocol/head_protocol.hpp"
#include "scanmesh/sim/frame_source.hpp"

namespace scanmesh::sim {

/// Faults the head injects, by frame counter (so a run is repeatable). Each fires once.
struct HeadFaultPlan {
  std::set<std::uint32_t> drop_frames;     ///< counted but never sent (the device's frames_dropped rises)
  std::set<std::uint32_t> corrupt_frames;  ///< sent with one payload byte flipped after the CRC was computed
  std::set<std::uint32_t> late_frames;     ///< held back and sent after the next frame (out of order)
  std::set<std::uint32_t> slow_frames;     ///< sent only after slow_delay of wall-clock time
  /// Trigger pulses the sensor misses, numbered from 1 at each START_STREAM (as an exposure overrun misses
  /// one): no frame, and the next frame's trigger counter skips it.
  std::set<std::uint32_t> missed_pulses;
  /// Frames whose turntable reading arrives off by these counts (a glitch on the sync line that carries
  /// the latched position): the frame is rendered where the axis really was.
  std::map<std::uint32_t, std::int32_t> skewed_frames;
  std::chrono::milliseconds slow_delay{2000};
  /// The link goes down instead of sending this frame: TCP closes the connection, USB fails every URB with
  /// ENODEV until replugged. The head switches its laser off either way.
  std::optional<std::uint32_t> disconnect_at_frame;
};

/// One position-compare pulse on the trigger line from the motion controller, with the encoder counts the
/// controller latched at the exact crossing (the sync line carries them with the pulse).
struct TriggerPulse {
  std::int32_t turntable_counts = 0;
  std::int32_t carriage_counts = 0;
  /// The crossing's machine time, when the line carries it (negative: not known). The head's frame-rate
  /// limit and its frames' timestamps go by it.
  double machine_ms = -1;
};

struct HeadSimConfig {
  std::uint64_t seed = 1;  ///< seeds the default frame source
  /// What the camera sees; shared, since configurations are copied. Default: SyntheticFrameSource(seed).
  std::shared_ptr<FrameSource> frames;
  std::uint16_t width = 64;
  std::uint16_t height = 48;
  std::string serial = "SMH-SIM-0001";
  /// Free-run frame period; zero sends frames as fast as the link takes them.
  std::chrono::microseconds frame_period{0};
  /// The fastest triggered frame rate in frames per second of machine time (the sensor's readout): a pulse
  /// sooner than 1 / rate after the last exposure is missed (counted, no frame). Zero: no limit. Reported
  /// in the identity.
  double max_frame_rate = 0;
  /// Whether the sensor is a colour one: it then sends 8-bit RGB frames on SET_PIXEL_FORMAT 2; a
  /// monochrome head refuses that request as out of range.
  bool colour = true;
  /// Whether the laser may emit (the motion controller's interlock); frames report laser off when not.
  /// Called from the simulator's threads; default: always.
  std::function<bool()> laser_permitted;
  /// The axes' encoder counts now, latched with a free-running exposure (the sync line's live position).
  /// Called from the simulator's threads; default: zeros.
  std::function<TriggerPulse()> axes_now;
  HeadFaultPlan faults;
};

/// The head's state machine, shared by its TCP server and its USB (umockdev) handler. Thread-safe.
class HeadDevice {
 public:
  explicit HeadDevice(HeadSimConfig config);

  /// Handles control request `code` with `data`; fills `reply` for IN requests.
  head::Status control(std::uint8_t code, std::span<const std::uint8_t> data,
                       std::vector<std::uint8_t>& reply);
  /// One trigger pulse from the motion controller; in the external modes it exposes one frame, which
  /// carries the pulse's encoder counts.
  void trigger(TriggerPulse pulse = {});
  /// Up to `max` bytes of the frame stream, never past the end of the current frame (a bulk transfer ends
  /// with a short packet there). Empty when nothing is due; `retry_in` then says when to ask again.
  std::vector<std::uint8_t> take_stream(std::size_t max, std::chrono::microseconds& retry_in);
  /// True once, when the disconnect fault fires.
  bool take_disconnect();
  /// The host link is gone: laser off, streaming stopped, pending bytes dropped.
  void link_lost();

  void set_fault_plan(HeadFaultPlan plan);
  head::DeviceStatus status() const;
  bool laser_emitting() const;
  const HeadSimConfig& config() const noexcept { return config_; }

  /// The synthetic image of frame `counter` (SyntheticFrameSource::render): noise from the seed, plus a
  /// vertical stripe when the laser is on. width x height bytes, row-major.
  static std::vector<std::uint8_t> render(std::uint64_t seed, std::uint32_t counter, std::uint16_t width,
                                          std::uint16_t height, bool laser_on);

 private:
  bool permitted() const;
  std::vector<std::uint8_t> make_frame(std::uint32_t counter);
  void produce_locked(std::chrono::microseconds& retry_in);
  void stop_locked();

  HeadSimConfig config_;
  mutable std::mutex mutex_;
  head::DeviceStatus status_;
  bool laser_requested_ = false;
  head::TriggerMode mode_ = head::TriggerMode::free_run;
  bool streaming_ = false;
  std::uint32_t next_counter_ = 0;
  // Pulses waiting for their exposure (external modes), oldest first, with their trigger numbers; at most
  // kMaxPendingTriggers, beyond which the oldest is dropped as a real head's buffer overruns.
  struct PendingTrigger {
    std::uint32_t number = 0;
    TriggerPulse pulse;
  };
  std::deque<PendingTrigger> pending_triggers_;
  double last_exposure_ms_ = -1;                   // machine time of the last pulse exposed (max_frame_rate)
  PendingTrigger exposure_trigger_;                // the pulse of the frame being made
  std::uint32_t stream_start_trigger_ = 0;         // triggers seen at START_STREAM (the strobe's phase)
  std::deque<std::vector<std::uint8_t>> ready_;    ///< encoded frames to send, front first
  std::size_t sent_ = 0;                           ///< bytes of ready_.front() already taken
  std::optional<std::vector<std::uint8_t>> late_;  ///< a late frame, sent after the next one
  std::optional<std::vector<std::uint8_t>> slow_;  ///< a slow frame, sent at hold_until_
  std::optional<std::chrono::steady_clock::time_point> hold_until_;
  std::chrono::steady_clock::time_point next_due_{};
  std::chrono::steady_clock::time_point created_ = std::chrono::steady_clock::now();
  bool disconnect_pending_ = false;
};

/// The head as a TCP server on 127.0.0.1, one client at a time, on its own thread.
class HeadTcpServer {
 public:
  /// Binds 127.0.0.1:`port` (0 picks a free port, see port()) and starts serving.
  explicit HeadTcpServer(HeadSimConfig config, std::uint16_t port = 0);
  ~HeadTcpServer();  ///< stops the thread, closes the sockets
  HeadTcpServer(const HeadTcpServer&) = delete;
  HeadTcpServer& operator=(const HeadTcpServer&) = delete;

  std::uint16_t port() const noexcept { return port_; }
  std::string uri() const;
  HeadDevice& device() noexcept { return device_; }
  /// A trigger pulse (as HeadDevice::trigger) that also wakes the server to send the frame.
  void trigger(TriggerPulse pulse = {});
  /// Number of client connections accepted so far.
  int connections() const;

 private:
  void run();
  void wake();

  HeadDevice device_;
  int listen_fd_ = -1;
  int wake_fds_[2] = {-1, -1};
  std::uint16_t port_ = 0;
  mutable std::mutex mutex_;
  int connections_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace scanmesh::sim

#pragma once
// Splits the sensor head's byte stream (USB bulk IN, or the TCP socket) into frames and control replies,
// checking each frame's header and CRC and resynchronising on the next magic after corruption.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/protocol/head_protocol.hpp"

namespace scanmesh::drivers {

/// One thing found in the stream.
struct HeadStreamEvent {
  enum class Kind { frame, reply, corrupt };
  Kind kind = Kind::corrupt;
  head::FrameHeader header;           ///< frame (and, when decodable, corrupt)
  std::vector<std::uint8_t> payload;  ///< frame: width x height grey pixels, row-major
  head::ControlMessage reply;         ///< reply (TCP only)
  std::string problem;                ///< corrupt: what was wrong, one line
};

class HeadStreamParser {
 public:
  /// `accept_replies`: control replies are part of the stream (TCP); over USB they are corruption.
  /// `direct_from`: frames with at least this many payload bytes are received straight into place (see
  /// Pending); the default suits camera frames, tests lower it to reach that path with small frames.
  explicit HeadStreamParser(bool accept_replies, std::size_t direct_from = 64 * 1024)
      : accept_replies_(accept_replies), direct_from_(direct_from) {}

  void feed(std::span<const std::uint8_t> bytes);
  /// Room for `n` more bytes at the end of the buffer, for a transport to receive into directly (no copy
  /// through a buffer of its own); commit() then says how many it wrote. Valid until the next call.
  std::span<std::uint8_t> prepare(std::size_t n);
  void commit(std::size_t n) noexcept;
  /// The next complete event, or nullopt until more bytes are fed.
  std::optional<HeadStreamEvent> next();
  /// Forgets buffered bytes (after the stream was stopped).
  void reset();
  std::size_t buffered() const noexcept {
    return end_ - position_ + (pending_ ? head::frame_header_length + pending_->have : 0);
  }

 private:
  bool at_magic(std::size_t at) const noexcept;
  std::optional<HeadStreamEvent> skip_garbage();
  std::optional<HeadStreamEvent> finish_pending();

  /// A large frame whose header has arrived: its payload is received straight into the vector it is handed
  /// out in, and its CRC carried on as the pieces come (while they are still in the cache), so a camera
  /// frame is copied once, by the kernel.
  struct Pending {
    HeadStreamEvent event;
    std::size_t have = 0;  ///< payload bytes received
    std::uint32_t crc = 0;
  };

  bool accept_replies_;
  std::size_t direct_from_;
  std::vector<std::uint8_t> buffer_;  ///< storage; bytes [position_, end_) are the unparsed stream
  std::size_t position_ = 0;
  std::size_t end_ = 0;
  std::size_t skipped_ = 0;  ///< garbage bytes skipped since the last event
  std::optional<Pending> pending_;
  std::deque<HeadStreamEvent> ready_;  ///< events parsed by feed() (a pending frame completed mid-feed)
};

}  // namespace scanmesh::drivers

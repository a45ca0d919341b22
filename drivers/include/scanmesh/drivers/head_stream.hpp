#pragma once
// Splits the sensor head's byte stream (USB bulk IN, or the TCP socket) into frames and control replies,
// checking each frame's header and CRC and resynchronising on the next magic after corruption.
#include <cstddef>
#include <cstdint>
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
  explicit HeadStreamParser(bool accept_replies) : accept_replies_(accept_replies) {}

  void feed(std::span<const std::uint8_t> bytes);
  /// The next complete event, or nullopt until more bytes are fed.
  std::optional<HeadStreamEvent> next();
  /// Forgets buffered bytes (after the stream was stopped).
  void reset();
  std::size_t buffered() const noexcept { return buffer_.size() - position_; }

 private:
  bool at_magic(std::size_t at) const noexcept;
  std::optional<HeadStreamEvent> skip_garbage();

  bool accept_replies_;
  std::vector<std::uint8_t> buffer_;
  std::size_t position_ = 0;
  std::size_t skipped_ = 0;  ///< garbage bytes skipped since the last event
};

}  // namespace scanmesh::drivers

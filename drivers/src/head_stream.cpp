#include "scanmesh/drivers/head_stream.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace scanmesh::drivers {

namespace {

const char* describe(head::HeaderProblem p) {
  switch (p) {
    case head::HeaderProblem::none:
      return "no problem";
    case head::HeaderProblem::bad_magic:
      return "bad magic";
    case head::HeaderProblem::bad_version:
      return "unsupported header version";
    case head::HeaderProblem::bad_header_length:
      return "wrong header length";
    case head::HeaderProblem::bad_pixel_format:
      return "unknown pixel format";
    case head::HeaderProblem::bad_size:
      return "width x height does not match the payload length";
  }
  return "unknown problem";
}

}  // namespace

void HeadStreamParser::feed(std::span<const std::uint8_t> bytes) {
  if (position_ > 0 && position_ >= buffer_.size() / 2) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(position_));
    position_ = 0;
  }
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
}

void HeadStreamParser::reset() {
  buffer_.clear();
  position_ = 0;
  skipped_ = 0;
}

bool HeadStreamParser::at_magic(std::size_t at) const noexcept {
  if (buffer_.size() - at < 4) return false;
  const std::uint32_t m = head::load_u32(&buffer_[at]);
  return m == head::frame_magic || (accept_replies_ && m == head::reply_magic);
}

std::optional<HeadStreamEvent> HeadStreamParser::skip_garbage() {
  // Skip at least one byte, then up to the next magic; keep the last 3 bytes if none is found yet,
  // as they may start one.
  ++position_;
  ++skipped_;
  while (buffer_.size() - position_ >= 4 && !at_magic(position_)) {
    ++position_;
    ++skipped_;
  }
  if (buffer_.size() - position_ < 4) return std::nullopt;
  HeadStreamEvent e;
  e.kind = HeadStreamEvent::Kind::corrupt;
  e.problem =
      fmt::format("{} bytes without a valid header skipped (resynchronised on the next magic)", skipped_);
  skipped_ = 0;
  return e;
}

std::optional<HeadStreamEvent> HeadStreamParser::next() {
  while (buffer_.size() - position_ >= 4) {
    const std::span<const std::uint8_t> rest(buffer_.data() + position_, buffer_.size() - position_);
    const std::uint32_t magic = head::load_u32(rest.data());
    if (magic == head::frame_magic) {
      if (rest.size() < head::frame_header_length) return std::nullopt;
      HeadStreamEvent e;
      const head::HeaderProblem problem = head::decode_frame_header(rest, e.header);
      if (problem != head::HeaderProblem::none) {
        if (auto g = skip_garbage()) {
          g->problem = fmt::format("frame header rejected ({}); {}", describe(problem), g->problem);
          return g;
        }
        return std::nullopt;
      }
      const std::size_t total = head::frame_header_length + e.header.payload_length;
      if (rest.size() < total) return std::nullopt;
      const auto payload = rest.subspan(head::frame_header_length, e.header.payload_length);
      const std::uint32_t crc = head::frame_crc(rest.first(head::frame_header_length), payload);
      position_ += total;
      if (crc != e.header.crc32) {
        e.kind = HeadStreamEvent::Kind::corrupt;
        e.problem = fmt::format("frame {} failed its CRC check (header says {:08x}, data gives {:08x})",
                                e.header.frame_counter, e.header.crc32, crc);
        skipped_ = 0;
        return e;
      }
      e.kind = HeadStreamEvent::Kind::frame;
      e.payload.assign(payload.begin(), payload.end());
      skipped_ = 0;
      return e;
    }
    if (accept_replies_ && magic == head::reply_magic) {
      if (rest.size() < head::message_header_length) return std::nullopt;
      HeadStreamEvent e;
      std::uint32_t length = 0;
      if (!head::decode_message_header(rest, e.reply, length)) {
        if (auto g = skip_garbage()) {
          g->problem = fmt::format("control reply rejected (payload too long); {}", g->problem);
          return g;
        }
        return std::nullopt;
      }
      if (rest.size() < head::message_header_length + length) return std::nullopt;
      e.kind = HeadStreamEvent::Kind::reply;
      const auto payload = rest.subspan(head::message_header_length, length);
      e.reply.payload.assign(payload.begin(), payload.end());
      position_ += head::message_header_length + length;
      return e;
    }
    if (auto g = skip_garbage()) return g;
    return std::nullopt;
  }
  return std::nullopt;
}

}  // namespace scanmesh::drivers

#include "scanmesh/drivers/head_stream.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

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
      return "width x height x bytes per pixel does not match the payload length";
  }
  return "unknown problem";
}

}  // namespace

std::span<std::uint8_t> HeadStreamParser::prepare(std::size_t n) {
  // A pending frame that is complete is parsed off first, so what follows it goes to the buffer.
  if (pending_ && pending_->have == pending_->event.payload.size()) ready_.push_back(*finish_pending());
  if (pending_) {
    auto& payload = pending_->event.payload;
    const std::size_t room = std::min(n, payload.size() - pending_->have);
    return {payload.data() + pending_->have, room};
  }
  // What was parsed goes once it is at least half of what is held, so the move is paid for by the parsing.
  if (position_ > 0 && position_ >= end_ / 2) {
    std::memmove(buffer_.data(), buffer_.data() + position_, end_ - position_);
    end_ -= position_;
    position_ = 0;
  }
  if (buffer_.size() < end_ + n) buffer_.resize(std::max(end_ + n, 2 * buffer_.size()));
  return {buffer_.data() + end_, n};
}

void HeadStreamParser::commit(std::size_t n) noexcept {
  if (!pending_) {
    end_ += n;
    return;
  }
  const std::span<const std::uint8_t> arrived(pending_->event.payload.data() + pending_->have, n);
  pending_->crc = head::crc32_update(pending_->crc, arrived);
  pending_->have += n;
}

void HeadStreamParser::feed(std::span<const std::uint8_t> bytes) {
  while (!bytes.empty()) {
    const std::span<std::uint8_t> room = prepare(bytes.size());
    std::memcpy(room.data(), bytes.data(), room.size());
    commit(room.size());
    bytes = bytes.subspan(room.size());
  }
}

std::optional<HeadStreamEvent> HeadStreamParser::finish_pending() {
  if (!pending_ || pending_->have < pending_->event.payload.size()) return std::nullopt;
  HeadStreamEvent e = std::move(pending_->event);
  const std::uint32_t crc = pending_->crc;
  pending_.reset();
  skipped_ = 0;
  if (crc != e.header.crc32) {
    e.kind = HeadStreamEvent::Kind::corrupt;
    e.problem = fmt::format("frame {} failed its CRC check (header says {:08x}, data gives {:08x})",
                            e.header.frame_counter, e.header.crc32, crc);
    e.payload.clear();
    return e;
  }
  e.kind = HeadStreamEvent::Kind::frame;
  return e;
}

void HeadStreamParser::reset() {
  pending_.reset();
  ready_.clear();
  buffer_.clear();
  position_ = 0;
  end_ = 0;
  skipped_ = 0;
}

bool HeadStreamParser::at_magic(std::size_t at) const noexcept {
  if (end_ - at < 4) return false;
  const std::uint32_t m = head::load_u32(&buffer_[at]);
  return m == head::frame_magic || (accept_replies_ && m == head::reply_magic);
}

std::optional<HeadStreamEvent> HeadStreamParser::skip_garbage() {
  // Skip at least one byte, then up to the next magic; keep the last 3 bytes if none is found yet,
  // as they may start one.
  ++position_;
  ++skipped_;
  while (end_ - position_ >= 4 && !at_magic(position_)) {
    ++position_;
    ++skipped_;
  }
  if (end_ - position_ < 4) return std::nullopt;
  HeadStreamEvent e;
  e.kind = HeadStreamEvent::Kind::corrupt;
  e.problem =
      fmt::format("{} bytes without a valid header skipped (resynchronised on the next magic)", skipped_);
  skipped_ = 0;
  return e;
}

std::optional<HeadStreamEvent> HeadStreamParser::next() {
  if (!ready_.empty()) {
    HeadStreamEvent e = std::move(ready_.front());
    ready_.pop_front();
    return e;
  }
  if (pending_) return finish_pending();
  while (end_ - position_ >= 4) {
    const std::span<const std::uint8_t> rest(buffer_.data() + position_, end_ - position_);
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
      if (rest.size() < total && e.header.payload_length >= direct_from_) {
        // Take what has come of the payload and receive the rest straight into place.
        const std::size_t have = rest.size() - head::frame_header_length;
        e.payload.resize(e.header.payload_length);
        std::memcpy(e.payload.data(), rest.data() + head::frame_header_length, have);
        Pending p;
        p.crc = head::crc32_update(0, rest.first(head::frame_crc_offset));
        p.crc = head::crc32_update(p.crc, std::span(e.payload.data(), have));
        p.have = have;
        p.event = std::move(e);
        pending_ = std::move(p);
        position_ = end_;
        return finish_pending();
      }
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

// libFuzzer target: the sensor-head stream parser must turn any byte stream, fed in any split, into frames,
// replies and corruption reports without crashing, over-reading or buffering without bound, and neither the
// split nor the path a frame takes (parsed from the buffer, or received into place) may change what it
// finds: the frames and replies from the stream fed in chunks are exactly those from the stream fed whole.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "scanmesh/drivers/head_stream.hpp"

namespace {

using scanmesh::drivers::HeadStreamEvent;

// What a complete event is, for the comparison: corruption reports are left out, since a stretch of garbage
// seen in two pieces may be reported twice.
struct Found {
  HeadStreamEvent::Kind kind;
  std::uint32_t counter;
  std::uint16_t sequence;
  std::vector<std::uint8_t> bytes;
  bool operator==(const Found&) const = default;
};

std::vector<Found> parse(std::span<const std::uint8_t> bytes, bool replies, std::size_t chunk,
                         std::size_t direct_from) {
  scanmesh::drivers::HeadStreamParser parser(replies, direct_from);
  std::vector<Found> found;
  for (std::size_t at = 0; at < bytes.size(); at += chunk) {
    parser.feed(bytes.subspan(at, std::min(chunk, bytes.size() - at)));
    while (auto e = parser.next()) {
      if (e->kind == HeadStreamEvent::Kind::frame &&
          e->payload.size() != std::size_t(e->header.width) * e->header.height *
                                   scanmesh::head::bytes_per_pixel(e->header.pixel_format)) {
        std::abort();
      }
      if (e->kind == HeadStreamEvent::Kind::reply && !replies) std::abort();
      if (e->kind == HeadStreamEvent::Kind::corrupt && e->problem.empty()) std::abort();
      if (e->kind == HeadStreamEvent::Kind::frame)
        found.push_back({e->kind, e->header.frame_counter, 0, std::move(e->payload)});
      if (e->kind == HeadStreamEvent::Kind::reply)
        found.push_back({e->kind, 0, e->reply.sequence, std::move(e->reply.payload)});
    }
    // What stays buffered is at most the message that has begun: never more than was fed.
    if (parser.buffered() > std::min(at + chunk, bytes.size())) std::abort();
  }
  return found;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // The first byte picks the transport (replies allowed or not) and the chunk size of the feed.
  const bool replies = data[0] & 1;
  const std::size_t chunk = 1 + (data[0] >> 1);
  const std::span<const std::uint8_t> bytes(data + 1, size - 1);
  // Fed whole, every frame is parsed from the buffer; fed in chunks with a low direct threshold, frames
  // from 16 payload bytes up are received into place: the two paths must agree.
  if (parse(bytes, replies, chunk, 16) != parse(bytes, replies, bytes.size() + 1, 64 * 1024)) std::abort();
  return 0;
}

// libFuzzer target: the sensor-head stream parser must turn any byte stream, fed in any split, into frames,
// replies and corruption reports without crashing, over-reading or buffering without bound.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "scanmesh/drivers/head_stream.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // The first byte picks the transport (replies allowed or not) and the chunk size of the feed.
  const bool replies = data[0] & 1;
  const std::size_t chunk = 1 + (data[0] >> 1);
  scanmesh::drivers::HeadStreamParser parser(replies);
  const std::span<const std::uint8_t> bytes(data + 1, size - 1);
  for (std::size_t at = 0; at < bytes.size(); at += chunk) {
    parser.feed(bytes.subspan(at, std::min(chunk, bytes.size() - at)));
    while (auto e = parser.next()) {
      if (e->kind == scanmesh::drivers::HeadStreamEvent::Kind::frame &&
          e->payload.size() != std::size_t(e->header.width) * e->header.height) {
        std::abort();
      }
    }
  }
  if (parser.buffered() > bytes.size()) std::abort();
  return 0;
}

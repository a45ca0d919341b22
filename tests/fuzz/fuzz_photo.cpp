// libFuzzer target: decode_photo (the size check in front of OpenCV's decoders, then the decoding) must
// reject any input with scanmesh::Error, never crash or allocate beyond the photo size limit; what it
// accepts is an image of the size its pixels hold.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/acquisition/photo.hpp"
#include "scanmesh/base/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const scanmesh::Image image = scanmesh::acquisition::decode_photo(std::span(data, size), "fuzz-input");
    if (image.width <= 0 || image.height <= 0 ||
        image.pixels.size() != std::size_t(image.width) * std::size_t(image.height) ||
        std::int64_t(image.width) * image.height > scanmesh::acquisition::max_photo_pixels)
      __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}

#pragma once
// One 8-bit RGB colour: texels of a scan's texture and pixels of every picture.
#include <cstdint>

namespace scanmesh {

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb8&, const Rgb8&) = default;
};

}  // namespace scanmesh

#pragma once
// What the simulated sensor head's camera sees when it exposes a frame. The head asks a FrameSource, so
// the same device serves synthetic frames (tests of the transports and the protocol) and, with
// acquisition, frames rendered from the figure on the turntable.
#include <cstdint>
#include <memory>
#include <vector>

namespace scanmesh::sim {

/// One exposure as the head makes it.
struct FrameRequest {
  std::uint32_t frame_counter = 0;
  std::uint32_t trigger_counter = 0;  ///< the pulse that exposed it (external trigger), or the count so far
  bool laser_on = false;              ///< whether the laser emitted during the exposure
  std::uint16_t width = 0, height = 0;
  /// Where the axes were at the exposure (encoder counts latched with it): what a renderer of the figure
  /// on the turntable shows.
  std::int32_t turntable_counts = 0, carriage_counts = 0;
  std::uint32_t exposure_us = 0;
  std::uint16_t gain_db10 = 0;
  /// Colour (SET_PIXEL_FORMAT 2): the image is width x height x 3 bytes, R, G, B per pixel; else grey.
  bool colour = false;
};

/// Makes the image of an exposure: width x height bytes, row-major, 8-bit grey; three bytes per pixel
/// (R, G, B) when the request asks for colour.
/// Thread-safety: the head calls expose() from its servers' threads, one call at a time (under the
/// device's lock); an implementation needs no locking of its own unless it is shared between heads.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual std::vector<std::uint8_t> expose(const FrameRequest& request) = 0;
};

/// Noise from a seed (ambient light and sensor noise) plus, with the laser on, a vertical Gaussian stripe
/// that wanders with the frame counter: a function of (seed, frame counter, laser state) only, so a run is
/// repeatable. In colour, pixel i of the grey image g becomes (g, 255 - g, g / 2) (colour_of), so a test
/// can tell the channels apart.
class SyntheticFrameSource : public FrameSource {
 public:
  explicit SyntheticFrameSource(std::uint64_t seed) : seed_(seed) {}
  std::vector<std::uint8_t> expose(const FrameRequest& request) override {
    auto grey = render(seed_, request.frame_counter, request.width, request.height, request.laser_on);
    return request.colour ? colour_of(grey) : grey;
  }
  static std::vector<std::uint8_t> render(std::uint64_t seed, std::uint32_t counter, std::uint16_t width,
                                          std::uint16_t height, bool laser_on);
  static std::vector<std::uint8_t> colour_of(const std::vector<std::uint8_t>& grey);

 private:
  std::uint64_t seed_;
};

}  // namespace scanmesh::sim

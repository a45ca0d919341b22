#pragma once
// What the head's camera sees of the figure on the turntable (Embree): the laser sheet where it lands on
// the figure and the camera can see it (the laser's shadow and the camera's occlusion both leave the
// voids a real triangulation scanner has), over the figure lit by the room, through the sensor. With each
// frame comes its ground truth: the stripe's exact centre in every row and the surface point it images.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "scanmesh/sim/camera_sensor.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/frame_source.hpp"
#include "scanmesh/sim/optics.hpp"

namespace scanmesh::sim {

/// Where the axes are for a view.
struct AxesView {
  double turntable_rad = 0;  ///< the figure turns counter-clockwise seen from above by this angle
  double carriage_mm = 0;    ///< the head's height above the turntable
};

struct SceneLight {
  double laser_e = 6000;           ///< electrons at the stripe's centre on white at normal incidence
  double ambient_e = 1400;         ///< electrons from the room on white facing the camera
  double speckle_contrast = 0.04;  ///< the laser's speckle, per pixel
  std::uint32_t reference_exposure_us = 2000;  ///< the exposure the levels above are for
};

struct RenderedFrame {
  int width = 0, height = 0;
  int channels = 1;                  ///< 1 grey, 3 colour
  std::vector<std::uint8_t> pixels;  ///< row-major; grey, or R, G, B per pixel in colour
  /// Ground truth per row: the stripe's centre in pixels (NaN where the row has none, or more than one
  /// crossing), and the surface point it images, in the figure's frame (the turntable's at angle 0).
  std::vector<double> stripe_u;
  std::vector<Eigen::Vector3d> stripe_point;
};

class FigureCamera {
 public:
  /// Builds the figure's ray-tracing scene once; renders are then independent and thread-safe.
  FigureCamera(const FigureMesh& figure, HeadOptics optics, SensorModel sensor = {}, SceneLight light = {});
  ~FigureCamera();
  FigureCamera(FigureCamera&&) noexcept;
  FigureCamera& operator=(FigureCamera&&) noexcept;

  /// The frame at `view`: the stripe when `laser_on`, over the room-lit figure, with sensor noise from
  /// `seed`. `exposure_us` and `gain_db` scale the light as the camera's settings do. Grey is the sensor's
  /// luminance; `colour` gives the figure's colours in R, G, B (the red laser nearly all in R), each
  /// channel with its own noise. A grey frame is the same with or without colour frames before it.
  RenderedFrame render(const AxesView& view, bool laser_on, std::uint32_t exposure_us, double gain_db,
                       std::uint64_t seed, bool colour = false) const;

  const HeadOptics& optics() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A frame of `width` x `height` pixels of `channels` interleaved channels at another size and channel
/// count, as a binned readout gives it: each pixel the nearest source pixel's, a grey source's level in
/// every channel of a colour one.
std::vector<std::uint8_t> frame_at_size(std::span<const std::uint8_t> pixels, int width, int height,
                                        int channels, int out_width, int out_height, int out_channels);

/// The simulated head's camera looking at a figure on the turntable: each exposure rendered where the
/// encoders were latched for it (FrameRequest's counts), with its laser state, exposure and gain; noise
/// from (seed, pose: the angle within the turn, the carriage, the laser), so a frame at a pose is the same
/// whenever it is taken. A request of another size than the camera's gets the camera's frame
/// resampled to it (nearest pixel), as a binned readout would.
class FigureFrameSource : public FrameSource {
 public:
  FigureFrameSource(std::shared_ptr<const FigureCamera> camera, std::int32_t turntable_counts_per_rev,
                    std::int32_t carriage_counts_per_mm, std::uint64_t seed);
  std::vector<std::uint8_t> expose(const FrameRequest& request) override;

 private:
  std::shared_ptr<const FigureCamera> camera_;
  double rad_per_count_, mm_per_count_;
  std::uint64_t seed_;
};

}  // namespace scanmesh::sim

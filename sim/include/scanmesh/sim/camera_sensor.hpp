#pragma once
// The head camera's sensor and the laser stripe as it images it: what turns light into the 8-bit frames
// the head sends. The figure renderer computes the light a scene gives each pixel; the stripe scene here
// gives it for a stripe whose centre in each row is known exactly, which is the ground truth that peak
// extraction is measured against.
#include <cstdint>
#include <span>
#include <vector>

namespace scanmesh::sim {

/// The sensor: electrons collected in a pixel during an exposure -> grey level.
struct SensorModel {
  double full_well_e = 10000;  ///< electrons a pixel holds; at 0 dB this is the top grey level
  double read_noise_e = 8;     ///< rms electrons added by the readout
  int max_level = 255;         ///< 8-bit output
  /// Grey levels per electron at `gain_db` (tenths of a dB on the wire: SET_GAIN / 10).
  double levels_per_electron(double gain_db) const;
};

/// A standard normal deviate that depends only on (seed, index): the simulator's noise, the same whatever
/// order pixels are made in.
double normal_noise(std::uint64_t seed, std::uint64_t index);

/// Turns expected electron counts into a frame: photon shot noise (Poisson; its normal approximation
/// above 30 electrons), read noise, the gain, quantisation and clipping at the full well and the top
/// level. A function of (electrons, model, gain, seed) only. `first_index` is the first pixel's index in
/// its frame, so that a frame exposed in bands (one per thread) gets the noise it gets whole.
void expose_pixels(std::span<const float> electrons, const SensorModel& sensor, double gain_db,
                   std::uint64_t seed, std::span<std::uint8_t> out, std::uint64_t first_index = 0);

/// A vertical laser stripe over an ambient-lit scene, as the camera sees it.
struct StripeScene {
  int width = 1280, height = 1024;
  /// The sheet's Gaussian profile across the stripe as imaged (1/e² half width = 2 sigma), pixels.
  double sigma_px = 1.4;
  double peak_e = 6500;            ///< electrons at the stripe's centre line (before speckle)
  double ambient_e = 1500;         ///< the brightest ambient light; it varies smoothly across the scene
  double speckle_contrast = 0.04;  ///< std of the multiplicative speckle on the laser light
  /// The exact centre of the stripe in each row (pixel i's centre at x = i); NaN where the laser does not
  /// reach the row (a void). Its size is the height.
  std::vector<double> centre_x;
};

struct StripeFrames {
  std::vector<std::uint8_t> on, off;  ///< the laser-on and laser-off exposures, width x height each
};

/// The strobed pair of one view: same ambient scene, the stripe only in `on`, independent noise in each.
/// Pixel values integrate the Gaussian over the pixel's width, so the ground truth is `centre_x` itself.
StripeFrames render_stripe_frames(const StripeScene& scene, const SensorModel& sensor, double gain_db,
                                  std::uint64_t seed);

/// A stripe that wanders across the frame with a subpixel phase that differs in every row: the test scene
/// of the accuracy tests and the extraction bench. Deterministic in `seed`.
StripeScene wandering_stripe(int width, int height, std::uint64_t seed);

}  // namespace scanmesh::sim

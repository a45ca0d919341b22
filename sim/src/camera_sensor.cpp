#include "scanmesh/sim/camera_sensor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include <boost/math/special_functions/erf.hpp>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {

namespace {

/// erf_inv without its error checks (the argument is always inside (-1, 1)) and without promoting to long
/// double.
using kFastPolicy =
    boost::math::policies::policy<boost::math::policies::promote_double<false>,
                                  boost::math::policies::domain_error<boost::math::policies::ignore_error>,
                                  boost::math::policies::overflow_error<boost::math::policies::ignore_error>>;

/// A counter-based generator: the noise of pixel i depends only on (seed, i), so a frame is the same
/// whichever order its pixels are made in.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double uniform(std::uint64_t key) { return (double(mix(key) >> 11) + 0.5) * 0x1.0p-53; }

double normal(std::uint64_t seed, std::uint64_t index, std::uint64_t stream) {
  return normal_noise(seed, index * 4 + stream);
}

/// Poisson by inversion for small means (exact where the normal approximation is poor).
double small_poisson(double mean, std::uint64_t seed, std::uint64_t index) {
  const double limit = std::exp(-mean);
  double product = uniform(mix(seed ^ mix(index * 4 + 3)));
  int k = 0;
  std::uint64_t draw = 0;
  while (product > limit && k < 200) {
    ++k;
    product *= uniform(mix(seed ^ mix(index * 4 + 3) ^ mix(++draw)));
  }
  return k;
}

}  // namespace

double normal_noise(std::uint64_t seed, std::uint64_t index) {
  // The normal quantile of one uniform drawn from the key, so that each value is one draw and a frame's
  // pixels need no cos or log (Box-Muller, and erf_inv alone, spent most of a rendered frame's time). The
  // central 99.2 % comes from a table with linear interpolation (error below 1e-4 sigma), the tails from
  // erf_inv itself.
  constexpr int kCells = 4096;
  constexpr double kLow = 1.0 / 128, kHigh = 1 - kLow, kSpan = kHigh - kLow;
  static const std::array<double, kCells + 1> table = [] {
    std::array<double, kCells + 1> t{};
    for (int i = 0; i <= kCells; ++i)
      t[std::size_t(i)] = std::numbers::sqrt2 * boost::math::erf_inv(2 * (kLow + kSpan * i / kCells) - 1);
    return t;
  }();
  const double u = uniform(mix(seed ^ mix(index)));
  if (u < kLow || u > kHigh) return std::numbers::sqrt2 * boost::math::erf_inv(2 * u - 1, kFastPolicy{});
  const double x = (u - kLow) * (kCells / kSpan);
  const auto i = std::min(static_cast<std::size_t>(x), std::size_t(kCells - 1));
  const double f = x - double(i);
  return table[i] + f * (table[i + 1] - table[i]);
}

double SensorModel::levels_per_electron(double gain_db) const {
  return max_level / full_well_e * std::pow(10.0, gain_db / 20.0);
}

void expose_pixels(std::span<const float> electrons, const SensorModel& sensor, double gain_db,
                   std::uint64_t seed, std::span<std::uint8_t> out, std::uint64_t first_index) {
  if (out.size() != electrons.size())
    throw ArgumentError("expose_pixels: the output does not match the scene's pixel count");
  const double k = sensor.levels_per_electron(gain_db);
  const double read_variance = sensor.read_noise_e * sensor.read_noise_e;
  for (std::size_t j = 0; j < electrons.size(); ++j) {
    const std::uint64_t i = first_index + j;
    const double mean = std::clamp(double(electrons[j]), 0.0, sensor.full_well_e * 4);
    double level = 0;
    if (mean > 30 && mean + 6 * std::sqrt(mean) < sensor.full_well_e) {
      // Far from the full well nothing clips the charge before the read noise joins it: the two
      // independent normals are one, of their summed variance (one draw instead of two).
      level = (mean + std::sqrt(mean + read_variance) * normal(seed, i, 0)) * k;
    } else {
      double collected =
          mean > 30 ? mean + std::sqrt(mean) * normal(seed, i, 0) : small_poisson(mean, seed, i);
      collected = std::clamp(collected, 0.0, sensor.full_well_e);
      level = (collected + sensor.read_noise_e * normal(seed, i, 1)) * k;
    }
    // lrint: the nearest level (ties to even), one instruction where lround is a library call.
    out[j] = static_cast<std::uint8_t>(std::lrint(std::clamp(level, 0.0, double(sensor.max_level))));
  }
}

StripeFrames render_stripe_frames(const StripeScene& scene, const SensorModel& sensor, double gain_db,
                                  std::uint64_t seed) {
  if (scene.width <= 0 || scene.height <= 0 || scene.centre_x.size() != std::size_t(scene.height))
    throw ArgumentError("render_stripe_frames: the scene needs one centre per row");
  const std::size_t n = std::size_t(scene.width) * scene.height;
  std::vector<float> ambient(n), lit(n);
  const double inv = 1 / (scene.sigma_px * std::numbers::sqrt2);
  for (int y = 0; y < scene.height; ++y) {
    const double c = scene.centre_x[std::size_t(y)];
    for (int x = 0; x < scene.width; ++x) {
      const std::size_t i = std::size_t(y) * scene.width + x;
      // A smoothly varying lit scene (the figure's shading and the room), between 35 % and 100 %.
      const double shade = 0.675 + 0.325 * std::sin(0.011 * x + 0.3) * std::cos(0.007 * y - 0.2);
      ambient[i] = static_cast<float>(scene.ambient_e * shade);
      double laser = 0;
      if (std::isfinite(c) && std::abs(x - c) < 8 * scene.sigma_px) {
        // The Gaussian integrated over the pixel [x - 1/2, x + 1/2], scaled so that its peak is peak_e.
        const double area = 0.5 * (std::erf((x + 0.5 - c) * inv) - std::erf((x - 0.5 - c) * inv));
        const double speckle = 1 + scene.speckle_contrast * normal(seed ^ 0xa5a5, i, 2);
        laser = scene.peak_e * area * scene.sigma_px * std::sqrt(2 * std::numbers::pi) * speckle;
      }
      lit[i] = static_cast<float>(ambient[i] + std::max(0.0, laser));
    }
  }
  StripeFrames frames;
  frames.on.resize(n);
  frames.off.resize(n);
  expose_pixels(lit, sensor, gain_db, mix(seed), frames.on);
  expose_pixels(ambient, sensor, gain_db, mix(seed + 1), frames.off);
  return frames;
}

StripeScene wandering_stripe(int width, int height, std::uint64_t seed) {
  StripeScene scene;
  scene.width = width;
  scene.height = height;
  scene.centre_x.resize(std::size_t(std::max(height, 0)));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(0, 1);
  const double a = phase(rng) * 6.28, b = phase(rng) * 6.28;
  for (int y = 0; y < height; ++y) {
    const double t = double(y) / std::max(height - 1, 1);
    scene.centre_x[std::size_t(y)] =
        width * (0.5 + 0.3 * std::sin(5.1 * t + a) + 0.05 * std::sin(23 * t + b));
  }
  return scene;
}

}  // namespace scanmesh::sim

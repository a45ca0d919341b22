#pragma once
// Peak extraction (DESIGN §5): the laser stripe's subpixel centre in every row of a camera frame, or the
// reason a row has none. The sheet is vertical, so each image row crosses it once; the centre is where
// the row's intensity peaks. Works on the head's grey frames (with the laser-off frame of a strobed pair
// subtracted) and on any photograph through one colour channel.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "scanmesh/base/image.hpp"

namespace scanmesh::acquisition {

/// An 8-bit grey image seen in place: row y starts at `data + y * stride`.
struct GreyView {
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::ptrdiff_t stride = 0;
  /// A tightly packed width x height buffer. Throws ArgumentError when its size does not match.
  static GreyView of(std::span<const std::uint8_t> pixels, int width, int height);
  const std::uint8_t* row(int y) const { return data + std::ptrdiff_t(y) * stride; }
};

/// Why a row has no centre. `found` rows have one.
enum class PeakStatus : std::uint8_t {
  found,
  weak,         ///< nothing stands `min_peak` above the background: no laser seen (void, dark, occluded)
  wide,         ///< more than `max_width` pixels at half the peak or above: blur, glancing light, a bloom
  saturated,    ///< the peak reaches the sensor's top level: its shape, hence its centre, is lost
  double_peak,  ///< a second peak outside the stripe of at least `double_ratio` of the first: reflection
};
std::string_view to_string(PeakStatus status);

/// How the centre is estimated inside the window around the row's maximum.
enum class PeakEstimator : std::uint8_t {
  centre_of_mass,  ///< the window's intensity-weighted mean above its background: the baseline
  gaussian,        ///< the vertex of a parabola through the logarithms of the three pixels at the top
  blais_rioux,     ///< the zero crossing of Blais and Rioux's fourth-order derivative filter
};
std::string_view to_string(PeakEstimator estimator);
/// "com", "gaussian" or "blais-rioux". Throws ArgumentError naming the accepted words.
PeakEstimator parse_estimator(std::string_view word);

struct PeakOptions {
  /// Measured against the renderer's ground truth (tests/acquisition/peaks_test.cpp, docs/acquisition.md):
  /// at the simulator's default noise, where the laser's speckle dominates, the centre of mass over the
  /// window has the lowest spread of the three (0.026 px rms against 0.037 for Blais-Rioux and 0.088 for
  /// the Gaussian, which sees only three pixels); none of the others wins anywhere the scanner works.
  PeakEstimator estimator = PeakEstimator::centre_of_mass;
  int window = 4;             ///< half width of the window around the maximum, pixels (1..32)
  int min_peak = 24;          ///< the weakest accepted peak above the window's background, grey levels
  int max_width = 16;         ///< the widest accepted stripe, pixels at half its peak or above (1..255)
  int saturation = 255;       ///< a maximum at this level or above is saturated
  double double_ratio = 0.5;  ///< a second peak this fraction of the first (or more) makes the row ambiguous
  /// Throws ArgumentError naming the option out of range.
  void check() const;
};

/// One row's result. `x` is in pixels, pixel i's centre at x = i; it is set only for `found` rows.
struct RowPeak {
  float x = 0;
  std::uint8_t peak = 0;   ///< the maximum above the window's background, grey levels
  std::uint8_t width = 0;  ///< pixels at half the peak or above (saturates at 255)
  PeakStatus status = PeakStatus::weak;
};

/// Finds the stripe in every row of `on`, after subtracting `off` (the laser-off frame of the same
/// view: ambient light removed) when given. `out` must hold `on.height` entries. Allocation-free when
/// `scratch` already holds a row; safe to call from several threads with their own scratch.
/// Throws ArgumentError for mismatched sizes or options out of range.
void find_peaks(GreyView on, const GreyView* off, const PeakOptions& options, std::span<RowPeak> out,
                std::vector<std::uint8_t>& scratch);
/// The same, allocating its result.
std::vector<RowPeak> find_peaks(GreyView on, const GreyView* off = nullptr, const PeakOptions& options = {});

/// The colour channel that carries the laser on a photograph.
enum class LaserChannel : std::uint8_t { red, green, automatic };
/// "red", "green" or "auto". Throws ArgumentError naming the accepted words.
LaserChannel parse_channel(std::string_view word);
std::string_view to_string(LaserChannel channel);
/// The channel a stripe shows in most: red or green by how far its rows' maxima stand above the other
/// two channels. Never returns `automatic`.
LaserChannel pick_channel(const Image& photo);
/// One channel of a photograph as a grey buffer (`automatic` picks first).
std::vector<std::uint8_t> channel_plane(const Image& photo, LaserChannel channel);

/// Counts per status, for reports.
struct PeakCounts {
  int found = 0, weak = 0, wide = 0, saturated = 0, double_peak = 0;
};
PeakCounts count_peaks(std::span<const RowPeak> peaks);

/// The photograph dimmed to grey, each found centre drawn as a green subpixel mark and each rejected row
/// (other than weak ones) as a coloured tick at the left edge (wide orange, saturated magenta, double red),
/// with a legend of the counts.
Image peaks_overlay(const Image& photo, std::span<const RowPeak> peaks);

}  // namespace scanmesh::acquisition

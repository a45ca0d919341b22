#include "scanmesh/acquisition/peaks.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "scanmesh/base/error.hpp"
#include "scanmesh/render/draw.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace scanmesh::acquisition {

namespace {

// The per-row scans are the whole cost of extraction (the estimators touch a handful of pixels). The
// compiler does not vectorise a maximum together with its index, and a library call per row (OpenCV's
// minMaxLoc) costs more than the row, so the three scans are written out with SSE2, which every x86-64
// has; other machines take the plain loops.

std::uint8_t row_max(const std::uint8_t* p, int begin, int end) {
  std::uint8_t best = 0;
  int x = begin;
#if defined(__SSE2__)
  __m128i acc = _mm_setzero_si128();
  for (; x + 16 <= end; x += 16)
    acc = _mm_max_epu8(acc, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x)));
  alignas(16) std::uint8_t lanes[16];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
  for (const std::uint8_t lane : lanes) best = std::max(best, lane);
#endif
  for (; x < end; ++x) best = std::max(best, p[x]);
  return best;
}

int first_equal(const std::uint8_t* p, int n, std::uint8_t value) {
  int x = 0;
#if defined(__SSE2__)
  const __m128i wanted = _mm_set1_epi8(static_cast<char>(value));
  for (; x + 16 <= n; x += 16) {
    const int mask =
        _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x)), wanted));
    if (mask != 0) return x + __builtin_ctz(static_cast<unsigned>(mask));
  }
#endif
  for (; x < n; ++x)
    if (p[x] == value) return x;
  return n;
}

void subtract_row(const std::uint8_t* on, const std::uint8_t* off, std::uint8_t* out, int n) {
  int x = 0;
#if defined(__SSE2__)
  for (; x + 16 <= n; x += 16) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(on + x));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(off + x));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + x), _mm_subs_epu8(a, b));
  }
#endif
  for (; x < n; ++x) out[x] = on[x] > off[x] ? std::uint8_t(on[x] - off[x]) : std::uint8_t{0};
}

double centre_of_mass(const std::uint8_t* r, int lo, int hi, int background) {
  double sum = 0, moment = 0;
  for (int j = lo; j <= hi; ++j) {
    const int w = r[j] - background;
    if (w <= 0) continue;
    sum += w;
    moment += double(w) * j;
  }
  return sum > 0 ? moment / sum : double(lo + hi) / 2;
}

double gaussian_vertex(const std::uint8_t* r, int i, int width, double fallback, int background) {
  if (i <= 0 || i >= width - 1) return fallback;
  // Half a grey level keeps the logarithm finite where a neighbour sits on the background.
  const double la = std::log(std::max(r[i - 1] - background, 0) + 0.5);
  const double lb = std::log(std::max(r[i] - background, 0) + 0.5);
  const double lc = std::log(std::max(r[i + 1] - background, 0) + 0.5);
  const double curvature = la - 2 * lb + lc;
  if (curvature >= 0) return fallback;
  return i + std::clamp(0.5 * (la - lc) / curvature, -1.0, 1.0);
}

double blais_rioux_crossing(const std::uint8_t* r, int i, int width, double fallback) {
  if (i < 3 || i > width - 4) return fallback;
  // g(j) = right minus left: positive before the peak, negative after it.
  const auto g = [r](int j) { return int(r[j + 1]) + r[j + 2] - r[j - 1] - r[j - 2]; };
  const int before = g(i - 1), here = g(i), after = g(i + 1);
  if (here >= 0 && after < 0) return i + double(here) / (here - after);
  if (before > 0 && here <= 0) return i - 1 + double(before) / (before - here);
  return fallback;
}

/// `r` is the row to analyse (the difference when an off frame was subtracted), `raw` the row as the
/// sensor gave it, which alone tells saturation.
RowPeak analyse_row(const std::uint8_t* r, const std::uint8_t* raw, int width, const PeakOptions& o) {
  RowPeak result;
  const std::uint8_t top = row_max(r, 0, width);
  const int i = first_equal(r, width, top);
  const int lo = std::max(0, i - o.window), hi = std::min(width - 1, i + o.window);
  // The floor the stripe stands on, from beyond the widest accepted stripe: a wide glow is then seen as
  // wide, not as a weak peak on a raised floor. The estimators use the window's own floor.
  const int reach = o.window + o.max_width;
  int background = 255, window_floor = 255;
  for (int j = std::max(0, i - reach); j <= std::min(width - 1, i + reach); ++j)
    background = std::min<int>(background, r[j]);
  for (int j = lo; j <= hi; ++j) window_floor = std::min<int>(window_floor, r[j]);
  const int peak = top - background;
  result.peak = static_cast<std::uint8_t>(peak);
  if (peak < o.min_peak) return result;  // weak

  const int half = background + (peak + 1) / 2;
  int left = i, right = i;
  while (left > 0 && r[left - 1] >= half && i - left < 256) --left;
  while (right < width - 1 && r[right + 1] >= half && right - i < 256) ++right;
  const int extent = right - left + 1;
  result.width = static_cast<std::uint8_t>(std::min(extent, 255));
  if (raw[i] >= o.saturation) {
    result.status = PeakStatus::saturated;
    return result;
  }
  if (extent > o.max_width) {
    result.status = PeakStatus::wide;
    return result;
  }
  const int guard_lo = std::max(0, left - o.window), guard_hi = std::min(width, right + o.window + 1);
  const int second = std::max(row_max(r, 0, guard_lo), row_max(r, guard_hi, width)) - background;
  if (second >= o.min_peak && second >= o.double_ratio * peak) {
    result.status = PeakStatus::double_peak;
    return result;
  }
  const double com = centre_of_mass(r, lo, hi, window_floor);
  double x = com;
  switch (o.estimator) {
    case PeakEstimator::centre_of_mass:
      break;
    case PeakEstimator::gaussian:
      x = gaussian_vertex(r, i, width, com, window_floor);
      break;
    case PeakEstimator::blais_rioux:
      x = blais_rioux_crossing(r, i, width, com);
      break;
  }
  result.x = static_cast<float>(x);
  result.status = PeakStatus::found;
  return result;
}

}  // namespace

GreyView GreyView::of(std::span<const std::uint8_t> pixels, int width, int height) {
  if (width <= 0 || height <= 0 || pixels.size() != std::size_t(width) * std::size_t(height))
    throw ArgumentError(fmt::format("a {} x {} grey image needs {} bytes, not {}", width, height,
                                    std::max(width, 0) * std::size_t(std::max(height, 0)), pixels.size()));
  return {pixels.data(), width, height, width};
}

std::string_view to_string(PeakStatus status) {
  switch (status) {
    case PeakStatus::found:
      return "found";
    case PeakStatus::weak:
      return "weak";
    case PeakStatus::wide:
      return "wide";
    case PeakStatus::saturated:
      return "saturated";
    case PeakStatus::double_peak:
      return "double";
  }
  return "?";
}

std::string_view to_string(PeakEstimator estimator) {
  switch (estimator) {
    case PeakEstimator::centre_of_mass:
      return "com";
    case PeakEstimator::gaussian:
      return "gaussian";
    case PeakEstimator::blais_rioux:
      return "blais-rioux";
  }
  return "?";
}

PeakEstimator parse_estimator(std::string_view word) {
  for (const auto e : {PeakEstimator::centre_of_mass, PeakEstimator::gaussian, PeakEstimator::blais_rioux})
    if (word == to_string(e)) return e;
  throw ArgumentError(fmt::format("unknown peak estimator \"{}\": use com, gaussian or blais-rioux", word));
}

void PeakOptions::check() const {
  const auto require = [](bool ok, std::string_view what) {
    if (!ok) throw ArgumentError(fmt::format("peak option {}", what));
  };
  require(window >= 1 && window <= 32, "window must be 1..32 pixels");
  require(min_peak >= 1 && min_peak <= 255, "min_peak must be 1..255 grey levels");
  require(max_width >= 1 && max_width <= 255, "max_width must be 1..255 pixels");
  require(saturation >= 1 && saturation <= 255, "saturation must be 1..255");
  require(double_ratio > 0 && double_ratio <= 1, "double_ratio must be in (0, 1]");
}

void find_peaks(GreyView on, const GreyView* off, const PeakOptions& options, std::span<RowPeak> out,
                std::vector<std::uint8_t>& scratch) {
  options.check();
  if (on.data == nullptr || on.width <= 0 || on.height <= 0 || on.stride < on.width)
    throw ArgumentError("find_peaks: an empty image or a stride shorter than its rows");
  if (off != nullptr && (off->width != on.width || off->height != on.height || off->data == nullptr ||
                         off->stride < off->width))
    throw ArgumentError(fmt::format("find_peaks: the laser-off frame is {} x {}, the laser-on frame {} x {}",
                                    off->width, off->height, on.width, on.height));
  if (out.size() != std::size_t(on.height))
    throw ArgumentError(fmt::format("find_peaks: {} results for {} rows", out.size(), on.height));
  if (off != nullptr && scratch.size() < std::size_t(on.width)) scratch.resize(std::size_t(on.width));
  for (int y = 0; y < on.height; ++y) {
    const std::uint8_t* raw = on.row(y);
    const std::uint8_t* r = raw;
    if (off != nullptr) {
      subtract_row(raw, off->row(y), scratch.data(), on.width);
      r = scratch.data();
    }
    out[std::size_t(y)] = analyse_row(r, raw, on.width, options);
  }
}

std::vector<RowPeak> find_peaks(GreyView on, const GreyView* off, const PeakOptions& options) {
  std::vector<RowPeak> out(std::size_t(std::max(on.height, 0)));
  std::vector<std::uint8_t> scratch;
  find_peaks(on, off, options, out, scratch);
  return out;
}

LaserChannel parse_channel(std::string_view word) {
  for (const auto c : {LaserChannel::red, LaserChannel::green, LaserChannel::automatic})
    if (word == to_string(c)) return c;
  throw ArgumentError(fmt::format("unknown laser channel \"{}\": use red, green or auto", word));
}

std::string_view to_string(LaserChannel channel) {
  switch (channel) {
    case LaserChannel::red:
      return "red";
    case LaserChannel::green:
      return "green";
    case LaserChannel::automatic:
      return "auto";
  }
  return "?";
}

LaserChannel pick_channel(const Image& photo) {
  // A stripe is where one channel stands far above the other two; summing each row's best excess finds
  // the channel whose colour the laser has, even on a scene lit in colour.
  double red = 0, green = 0;
  for (int y = 0; y < photo.height; y += 2) {
    int best_red = 0, best_green = 0;
    for (int x = 0; x < photo.width; ++x) {
      const Rgb8 p = photo.at(x, y);
      best_red = std::max(best_red, 2 * p.r - p.g - p.b);
      best_green = std::max(best_green, 2 * p.g - p.r - p.b);
    }
    red += best_red;
    green += best_green;
  }
  return green > red ? LaserChannel::green : LaserChannel::red;
}

std::vector<std::uint8_t> channel_plane(const Image& photo, LaserChannel channel) {
  if (channel == LaserChannel::automatic) channel = pick_channel(photo);
  std::vector<std::uint8_t> plane(photo.pixels.size());
  for (std::size_t i = 0; i < plane.size(); ++i)
    plane[i] = channel == LaserChannel::green ? photo.pixels[i].g : photo.pixels[i].r;
  return plane;
}

PeakCounts count_peaks(std::span<const RowPeak> peaks) {
  PeakCounts c;
  for (const RowPeak& p : peaks) {
    switch (p.status) {
      case PeakStatus::found:
        ++c.found;
        break;
      case PeakStatus::weak:
        ++c.weak;
        break;
      case PeakStatus::wide:
        ++c.wide;
        break;
      case PeakStatus::saturated:
        ++c.saturated;
        break;
      case PeakStatus::double_peak:
        ++c.double_peak;
        break;
    }
  }
  return c;
}

Image peaks_overlay(const Image& photo, std::span<const RowPeak> peaks) {
  if (photo.width <= 0 || photo.height <= 0 || peaks.size() != std::size_t(photo.height))
    throw ArgumentError(fmt::format("peaks_overlay: {} results for a {} x {} picture", peaks.size(),
                                    photo.width, photo.height));
  Image out(photo.width, photo.height);
  for (std::size_t i = 0; i < out.pixels.size(); ++i) {
    const Rgb8 p = photo.pixels[i];
    const auto grey = static_cast<std::uint8_t>((p.r * 77 + p.g * 150 + p.b * 29) >> 9);  // half the luma
    out.pixels[i] = {grey, grey, grey};
  }
  const int tick = std::clamp(photo.width / 80, 3, 12);
  for (int y = 0; y < photo.height; ++y) {
    const RowPeak& p = peaks[std::size_t(y)];
    if (p.status == PeakStatus::found) {
      // The mark is split between the two pixels the centre falls between, so its subpixel place shows.
      const double x = std::clamp(double(p.x), 0.0, photo.width - 1.0);
      const int x0 = static_cast<int>(std::floor(x));
      const double t = x - x0;
      const auto blend = [&](int xi, double w) {
        if (xi < 0 || xi >= photo.width) return;
        Rgb8& q = out.at(xi, y);
        q = {static_cast<std::uint8_t>(q.r * (1 - w)), static_cast<std::uint8_t>(q.g * (1 - w) + 255 * w),
             static_cast<std::uint8_t>(q.b * (1 - w))};
      };
      blend(x0, 1 - t);
      blend(x0 + 1, t);
      continue;
    }
    Rgb8 colour;
    switch (p.status) {
      case PeakStatus::wide:
        colour = {255, 150, 0};
        break;
      case PeakStatus::saturated:
        colour = {255, 0, 255};
        break;
      case PeakStatus::double_peak:
        colour = {255, 40, 40};
        break;
      default:
        continue;
    }
    for (int x = 0; x < tick && x < photo.width; ++x) out.at(x, y) = colour;
  }
  const PeakCounts c = count_peaks(peaks);
  const int scale = photo.width >= 1000 ? 2 : 1;
  render::draw_text(out, tick + 4, 4, fmt::format("{} ROWS  {} FOUND", photo.height, c.found), {0, 255, 0},
                    scale);
  render::draw_text(
      out, tick + 4, 4 + 10 * scale,
      fmt::format("WIDE {}  SATURATED {}  DOUBLE {}  WEAK {}", c.wide, c.saturated, c.double_peak, c.weak),
      {255, 200, 120}, scale);
  return out;
}

}  // namespace scanmesh::acquisition

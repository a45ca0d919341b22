// find_peaks on any image an operator may bring (random bytes, random sizes and strides, random options):
// it never reads outside the rows, and every result keeps the rules its status states.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <algorithm>

#include "scanmesh/acquisition/peaks.hpp"

namespace scanmesh::acquisition {
namespace {

RC_GTEST_PROP(PeaksProperty, EveryRowKeepsTheRulesOfItsStatus, ()) {
  const int width = *rc::gen::inRange(1, 300);
  const int height = *rc::gen::inRange(1, 40);
  const int pad = *rc::gen::inRange(0, 9);
  // Rows of random bytes, or of a few bright spots on a floor (which makes the found and double cases).
  const bool spots = *rc::gen::arbitrary<bool>();
  std::vector<std::uint8_t> pixels;
  if (spots) {
    pixels.assign(std::size_t((width + pad) * height), *rc::gen::inRange<std::uint8_t>(0, 40));
    const int n = *rc::gen::inRange(0, 3 * height);
    for (int k = 0; k < n; ++k) {
      const auto at = *rc::gen::inRange<std::size_t>(0, pixels.size());
      pixels[at] = *rc::gen::arbitrary<std::uint8_t>();
    }
  } else {
    pixels = *rc::gen::container<std::vector<std::uint8_t>>(std::size_t((width + pad) * height),
                                                            rc::gen::arbitrary<std::uint8_t>());
  }
  PeakOptions o;
  o.estimator =
      *rc::gen::element(PeakEstimator::centre_of_mass, PeakEstimator::gaussian, PeakEstimator::blais_rioux);
  o.window = *rc::gen::inRange(1, 33);
  o.min_peak = *rc::gen::inRange(1, 256);
  o.max_width = *rc::gen::inRange(1, 256);
  GreyView view{pixels.data(), width, height, width + pad};
  const bool with_off = *rc::gen::arbitrary<bool>();
  const std::vector<std::uint8_t> off_pixels(pixels.size(), *rc::gen::arbitrary<std::uint8_t>());
  const GreyView off{off_pixels.data(), width, height, width + pad};
  const auto peaks = find_peaks(view, with_off ? &off : nullptr, o);
  RC_ASSERT(peaks.size() == std::size_t(height));
  for (int y = 0; y < height; ++y) {
    const RowPeak& p = peaks[std::size_t(y)];
    const std::uint8_t* raw = view.row(y);
    std::vector<int> row(raw, raw + width);
    if (with_off)
      for (int x = 0; x < width; ++x) row[std::size_t(x)] = std::max(0, row[std::size_t(x)] - off.row(y)[x]);
    const int top = *std::max_element(row.begin(), row.end());
    const int argmax = int(std::find(row.begin(), row.end(), top) - row.begin());
    RC_ASSERT(int(p.peak) <= top);
    switch (p.status) {
      case PeakStatus::weak:
        RC_ASSERT(int(p.peak) < o.min_peak);
        break;
      case PeakStatus::saturated:
        RC_ASSERT(int(raw[argmax]) >= o.saturation);
        break;
      case PeakStatus::wide:
        RC_ASSERT(int(p.width) > o.max_width);
        break;
      case PeakStatus::double_peak:
        RC_ASSERT(int(p.peak) >= o.min_peak);
        break;
      case PeakStatus::found:
        RC_ASSERT(int(p.peak) >= o.min_peak);
        RC_ASSERT(int(p.width) <= o.max_width);
        // The centre stays within a pixel of the window around the maximum.
        RC_ASSERT(p.x >= float(std::max(0, argmax - o.window)) - 1.0f);
        RC_ASSERT(p.x <= float(std::min(width - 1, argmax + o.window)) + 1.0f);
        break;
    }
  }
}

}  // namespace
}  // namespace scanmesh::acquisition

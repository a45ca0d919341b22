// Peak extraction: exact results on hand-made rows, the reason for every rejection, and the accuracy of
// each estimator against the stripe renderer's ground truth at the simulator's default noise.
#include "scanmesh/acquisition/peaks.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/camera_sensor.hpp"

namespace scanmesh::acquisition {
namespace {

std::vector<RowPeak> one_row(std::vector<std::uint8_t> row, const PeakOptions& options = {}) {
  return find_peaks(GreyView::of(row, int(row.size()), 1), nullptr, options);
}

/// A row holding a sampled Gaussian of the given centre, sigma and amplitude over `floor`.
std::vector<std::uint8_t> gaussian_row(int width, double centre, double sigma, double amplitude,
                                       int floor = 0) {
  std::vector<std::uint8_t> row(static_cast<std::size_t>(width));
  for (int x = 0; x < width; ++x)
    row[std::size_t(x)] = static_cast<std::uint8_t>(std::min(
        255L, std::lround(floor + amplitude * std::exp(-(x - centre) * (x - centre) / (2 * sigma * sigma)))));
  return row;
}

TEST(Peaks, ASymmetricStripeIsCentredOnItsMiddlePixelByEveryEstimator) {
  std::vector<std::uint8_t> row(40, 10);
  const std::uint8_t profile[] = {20, 60, 140, 200, 140, 60, 20};
  std::copy(std::begin(profile), std::end(profile), row.begin() + 17);  // the top at x = 20
  for (const auto e : {PeakEstimator::centre_of_mass, PeakEstimator::gaussian, PeakEstimator::blais_rioux}) {
    PeakOptions o;
    o.estimator = e;
    const RowPeak p = one_row(row, o).front();
    ASSERT_EQ(p.status, PeakStatus::found) << to_string(e);
    EXPECT_NEAR(p.x, 20.0, 1e-6) << to_string(e);
    EXPECT_EQ(p.peak, 190);  // 200 over the window's floor of 10
    EXPECT_EQ(p.width, 3);   // 140, 200, 140 are at or above 10 + 95
  }
}

TEST(Peaks, TheGaussianEstimatorRecoversASubpixelCentreOfASampledGaussian) {
  for (const double centre : {30.0, 30.17, 30.5, 30.83, 31.41}) {
    PeakOptions o;
    o.estimator = PeakEstimator::gaussian;
    const RowPeak p = one_row(gaussian_row(64, centre, 1.5, 240, 5), o).front();
    ASSERT_EQ(p.status, PeakStatus::found);
    EXPECT_NEAR(p.x, centre, 0.01) << centre;  // exact but for the grey levels' rounding
  }
}

TEST(Peaks, EveryRejectionHasItsReason) {
  // weak: nothing stands 24 levels above the floor
  EXPECT_EQ(one_row(gaussian_row(64, 20, 1.5, 20, 30)).front().status, PeakStatus::weak);
  // saturated: the top is clipped
  EXPECT_EQ(one_row(gaussian_row(64, 20, 1.5, 400, 0)).front().status, PeakStatus::saturated);
  // wide: a broad glow, 20 pixels at half its peak
  EXPECT_EQ(one_row(gaussian_row(128, 60, 9, 200, 0)).front().status, PeakStatus::wide);
  // double: a reflection 60 % as bright as the stripe, far from it
  auto row = gaussian_row(128, 30, 1.5, 200, 0);
  const auto reflection = gaussian_row(128, 90, 1.5, 120, 0);
  for (std::size_t i = 0; i < row.size(); ++i) row[i] = std::max(row[i], reflection[i]);
  EXPECT_EQ(one_row(row).front().status, PeakStatus::double_peak);
  // ... but a reflection under the ratio leaves the stripe found
  auto faint = gaussian_row(128, 30, 1.5, 200, 0);
  const auto glint = gaussian_row(128, 90, 1.5, 60, 0);
  for (std::size_t i = 0; i < faint.size(); ++i) faint[i] = std::max(faint[i], glint[i]);
  const RowPeak kept = one_row(faint).front();
  EXPECT_EQ(kept.status, PeakStatus::found);
  EXPECT_NEAR(kept.x, 30.0, 0.01);
}

TEST(Peaks, TheOffFrameRemovesAmbientLightThatWouldLookLikeASecondStripe) {
  // A lamp's highlight brighter than the laser, in both frames.
  const int w = 200;
  auto off = gaussian_row(w, 150, 4, 230, 20);
  auto on = off;
  const auto stripe = gaussian_row(w, 60.3, 1.4, 120, 0);
  for (int x = 0; x < w; ++x)
    on[std::size_t(x)] = std::uint8_t(std::min(255, on[std::size_t(x)] + stripe[std::size_t(x)]));
  const auto on_view = GreyView::of(on, w, 1), off_view = GreyView::of(off, w, 1);
  EXPECT_NE(find_peaks(on_view).front().status, PeakStatus::found);  // the highlight wins without it
  const RowPeak p = find_peaks(on_view, &off_view).front();
  ASSERT_EQ(p.status, PeakStatus::found);
  EXPECT_NEAR(p.x, 60.3, 0.02);
}

TEST(Peaks, BadCallsAreRefusedWithWhatIsWrong) {
  std::vector<std::uint8_t> pixels(100);
  EXPECT_THROW(GreyView::of(pixels, 10, 11), ArgumentError);
  const auto view = GreyView::of(pixels, 10, 10);
  std::vector<std::uint8_t> small(50);
  const auto other = GreyView::of(small, 10, 5);
  try {
    find_peaks(view, &other);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(e.what(), "find_peaks: the laser-off frame is 10 x 5, the laser-on frame 10 x 10");
  }
  PeakOptions o;
  o.window = 0;
  try {
    find_peaks(view, nullptr, o);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(e.what(), "peak option window must be 1..32 pixels");
  }
  EXPECT_THROW(parse_estimator("parabola"), ArgumentError);
  EXPECT_EQ(parse_estimator("blais-rioux"), PeakEstimator::blais_rioux);
  EXPECT_THROW(parse_channel("blue"), ArgumentError);
}

struct Accuracy {
  double bias = 0, rms = 0;
  int found = 0;
};

Accuracy accuracy(const sim::StripeScene& scene, const sim::StripeFrames& frames, PeakEstimator estimator) {
  PeakOptions o;
  o.estimator = estimator;
  const auto on = GreyView::of(frames.on, scene.width, scene.height);
  const auto off = GreyView::of(frames.off, scene.width, scene.height);
  const auto peaks = find_peaks(on, &off, o);
  Accuracy a;
  double sum = 0, sum2 = 0;
  for (int y = 0; y < scene.height; ++y) {
    if (peaks[std::size_t(y)].status != PeakStatus::found) continue;
    const double e = peaks[std::size_t(y)].x - scene.centre_x[std::size_t(y)];
    sum += e;
    sum2 += e * e;
    ++a.found;
  }
  a.bias = sum / std::max(a.found, 1);
  a.rms = std::sqrt(sum2 / std::max(a.found, 1));
  return a;
}

TEST(PeakAccuracy, AtDefaultNoiseTheDefaultEstimatorIsTheBestMeasuredAndMeetsItsBounds) {
  // Eight frames of the wandering stripe, each its own seed: 8192 rows at every subpixel phase.
  Accuracy total[3];
  const PeakEstimator estimators[3] = {PeakEstimator::centre_of_mass, PeakEstimator::gaussian,
                                       PeakEstimator::blais_rioux};
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const sim::StripeScene scene = sim::wandering_stripe(1280, 1024, seed);
    const sim::StripeFrames frames = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, seed);
    for (int k = 0; k < 3; ++k) {
      const Accuracy a = accuracy(scene, frames, estimators[k]);
      EXPECT_EQ(a.found, scene.height) << "every row of the stripe is found";
      total[k].bias += a.bias / 8;
      total[k].rms += a.rms * a.rms / 8;
      total[k].found += a.found;
    }
  }
  for (auto& t : total) t.rms = std::sqrt(t.rms);
  for (int k = 0; k < 3; ++k)
    std::printf("  %-12s bias %+.4f px  rms %.4f px  (%d rows)\n",
                std::string(to_string(estimators[k])).c_str(), total[k].bias, total[k].rms, total[k].found);
  const int chosen = int(PeakOptions{}.estimator);
  EXPECT_LT(std::abs(total[chosen].bias), 0.02);
  EXPECT_LT(total[chosen].rms, 0.05);
  for (int k = 0; k < 3; ++k)
    EXPECT_LE(total[chosen].rms, total[k].rms) << "the default is the best measured";
}

TEST(PeakAccuracy, RowsTheLaserDoesNotReachAreWeakAndNotInvented) {
  sim::StripeScene scene = sim::wandering_stripe(640, 480, 3);
  for (int y = 100; y < 180; ++y) scene.centre_x[std::size_t(y)] = std::nan("");
  const sim::StripeFrames frames = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, 3);
  const auto on = GreyView::of(frames.on, scene.width, scene.height);
  const auto off = GreyView::of(frames.off, scene.width, scene.height);
  const auto peaks = find_peaks(on, &off);
  const PeakCounts c = count_peaks(peaks);
  EXPECT_EQ(c.weak, 80);
  EXPECT_EQ(c.found, 400);
  for (int y = 100; y < 180; ++y) EXPECT_EQ(peaks[std::size_t(y)].status, PeakStatus::weak) << y;
}

TEST(PeakAccuracy, TheRendererIsDeterministicBySeed) {
  const sim::StripeScene scene = sim::wandering_stripe(320, 240, 9);
  const auto a = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, 9);
  const auto b = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, 9);
  const auto c = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, 10);
  EXPECT_EQ(a.on, b.on);
  EXPECT_EQ(a.off, b.off);
  EXPECT_NE(a.on, c.on);
}

TEST(PeakAccuracy, OverexposureSaturatesTheStripeAndIsReported) {
  const sim::StripeScene scene = sim::wandering_stripe(320, 240, 4);
  const auto frames = sim::render_stripe_frames(scene, sim::SensorModel{}, 6.0, 4);  // +6 dB: twice the level
  const auto on = GreyView::of(frames.on, scene.width, scene.height);
  const auto off = GreyView::of(frames.off, scene.width, scene.height);
  const PeakCounts c = count_peaks(find_peaks(on, &off));
  EXPECT_GT(c.saturated, 200) << "the peak level at +6 dB is over the top grey level";
}

TEST(Peaks, AutoPicksTheLaserColourOnAPhoto) {
  Image photo(100, 20, {90, 90, 90});
  for (int y = 0; y < 20; ++y) photo.at(40, y) = {90, 250, 90};
  EXPECT_EQ(pick_channel(photo), LaserChannel::green);
  for (int y = 0; y < 20; ++y) photo.at(40, y) = {250, 90, 90};
  EXPECT_EQ(pick_channel(photo), LaserChannel::red);
  const auto plane = channel_plane(photo, LaserChannel::automatic);
  EXPECT_EQ(plane[40], 250);
  EXPECT_EQ(plane[41], 90);
}

}  // namespace
}  // namespace scanmesh::acquisition

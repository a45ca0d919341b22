// Peak extraction on 1280 x 1024 8-bit frames, one core: the product's find_peaks (with and without the
// strobed pair's laser-off frame) beside a plain per-row argmax + centre-of-mass loop, the reference.
// Target: 2,000 frames/s or more.
#include <benchmark/benchmark.h>

#include <algorithm>

#include "bench_main.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/sim/camera_sensor.hpp"

namespace {

using namespace scanmesh;

struct Frames {
  sim::StripeScene scene = sim::wandering_stripe(1280, 1024, 7);
  sim::StripeFrames frames = sim::render_stripe_frames(scene, sim::SensorModel{}, 0, 7);
};

const Frames& frames() {
  static const Frames f;
  return f;
}

void BM_FindPeaks(benchmark::State& state) {
  const Frames& f = frames();
  const auto on = acquisition::GreyView::of(f.frames.on, 1280, 1024);
  const auto off = acquisition::GreyView::of(f.frames.off, 1280, 1024);
  const bool with_off = state.range(0) != 0;
  std::vector<acquisition::RowPeak> out(1024);
  std::vector<std::uint8_t> scratch;
  for (auto _ : state) {
    acquisition::find_peaks(on, with_off ? &off : nullptr, {}, out, scratch);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(with_off ? "on minus off" : "on only");
}
BENCHMARK(BM_FindPeaks)->Arg(0)->Arg(1);

/// The reference: for each row, the first maximum by a plain loop and the centre of mass of the 9
/// pixels around it, no rejection.
void BM_PlainArgmaxCentreOfMass(benchmark::State& state) {
  const Frames& f = frames();
  std::vector<float> out(1024);
  for (auto _ : state) {
    for (int y = 0; y < 1024; ++y) {
      const std::uint8_t* r = f.frames.on.data() + std::size_t(y) * 1280;
      int best = 0;
      for (int x = 1; x < 1280; ++x)
        if (r[x] > r[best]) best = x;
      double sum = 0, moment = 0;
      for (int x = std::max(0, best - 4); x <= std::min(1279, best + 4); ++x) {
        sum += r[x];
        moment += double(r[x]) * x;
      }
      out[std::size_t(y)] = float(moment / std::max(sum, 1.0));
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PlainArgmaxCentreOfMass);

}  // namespace

SCANMESH_COMPARE("BM_FindPeaks/0", "BM_PlainArgmaxCentreOfMass", ">= 2000 frames/s");
SCANMESH_COMPARE("BM_FindPeaks/1", "BM_PlainArgmaxCentreOfMass", ">= 2000 frames/s");

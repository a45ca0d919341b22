// Region decomposition: the head's default lines on its scan, and a stress set of 200 lines with about
// 5,000 intersections, each against CGAL's arrangement of the same pieces alone (exact kernel, sweep
// insertion): what the seam gluing, cycles, cells and diagnostics add on top of the arrangement.
#include <CGAL/Arr_segment_traits_2.h>
#include <CGAL/Arrangement_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <benchmark/benchmark.h>

#include <fmt/format.h>

#include <cmath>
#include <random>

#include "bench_main.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/regions.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace {

using namespace scanmesh;
using K = CGAL::Exact_predicates_exact_constructions_kernel;
using Arr = CGAL::Arrangement_2<CGAL::Arr_segment_traits_2<K>>;

struct HeadCase {
  ScanGrid grid;
  LineSet lines;
};

const HeadCase& head_case() {
  static const HeadCase c = [] {
    const sim::HeadParams p;
    ScanGrid g = sim::ideal_scan(sim::make_head_figure(p));
    LineSet l = sim::head_default_lines(p, g.metadata(), g.n_angle(), g.n_height());
    return HeadCase{std::move(g), std::move(l)};
  }();
  return c;
}

// 100 wavy near-horizontal lines across the whole turn, 50 near-vertical ones over the whole height
// (5,000 crossings) and 50 short strokes; fixed seed.
const LineSet& stress_set() {
  static const LineSet s = [] {
    LineSet set;
    std::mt19937 rng(5000);
    std::uniform_real_distribution<double> jitter(-1.5, 1.5);
    for (int i = 0; i < 100; ++i) {
      AnimationLine l{fmt::format("h{}", i), "", false, {}, {}};
      const double v = 3.0 + i * 5.05;
      for (int k = 0; k <= 16; ++k)
        l.points.emplace_back(k * 32.0 + 0.37, std::clamp(v + jitter(rng), 0.0, 511.0));
      set.lines.push_back(std::move(l));
    }
    for (int i = 0; i < 50; ++i) {
      AnimationLine l{fmt::format("v{}", i), "", false, {}, {}};
      const double u = 5.0 + i * 10.1;
      for (int k = 0; k <= 16; ++k) l.points.emplace_back(u + jitter(rng), std::min(511.0, k * 32.0));
      set.lines.push_back(std::move(l));
    }
    std::uniform_real_distribution<double> pos(10.0, 500.0);
    for (int i = 0; i < 50; ++i) {
      const double u = pos(rng), v = pos(rng);
      set.lines.push_back({fmt::format("s{}", i), "", false, {{u, v}, {u + 6.3, v + 4.1}}, {}});
    }
    return set;
  }();
  return s;
}

// The reference: the same pieces, shifted into [0, n_angle), in CGAL's arrangement and nothing more.
void arrangement_only(const LineSet& set) {
  std::vector<K::Segment_2> pieces;
  for (const auto& l : set.lines) {
    const std::size_t n = l.closed ? l.points.size() : l.points.size() - 1;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2 a = l.points[i], b = l.points[(i + 1) % l.points.size()];
      const double shift = std::floor(a.x() / set.n_angle) * set.n_angle;
      if (a != b) pieces.emplace_back(K::Point_2(a.x() - shift, a.y()), K::Point_2(b.x() - shift, b.y()));
    }
  }
  Arr arr;
  CGAL::insert(arr, pieces.begin(), pieces.end());
  benchmark::DoNotOptimize(arr.number_of_faces());
}

void BM_ArrangementOnly_Head(benchmark::State& state) {
  const auto& c = head_case();
  for (auto _ : state) arrangement_only(c.lines);
}
BENCHMARK(BM_ArrangementOnly_Head)->Unit(benchmark::kMillisecond);

void BM_DecomposeHead(benchmark::State& state) {
  const auto& c = head_case();
  const GridSurface surface(c.grid);
  for (auto _ : state) benchmark::DoNotOptimize(meshing::decompose_regions(c.lines, &c.grid, &surface));
  state.counters["regions"] = double(meshing::decompose_regions(c.lines, &c.grid, &surface).regions.size());
}
BENCHMARK(BM_DecomposeHead)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_DecomposeHead", "BM_ArrangementOnly_Head", "< 50 ms");

void BM_ArrangementOnly_Stress(benchmark::State& state) {
  for (auto _ : state) arrangement_only(stress_set());
}
BENCHMARK(BM_ArrangementOnly_Stress)->Unit(benchmark::kMillisecond);

// The stress set on a scan (a cylinder of radius 100 mm, 0.5 mm rows), so that lengths, areas and the 3D
// closeness checks run as in `scanmesh regions`.
void BM_DecomposeStress(benchmark::State& state) {
  const auto& s = stress_set();
  static const ScanGrid grid = AnalyticSurface::cylinder(100.0, 512, 512, GridMetadata{}).sample();
  const GridSurface surface(grid);
  for (auto _ : state) benchmark::DoNotOptimize(meshing::decompose_regions(s, &grid, &surface));
  const auto m = meshing::decompose_regions(s, &grid, &surface);
  std::size_t crossings = 0;
  for (const auto& e : m.endpoints) crossings += e.segments.size() == 4;
  state.counters["regions"] = double(m.regions.size());
  state.counters["crossings"] = double(crossings);
  state.counters["diagnostics"] = double(m.diagnostics.size());
}
BENCHMARK(BM_DecomposeStress)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_DecomposeStress", "BM_ArrangementOnly_Stress", "< 500 ms");

}  // namespace

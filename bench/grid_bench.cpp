// Loading scans: the .scan and Echo loaders against reading the same bytes raw from disk.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "bench_main.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/grid/echo_file.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/grid/surface.hpp"

namespace {

using namespace scanmesh;

// A full 512 x 512 grid with texture, written once per process.
const std::filesystem::path& sample_file(const char* ext) {
  static const auto dir = [] {
    auto d = std::filesystem::temp_directory_path() / "scanmesh-bench";
    std::filesystem::create_directories(d);
    GridMetadata m;
    m.device_id = "bench";
    ScanGrid g(512, 512, m);
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> r(60.0f, 120.0f);
    for (int v = 0; v < 512; ++v) {
      for (int u = 0; u < 512; ++u) {
        g.set_radius(u, v, r(rng));
        g.set_texture(u, v, Rgb8{std::uint8_t(u), std::uint8_t(v), 7});
      }
    }
    save_scan(g, d / "bench.scan");
    save_echo(g, d / "bench.echo");
    return d;
  }();
  static const std::filesystem::path scan = dir / "bench.scan", echo = dir / "bench.echo";
  return std::string_view(ext) == "scan" ? scan : echo;
}

void BM_RawRead_scan(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(read_file_bytes(sample_file("scan"), 1u << 30));
}
BENCHMARK(BM_RawRead_scan)->Unit(benchmark::kMillisecond);

void BM_LoadScan_512(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(load_scan(sample_file("scan")));
}
BENCHMARK(BM_LoadScan_512)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_LoadScan_512", "BM_RawRead_scan", "load < 20 ms");

void BM_RawRead_echo(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(read_file_bytes(sample_file("echo"), 1u << 30));
}
BENCHMARK(BM_RawRead_echo)->Unit(benchmark::kMillisecond);

void BM_LoadEcho_512(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(load_echo(sample_file("echo")));
}
BENCHMARK(BM_LoadEcho_512)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_LoadEcho_512", "BM_RawRead_echo", "");

// Surface queries: full differential geometry against the radius-only interpolation.
void BM_SurfaceRadius(benchmark::State& state) {
  const ScanGrid g = load_scan(sample_file("scan"));
  const GridSurface s(g);
  double u = 0.1;
  for (auto _ : state) {
    u = u > 500 ? 0.1 : u + 0.37;
    benchmark::DoNotOptimize(s.radius(u, 200.3));
  }
}
BENCHMARK(BM_SurfaceRadius);

void BM_SurfaceEvaluate(benchmark::State& state) {
  const ScanGrid g = load_scan(sample_file("scan"));
  const GridSurface s(g);
  double u = 0.1;
  for (auto _ : state) {
    u = u > 500 ? 0.1 : u + 0.37;
    benchmark::DoNotOptimize(s.evaluate(u, 200.3));
  }
}
BENCHMARK(BM_SurfaceEvaluate);
SCANMESH_COMPARE("BM_SurfaceEvaluate", "BM_SurfaceRadius", "");

}  // namespace

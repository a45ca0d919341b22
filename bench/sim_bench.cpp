// The ideal cylindrical sampler on the procedural head, against a plain Embree loop casting the same
// 512 x 512 radial rays one at a time (scene built once, no colour): what the sampler adds on top of
// Embree itself.
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include <cmath>
#include <numbers>

#include "bench_main.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace {

using namespace scanmesh;

const sim::FigureMesh& head() {
  static const sim::FigureMesh h = sim::make_head_figure();
  return h;
}

void BM_MakeHead(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(sim::make_head_figure());
}
BENCHMARK(BM_MakeHead)->Unit(benchmark::kMillisecond);

void BM_IdealScanHead_512(benchmark::State& state) {
  const auto& h = head();
  for (auto _ : state) benchmark::DoNotOptimize(sim::ideal_scan(h));
}
BENCHMARK(BM_IdealScanHead_512)->Unit(benchmark::kMillisecond)->UseRealTime();

// Reference: the same rays through Embree with rtcIntersect1, on one thread, BVH built outside the loop.
void BM_EmbreeRaysOnly_512(benchmark::State& state) {
  const auto& h = head();
  RTCDevice device = rtcNewDevice(nullptr);
  RTCScene scene = rtcNewScene(device);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), h.vertices.size()));
  for (std::size_t i = 0; i < h.vertices.size(); ++i) {
    v[3 * i] = h.vertices[i].x();
    v[3 * i + 1] = h.vertices[i].y();
    v[3 * i + 2] = h.vertices[i].z();
  }
  auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                           3 * sizeof(unsigned), h.triangles.size()));
  for (std::size_t i = 0; i < h.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) t[3 * i + k] = h.triangles[i][k];
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  const sim::IdealScanOptions o;
  for (auto _ : state) {
    long hits = 0;
    for (int iv = 0; iv < o.n_height; ++iv) {
      const float z = float(o.height_origin_mm + iv * o.height_step_mm);
      for (int iu = 0; iu < o.n_angle; ++iu) {
        const double th = o.angle_origin_rad + iu * 2 * std::numbers::pi / o.n_angle;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh{};
        rh.ray.org_x = float(o.max_radius_mm * std::cos(th));
        rh.ray.org_y = float(o.max_radius_mm * std::sin(th));
        rh.ray.org_z = z;
        rh.ray.dir_x = float(-std::cos(th));
        rh.ray.dir_y = float(-std::sin(th));
        rh.ray.dir_z = 0.0f;
        rh.ray.tnear = 0.0f;
        rh.ray.tfar = float(o.max_radius_mm);
        rh.ray.mask = 0xffffffffu;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene, &ctx, &rh);
        hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      }
    }
    benchmark::DoNotOptimize(hits);
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
}
BENCHMARK(BM_EmbreeRaysOnly_512)->Unit(benchmark::kMillisecond)->UseRealTime();
SCANMESH_COMPARE("BM_IdealScanHead_512/real_time", "BM_EmbreeRaysOnly_512/real_time", "scan < 0.5 s");

}  // namespace

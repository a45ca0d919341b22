// The region mesher (issue targets): the 2d mode on one large region in triangles per second, the whole
// head in rotative mode, and remeshing one region. References, measured in the same run:
//  - CGAL's Delaunay triangulation of the very nodes the mesher placed (what triangulating them costs
//    with no front, no candidates and no checks: a lower bound for any mesher that ends with these nodes);
//  - for remeshing, meshing the whole head again.
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <benchmark/benchmark.h>

#include <string>

#include <numbers>

#include "bench_main.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace {

using namespace scanmesh;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;

// One square region of 400 x 400 cells on a cylinder of radius 400 mm with square cells (about 4.9 mm),
// meshed at 4 mm: about 557,000 triangles; the rest of the cylinder is a hole.
struct LargeRegion {
  AnalyticSurface surface;
  ScanGrid grid;
  meshing::RegionMap map;
  LargeRegion()
      : surface(AnalyticSurface::cylinder(400.0, 512, 512,
                                          [] {
                                            GridMetadata m;
                                            m.height_step_mm = 2 * std::numbers::pi * 400.0 / 512;
                                            return m;
                                          }())),
        grid(surface.sample()),
        map([this] {
          LineSet s;
          s.lines.push_back({"square", "", true, {{56, 56}, {456, 56}, {456, 456}, {56, 456}}, {}});
          RegionSettings outside;
          outside.label = Vec2(10, 10);
          outside.name = "outside";
          outside.role = RegionRole::hole;
          s.regions.push_back(outside);
          s.defaults.target_edge_mm = 4.0;
          return meshing::decompose_regions(s, &grid, &surface);
        }()) {}
};

const LargeRegion& large_region() {
  static const LargeRegion r;
  return r;
}

struct Head {
  ScanGrid grid;
  LineSet lines;
  GridSurface surface;
  meshing::RegionMap map;
  Head()
      : grid(sim::ideal_scan(sim::make_head_figure())),
        lines(sim::head_default_lines({}, grid.metadata(), grid.n_angle(), grid.n_height())),
        surface(grid),
        map(meshing::decompose_regions(lines, &grid, &surface)) {}
};

const Head& head() {
  static const Head h;
  return h;
}

// The front with its clean-up but without refinement to the error bounds: what the mesher targets count.
meshing::MesherOptions front_only() {
  meshing::MesherOptions o;
  o.refine_to_error_bound = false;
  return o;
}

meshing::MesherOptions raw(meshing::ConstructionMode mode) {
  meshing::MesherOptions o = front_only();
  o.mode = mode;
  o.collapse_short_edges = false;
  o.flip_edges = false;
  o.smoothing_iterations = 0;
  return o;
}

// 2d mode on the large region, whose 557,000 triangles are past the automatic budget of a 512 x 512
// grid (524,288): the budget is raised for it.
meshing::MesherOptions large_region_options() {
  meshing::MesherOptions o = raw(meshing::ConstructionMode::planar);
  o.max_triangles = 2'000'000;
  return o;
}

void delaunay_of(const meshing::TriangleMesh& mesh, benchmark::State& state) {
  std::vector<K::Point_2> points;
  points.reserve(mesh.node_count());
  for (const Vec2& p : mesh.uv) points.emplace_back(p.x(), p.y());
  for (auto _ : state) {
    CGAL::Delaunay_triangulation_2<K> dt(points.begin(), points.end());
    benchmark::DoNotOptimize(dt.number_of_faces());
  }
  state.counters["triangles/s"] =
      benchmark::Counter(double(mesh.triangle_count()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Mesh2d_LargeRegion(benchmark::State& state) {
  const auto& r = large_region();
  std::size_t triangles = 0;
  for (auto _ : state) {
    const meshing::RegionMesher m(r.map, r.surface, large_region_options());
    triangles = m.mesh().triangle_count();
    if (triangles == 0) {
      std::string why;
      for (const auto& rep : m.reports()) why += rep.failure;
      state.SkipWithError(("the region was not meshed: " + why).c_str());
      return;
    }
    benchmark::DoNotOptimize(triangles);
  }
  state.counters["triangles"] = double(triangles);
  state.counters["triangles/s"] =
      benchmark::Counter(double(triangles), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Mesh2d_LargeRegion)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_DelaunayOfItsNodes_LargeRegion(benchmark::State& state) {
  const auto& r = large_region();
  const meshing::RegionMesher m(r.map, r.surface, large_region_options());
  delaunay_of(m.mesh(), state);
}
BENCHMARK(BM_DelaunayOfItsNodes_LargeRegion)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_Mesh2d_LargeRegion/iterations:3", "BM_DelaunayOfItsNodes_LargeRegion",
                 ">= 300,000 triangles/s");

void BM_MeshHead_Rotative(benchmark::State& state) {
  const auto& h = head();
  std::size_t triangles = 0;
  for (auto _ : state) {
    const meshing::RegionMesher m(h.map, h.surface, front_only());
    triangles = m.mesh().triangle_count();
  }
  state.counters["triangles"] = double(triangles);
}
BENCHMARK(BM_MeshHead_Rotative)->Unit(benchmark::kMillisecond);

// The default: regions over their max_error_mm are refined until they hold or cannot.
void BM_MeshHead_RotativeRefined(benchmark::State& state) {
  const auto& h = head();
  std::size_t triangles = 0;
  for (auto _ : state) {
    const meshing::RegionMesher m(h.map, h.surface);
    triangles = m.mesh().triangle_count();
  }
  state.counters["triangles"] = double(triangles);
}
BENCHMARK(BM_MeshHead_RotativeRefined)->Unit(benchmark::kMillisecond);

void BM_MeshHead_RotativeNoCleanup(benchmark::State& state) {
  const auto& h = head();
  std::size_t triangles = 0;
  for (auto _ : state) {
    const meshing::RegionMesher m(h.map, h.surface, raw(meshing::ConstructionMode::rotative));
    triangles = m.mesh().triangle_count();
  }
  state.counters["triangles"] = double(triangles);
}
BENCHMARK(BM_MeshHead_RotativeNoCleanup)->Unit(benchmark::kMillisecond);

void BM_MeshHead_2d(benchmark::State& state) {
  const auto& h = head();
  for (auto _ : state) {
    const meshing::RegionMesher m(h.map, h.surface, raw(meshing::ConstructionMode::planar));
    benchmark::DoNotOptimize(m.mesh().triangle_count());
  }
}
BENCHMARK(BM_MeshHead_2d)->Unit(benchmark::kMillisecond);

void BM_DelaunayOfItsNodes_Head(benchmark::State& state) {
  const meshing::RegionMesher m(head().map, head().surface, front_only());
  delaunay_of(m.mesh(), state);
}
BENCHMARK(BM_DelaunayOfItsNodes_Head)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_MeshHead_Rotative", "BM_DelaunayOfItsNodes_Head", "< 150 ms");
SCANMESH_COMPARE("BM_MeshHead_RotativeNoCleanup", "BM_DelaunayOfItsNodes_Head", "< 150 ms");
SCANMESH_COMPARE("BM_MeshHead_RotativeRefined", "BM_MeshHead_Rotative", "");
SCANMESH_COMPARE("BM_MeshHead_2d", "BM_DelaunayOfItsNodes_Head", "");

// Remeshing the nose (the hardest region) and the chin with a new seed each time.
void remesh(benchmark::State& state, const char* name) {
  const auto& h = head();
  meshing::RegionMesher m(h.map, h.surface, front_only());
  const int id = h.map.find_region(name)->id;
  meshing::RegionPlan plan = m.plan(id);
  for (auto _ : state) {
    ++plan.seed;
    benchmark::DoNotOptimize(m.remesh_region(id, plan).triangles);
  }
  state.counters["triangles"] = double(m.reports()[std::size_t(id)].triangles);
}
void BM_RemeshNose(benchmark::State& state) { remesh(state, "nose"); }
void BM_RemeshChin(benchmark::State& state) { remesh(state, "chin"); }
BENCHMARK(BM_RemeshNose)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RemeshChin)->Unit(benchmark::kMillisecond);
SCANMESH_COMPARE("BM_RemeshNose", "BM_MeshHead_Rotative", "< 20 ms");
SCANMESH_COMPARE("BM_RemeshChin", "BM_MeshHead_Rotative", "< 20 ms");

}  // namespace

// libFuzzer target: the whole path from a line set through the regions to the mesh, on small grids of a
// cylinder and a sphere. Every line set that parses gives one valid conforming mesh with every line an
// edge chain (mesh_checks.hpp), and every refused region a reason that names it; never a crash.
#include <fmt/format.h>

#include <cstddef>
#include <cstdint>
#include <numbers>
#include <string_view>

#include "meshing/mesh_checks.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace {

using namespace scanmesh;
using namespace scanmesh::meshing;

bool small_enough(const LineSet& set, double cell_mm) {
  // Keep each run short: a few thousand triangles at most.
  if (set.n_angle < 8 || set.n_angle > 48 || set.n_height < 8 || set.n_height > 48) return false;
  auto fine = [&](const RegionSettings& s) {
    return (!s.target_edge_mm || *s.target_edge_mm >= 0.75 * cell_mm) &&
           (!s.max_error_mm || *s.max_error_mm >= 0.05);
  };
  if (set.defaults.target_edge_mm < 0.75 * cell_mm || set.defaults.max_error_mm < 0.05) return false;
  for (const auto& r : set.regions) {
    if (!fine(r)) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  LineSet set;
  try {
    set = parse_line_set(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
  } catch (const Error&) {
    return 0;
  }
  // Square cells on a cylinder of radius 20 mm; the sphere where the grid is taller than wide.
  const double radius = 20.0;
  GridMetadata meta;
  meta.height_step_mm = 2 * std::numbers::pi * radius / std::max(set.n_angle, 1);
  if (!small_enough(set, meta.height_step_mm)) return 0;
  const AnalyticSurface surface = set.n_height > set.n_angle
                                      ? AnalyticSurface::sphere(radius, set.n_angle, set.n_height, meta)
                                      : AnalyticSurface::cylinder(radius, set.n_angle, set.n_height, meta);
  const ScanGrid grid = surface.sample();
  try {
    const RegionMap map = decompose_regions(set, &grid, &surface);
    const RegionMesher m(map, surface);
    std::vector<int> failed;
    for (const Region& r : map.regions) {
      const RegionMeshReport& rep = m.reports()[std::size_t(r.id)];
      if (!r.meshed() || rep.meshed) continue;
      failed.push_back(r.id);
      if (rep.failure.rfind(fmt::format("region '{}' (id {})", r.name, r.id), 0) != 0) __builtin_trap();
    }
    if (!testing::mesh_problems(m.mesh(), map, surface, failed).empty()) __builtin_trap();
  } catch (const Error&) {
  }
  return 0;
}

// Property test: random line sets (line_gen.hpp) on a small cylinder go all the way through the region
// decomposition and the mesher. Every result is one valid conforming mesh with every line an edge chain;
// a refused region has a coded reason naming it, and on this smooth surface none is refused.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <numbers>

#include "meshing/line_gen.hpp"
#include "meshing/mesh_checks.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing {
namespace {

using testing::kN;

// A cylinder of radius 20 mm with square cells (about 3.9 mm), so a few triangles fit between lines.
const AnalyticSurface& cylinder() {
  static const AnalyticSurface s = [] {
    GridMetadata m;
    m.height_step_mm = 2 * std::numbers::pi * 20.0 / kN;
    return AnalyticSurface::cylinder(20.0, kN, kN, m);
  }();
  return s;
}

const ScanGrid& cylinder_grid() {
  static const ScanGrid g = cylinder().sample();
  return g;
}

void check_mesh(const std::vector<AnimationLine>& lines, ConstructionMode mode, double edge_mm) {
  LineSet set = testing::line_set(lines);
  set.defaults.target_edge_mm = edge_mm;
  const RegionMap map = decompose_regions(set, &cylinder_grid(), &cylinder());
  MesherOptions o;
  o.mode = mode;
  const RegionMesher m(map, cylinder(), o);
  std::vector<int> failed;
  for (const Region& r : map.regions) {
    if (!r.meshed()) continue;
    const RegionMeshReport& rep = m.reports()[std::size_t(r.id)];
    if (rep.meshed) continue;
    failed.push_back(r.id);
    RC_ASSERT(rep.failure_code != MeshFailure::none);
    RC_ASSERT(rep.failure.rfind(fmt::format("region '{}' (id {})", r.name, r.id), 0) == 0U);
  }
  const auto problems = testing::mesh_problems(m.mesh(), map, cylinder(), failed);
  RC_ASSERT(problems.empty());
  // On this smooth cylinder nothing is a reason to refuse a region: lines ending inside regions, loops
  // smaller than an edge, strokes between the same two points and overlapping pieces all mesh.
  RC_ASSERT(failed.empty());
}

RC_GTEST_PROP(MesherProperties, RandomLineSetsMeshValidlyInRotativeMode, ()) {
  check_mesh(*testing::lines_gen(5), ConstructionMode::rotative, *rc::gen::element(4.0, 8.0, 16.0));
}

RC_GTEST_PROP(MesherProperties, RandomLineSetsMeshValidlyIn2dMode, ()) {
  check_mesh(*testing::lines_gen(5), ConstructionMode::planar, *rc::gen::element(4.0, 8.0, 16.0));
}

}  // namespace
}  // namespace scanmesh::meshing

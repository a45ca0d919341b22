// Property test: random line sets (line_gen.hpp) on a small cylinder go all the way through the region
// decomposition and the mesher. Every result is one valid conforming mesh with every line an edge chain;
// a refused region has a coded reason naming it, and on this smooth surface only a sliver of no area is.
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
    RC_ASSERT(rep.failure.rfind(fmt::format("region '{}' (id {})", r.name, r.id), 0) == 0U);
    // The one refusal that is true on this smooth cylinder: a sliver of no area between two lines that
    // overlap to within rounding.
    RC_ASSERT(rep.failure_code == MeshFailure::boundary_collapses);
    RC_ASSERT(r.area_mm2 < 1e-6);
  }
  const auto problems = testing::mesh_problems(m.mesh(), map, cylinder(), failed);
  RC_ASSERT(problems.empty());
}

RC_GTEST_PROP(MesherProperties, RandomLineSetsMeshValidlyInRotativeMode, ()) {
  check_mesh(*testing::lines_gen(5), ConstructionMode::rotative, *rc::gen::element(4.0, 8.0, 16.0));
}

RC_GTEST_PROP(MesherProperties, RandomLineSetsMeshValidlyIn2dMode, ()) {
  check_mesh(*testing::lines_gen(5), ConstructionMode::planar, *rc::gen::element(4.0, 8.0, 16.0));
}

// Cases the property found, kept as fixtures.

TEST(MesherCounterexamples, ALoopOfThreeLongEdgesInABandAroundTheCylinderMeshes) {
  // At 16 mm the loop gets three edges spanning almost half a turn. The band around it is triangulated in
  // the annulus chart, where such a chord runs straight through the middle and crossed the border's
  // chords; they are now halved until none crosses.
  LineSet set = testing::line_set({{"", "", true, {{-16, 3}, {-16, 3.5}, {-0.5, 0.5}}, {}}});
  set.defaults.target_edge_mm = 16.0;
  const RegionMap map = decompose_regions(set, &cylinder_grid(), &cylinder());
  const RegionMesher m(map, cylinder());
  for (const Region& r : map.regions) EXPECT_TRUE(m.reports()[std::size_t(r.id)].meshed) << r.name;
  const auto problems = testing::mesh_problems(m.mesh(), map, cylinder());
  EXPECT_TRUE(problems.empty()) << problems.front();
}

TEST(MesherCounterexamples, ASliverOfNoAreaIsRefusedAsSuchAndItsNeighboursShareAnEdge) {
  // The first line's end snaps onto the second, and its last piece then runs along one of the second's to
  // within rounding: the arrangement keeps a sliver of no area between them.
  LineSet set = testing::line_set({{"", "", false, {{-16, 0}, {-16, 2.5}, {-12.5, 0}}, {}},
                                   {"", "", false, {{1.5, 0}, {-12.5, 2}, {-16, 4.5}}, {}}});
  set.defaults.target_edge_mm = 16.0;
  const RegionMap map = decompose_regions(set, &cylinder_grid(), &cylinder());
  const RegionMesher m(map, cylinder());
  std::vector<int> failed;
  for (const Region& r : map.regions) {
    const RegionMeshReport& rep = m.reports()[std::size_t(r.id)];
    if (rep.meshed) continue;
    failed.push_back(r.id);
    EXPECT_LT(r.area_mm2, 1e-6);
    EXPECT_EQ(rep.failure_code, MeshFailure::boundary_collapses);
    EXPECT_EQ(rep.failure,
              fmt::format("region '{}' (id {}) has no area: two of its segments lie on each other "
                          "(lines that overlap to within rounding); there is nothing to mesh",
                          r.name, r.id));
  }
  EXPECT_EQ(failed.size(), 1U);
  const auto problems = testing::mesh_problems(m.mesh(), map, cylinder(), failed);
  EXPECT_TRUE(problems.empty()) << problems.front();
}

}  // namespace
}  // namespace scanmesh::meshing

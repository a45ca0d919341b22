// Property test: random line sets (line_gen.hpp) on a small cylinder go all the way through the region
// decomposition and the mesher. Every result is one valid conforming mesh with every line an edge chain;
// a refused region has a coded reason naming it, and on this smooth surface only a sliver of no area is.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <algorithm>
#include <initializer_list>
#include <numbers>

#include "meshing/line_gen.hpp"
#include "meshing/mesh_checks.hpp"
#include "meshing/region_checks.hpp"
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

TEST(MesherCounterexamples, APieceRunningAlongAnotherToWithinRoundingBecomesOneSharedEdge) {
  // The first line's end snaps onto the second, and its last piece then runs along one of the second's to
  // within rounding. The exact arrangement used to keep a sliver of no area between them; snap rounding
  // makes the two pieces one edge of both lines, so there is no sliver and every region meshes.
  LineSet set = testing::line_set({{"", "", false, {{-16, 0}, {-16, 2.5}, {-12.5, 0}}, {}},
                                   {"", "", false, {{1.5, 0}, {-12.5, 2}, {-16, 4.5}}, {}}});
  set.defaults.target_edge_mm = 16.0;
  const RegionMap map = decompose_regions(set, &cylinder_grid(), &cylinder());
  EXPECT_TRUE(std::any_of(map.segments.begin(), map.segments.end(), [](const Segment& s) {
    return s.lines == std::vector<int>{0, 1};
  }));
  for (const Region& r : map.regions) EXPECT_GT(r.area_mm2, 1.0) << r.name;
  const RegionMesher m(map, cylinder());
  for (const Region& r : map.regions) EXPECT_TRUE(m.reports()[std::size_t(r.id)].meshed) << r.name;
  const auto problems = testing::mesh_problems(m.mesh(), map, cylinder());
  EXPECT_TRUE(problems.empty()) << problems.front();
}

// At 4, 8 and 16 mm and in each mode given, every region of `lines` meshes into one valid conforming mesh
// (and the decomposition is consistent).
void expect_every_region_meshes(const std::vector<AnimationLine>& lines,
                                std::initializer_list<ConstructionMode> modes = {
                                    ConstructionMode::rotative}) {
  for (double edge : {4.0, 8.0, 16.0}) {
    for (ConstructionMode mode : modes) {
      LineSet set = testing::line_set(lines);
      set.defaults.target_edge_mm = edge;
      const RegionMap map = decompose_regions(set, &cylinder_grid(), &cylinder());
      EXPECT_EQ(testing::check_consistent(map), "") << edge;
      MesherOptions o;
      o.mode = mode;
      const RegionMesher m(map, cylinder(), o);
      for (const Region& r : map.regions)
        EXPECT_TRUE(m.reports()[std::size_t(r.id)].meshed) << edge << " " << r.name;
      const auto problems = testing::mesh_problems(m.mesh(), map, cylinder());
      EXPECT_TRUE(problems.empty()) << edge << ": " << problems.front();
    }
  }
}

// Found after snap rounding: a line that doubles back on itself in a hairpin, ending next to its own first
// piece. Placed independently, the nodes of the two strands cut across the tip and crossed; the chords
// that cut across polyline vertices now take them as nodes.
TEST(MesherCounterexamples, AHairpinWhoseEndSnapsOntoItselfMeshes) {
  expect_every_region_meshes({{"", "", false, {{-0.5, 5.5}, {-16, 0}, {5.5, 9}, {22, 9.5}, {-1, 9}}, {}}});
}

// A stroke whose end snaps onto a hairpin's returning strand leaves a wedge a few hundredths of a cell
// wide; its two long sides' chords met before the tip was a node.
TEST(MesherCounterexamples, AWedgeBetweenAHairpinsStrandsMeshes) {
  expect_every_region_meshes(
      {{"", "", false, {{-16, 7}, {-16, 0}}, {}}, {"", "", false, {{-8, 2.5}, {19.5, 10}, {7, 6.5}}, {}}});
}

// Three strokes through one point of the bottom row, one ending a tenth of a cell from another's vertex:
// the exact arrangement made endpoints a ten-millionth of a cell apart, whose nodes coincided.
TEST(MesherCounterexamples, EndpointsARoundingApartBecomeOne) {
  expect_every_region_meshes({{"", "", false, {{-15.5, 0}, {-16, 0}, {-13.5, 0.5}}, {}},
                              {"", "", false, {{-16, 2}, {-15, 0}, {-16, 3.5}, {-16, 4.5}}, {}}});
}

// A stroke ends a hundredth of a cell from another's junction, nearly along its last piece: a spike of
// half a degree beside the bottom row. In the annulus the long chord beside it bows past the stub's end,
// which turned the triangle between them inside out; the two chords' order around their node is now
// checked in both charts, and the long one is halved.
TEST(MesherCounterexamples, ASpikeBesideALongChordKeepsItsOrientationInTheAnnulus) {
  expect_every_region_meshes({{"", "", false, {{-12, 1.5}, {-16, 2}, {-16, 0}}, {}},
                              {"", "", false, {{-12.5, 3.5}, {-12.5, 3}, {-3, 6}}, {}}},
                             {ConstructionMode::rotative, ConstructionMode::planar});
}

}  // namespace
}  // namespace scanmesh::meshing

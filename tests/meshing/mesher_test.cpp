#include "scanmesh/meshing/mesher.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <numbers>
#include <set>

#include "construction_modes.hpp"
#include "meshing/mesh_checks.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/mesh_edit.hpp"
#include "scanmesh/meshing/mesh_measures.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::meshing {
namespace {

using testing::mesh_problems;

// A surface with its sampled grid and a line set drawn on it, decomposed.
struct Case {
  std::unique_ptr<Surface> surface;
  ScanGrid grid;
  LineSet lines;
  RegionMap map;
  Case(std::unique_ptr<Surface> s, LineSet l)
      : surface(std::move(s)),
        grid(static_cast<const AnalyticSurface&>(*surface).sample()),
        lines(std::move(l)),
        map(decompose_regions(lines, &grid, surface.get())) {}
  int region(const std::string& name) const {
    const Region* r = map.find_region(name);
    if (r == nullptr) throw std::runtime_error("no region " + name);
    return r->id;
  }
};

// A cylinder of radius r on an n_angle x n_height grid with square cells (so index space is the cylinder's
// development scaled by the cell size: nearly flat where r is large).
std::unique_ptr<Surface> square_cell_cylinder(double r, int n_angle, int n_height) {
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * r / n_angle;
  return std::make_unique<AnalyticSurface>(AnalyticSurface::cylinder(r, n_angle, n_height, m));
}

LineSet lines_on(int n_angle, int n_height, std::vector<AnimationLine> lines,
                 std::vector<RegionSettings> regions, double edge_mm) {
  LineSet s;
  s.n_angle = n_angle;
  s.n_height = n_height;
  s.lines = std::move(lines);
  s.regions = std::move(regions);
  s.defaults.target_edge_mm = edge_mm;
  return s;
}

RegionSettings named(Vec2 at, std::string name, std::optional<RegionRole> role = {}) {
  RegionSettings r;
  r.label = at;
  r.name = std::move(name);
  r.role = role;
  return r;
}

std::vector<int> triangles_of(const TriangleMesh& m, int region) {
  std::vector<int> ids;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    if (m.triangle_region[t] == region) ids.push_back(int(t));
  }
  return ids;
}

std::size_t interior_nodes(const TriangleMesh& m, int region) {
  std::size_t n = 0;
  for (const auto& o : m.node_origin) n += o.kind == NodeOrigin::Kind::interior && o.id == region;
  return n;
}

// V - E + F of one region's triangles.
long euler_characteristic(const TriangleMesh& m, int region) {
  std::set<int> nodes;
  std::set<std::pair<int, int>> edges;
  long faces = 0;
  for (int t : triangles_of(m, region)) {
    const auto& tr = m.triangles[std::size_t(t)];
    ++faces;
    for (int k = 0; k < 3; ++k) {
      nodes.insert(tr[std::size_t(k)]);
      edges.insert(std::minmax(tr[std::size_t(k)], tr[std::size_t((k + 1) % 3)]));
    }
  }
  return long(nodes.size()) - long(edges.size()) + faces;
}

// ---------------------------------------------------------------------------------------------------------
// Tiny regions with exact counts. A cylinder of radius 1000 mm on 1024 columns is flat to 1e-4 over these
// few cells, and its square cells make index space and 3D agree up to scale.

constexpr int kWide = 1024, kRows = 64;

// The front on its own: no refinement to the error bound and no sag cap on the boundary, which on this
// cylinder (flat to the eye, not to the default 0.5 mm bound over 60 mm triangles) would add nodes.
MesherOptions front_only() {
  MesherOptions o;
  o.refine_to_error_bound = false;
  o.boundary.follow_error_bound = false;
  return o;
}

Case hole_around(std::vector<Vec2> loop, double edge_mm) {
  return Case(square_cell_cylinder(1000.0, kWide, kRows),
              lines_on(kWide, kRows, {{"loop", "", true, std::move(loop), {}}},
                       {named({500, 5}, "outside", RegionRole::hole)}, edge_mm));
}

TEST(MesherTiny, SquareOfFourNodesGivesTwoTriangles) {
  const double cell = 2 * std::numbers::pi * 1000.0 / kWide;
  Case c = hole_around({{500, 20}, {510, 20}, {510, 30}, {500, 30}}, 10 * cell * 1.001);
  for (auto mode : {ConstructionMode::planar, ConstructionMode::rotative}) {
    MesherOptions o = front_only();
    o.mode = mode;
    o.collapse_short_edges = false;
    o.flip_edges = false;
    o.smoothing_iterations = 0;
    const RegionMesher m(c.map, *c.surface, o);
    const int inner = c.map.region_at_cell(505, 25);
    EXPECT_EQ(triangles_of(m.mesh(), inner).size(), 2U) << to_string(mode);
    EXPECT_EQ(interior_nodes(m.mesh(), inner), 0U);
    EXPECT_EQ(m.mesh().node_count(), 4U);
    EXPECT_TRUE(mesh_problems(m.mesh(), c.map, *c.surface).empty());
  }
}

TEST(MesherTiny, RegularHexagonGetsItsCentreAndSixEquilateralTriangles) {
  const double cell = 2 * std::numbers::pi * 1000.0 / kWide;
  const double s = 8.0, h = s * std::sqrt(3.0) / 2;
  const Vec2 o(500, 30);
  Case c = hole_around({o + Vec2(s, 0), o + Vec2(s / 2, h), o + Vec2(-s / 2, h), o + Vec2(-s, 0),
                        o + Vec2(-s / 2, -h), o + Vec2(s / 2, -h)},
                       s * cell * 1.001);
  MesherOptions opt = front_only();
  opt.mode = ConstructionMode::planar;
  opt.collapse_short_edges = false;
  opt.flip_edges = false;
  opt.smoothing_iterations = 0;
  const RegionMesher m(c.map, *c.surface, opt);
  const int inner = c.map.region_at_cell(500, 30);
  const auto tris = triangles_of(m.mesh(), inner);
  ASSERT_EQ(tris.size(), 6U);
  ASSERT_EQ(interior_nodes(m.mesh(), inner), 1U);
  const Vec2 centre = m.mesh().uv.back();
  // The ideal side is the target, 0.1 % over the boundary chord here: R stands that much higher.
  EXPECT_NEAR(centre.x(), o.x(), 1e-6);
  EXPECT_NEAR(centre.y(), o.y(), 0.02);
  EXPECT_GT(measure_quality(m.mesh(), tris).gamma_min, 0.999);
  EXPECT_EQ(m.reports()[std::size_t(inner)].chose_r, 1U);
  EXPECT_EQ(m.reports()[std::size_t(inner)].chose_s, 5U);
}

TEST(MesherTiny, RectangleOfThreeSquaresGetsOneNodeInside) {
  const double cell = 2 * std::numbers::pi * 1000.0 / kWide;
  // 3 x 1 squares of 6 cells: 8 boundary nodes. R over a long side would crowd the opposite side; over a
  // short side it fits: one node inside, and Euler's T = 2 I + B - 2 = 8.
  Case c = hole_around({{500, 20}, {518, 20}, {518, 26}, {500, 26}}, 6 * cell * 1.001);
  MesherOptions o = front_only();
  o.collapse_short_edges = false;
  o.flip_edges = false;
  o.smoothing_iterations = 0;
  for (std::uint64_t seed : {1, 2, 3}) {
    o.seed = seed;
    const RegionMesher m(c.map, *c.surface, o);
    const int inner = c.map.region_at_cell(509, 23);
    const std::size_t t = triangles_of(m.mesh(), inner).size(), i = interior_nodes(m.mesh(), inner);
    EXPECT_EQ(long(t), 2 * long(i) + 8 - 2) << "seed " << seed;
    EXPECT_LE(i, 2U);
    EXPECT_GT(measure_quality(m.mesh(), inner).gamma_min, 0.5);
  }
}

TEST(MesherTiny, EulerHoldsForADiscOfManyTriangles) {
  Case c = hole_around({{480, 10}, {560, 10}, {560, 54}, {480, 54}}, 12.0);
  for (auto mode : {ConstructionMode::planar, ConstructionMode::rotative}) {
    MesherOptions o;
    o.mode = mode;
    const RegionMesher m(c.map, *c.surface, o);
    const int inner = c.map.region_at_cell(520, 30);
    EXPECT_EQ(euler_characteristic(m.mesh(), inner), 1) << to_string(mode);
    EXPECT_GT(triangles_of(m.mesh(), inner).size(), 200U);
    EXPECT_TRUE(mesh_problems(m.mesh(), c.map, *c.surface).empty());
    const QualitySummary q = measure_quality(m.mesh(), inner);
    EXPECT_GT(q.gamma_mean, 0.95) << to_string(mode);
    EXPECT_GT(q.share_gamma_above_0_9, 0.9) << to_string(mode);
    EXPECT_GT(q.gamma_min, 0.3) << to_string(mode);
    EXPECT_GT(q.min_angle_deg, 15.0) << to_string(mode);
    EXPECT_GT(q.edge_conformance, 0.95) << to_string(mode);
  }
}

TEST(MesherTiny, StrokesBetweenTheSameTwoPointsKeepTheirSliver) {
  // Two strokes from the same point to the same point, a hair apart: at a coarse edge each would be one
  // chord, the same one, and the thin region between them would vanish. Each gets two edges instead, so
  // the sliver is meshed between them and both stay edge chains of the mesh.
  Case c(square_cell_cylinder(1000.0, kWide, kRows),
         lines_on(kWide, kRows,
                  {{"a", "", false, {{500, 20}, {520, 20}}, {}},
                   {"b", "", false, {{500, 20}, {510, 20.6}, {520, 20}}, {}}},
                  {named({510, 20.3}, "sliver")}, 200.0));
  const RegionMesher m(c.map, *c.surface, front_only());
  const auto& rep = m.reports()[std::size_t(c.region("sliver"))];
  EXPECT_TRUE(rep.meshed) << rep.failure;
  EXPECT_EQ(rep.failure_code, MeshFailure::none);
  EXPECT_EQ(triangles_of(m.mesh(), c.region("sliver")).size(), 2U);
  for (std::size_t s = 0; s < c.map.segments.size(); ++s) {
    const Segment& seg = c.map.segments[s];
    if (seg.start != seg.end &&
        (seg.left_region == c.region("sliver") || seg.right_region == c.region("sliver"))) {
      EXPECT_EQ(m.boundary().segments[s].uv.size(), 3U) << "segment " << s;
    }
  }
  const auto problems = mesh_problems(m.mesh(), c.map, *c.surface, {});
  EXPECT_TRUE(problems.empty()) << problems.front();
}

// The directed edges of a region's triangles.
std::set<std::pair<int, int>> directed_edges(const TriangleMesh& m, int region) {
  std::set<std::pair<int, int>> out;
  for (int t : triangles_of(m, region)) {
    const auto& tr = m.triangles[std::size_t(t)];
    for (int k = 0; k < 3; ++k) out.insert({tr[std::size_t(k)], tr[std::size_t((k + 1) % 3)]});
  }
  return out;
}

TEST(MesherTiny, InternalSegmentsAreEdgeChainsWithTheRegionOnBothSides) {
  // A crease drawn inside a region, touching nothing (the paper's internal segment), and a line from the
  // region's boundary that ends inside it.
  Case c(square_cell_cylinder(1000.0, kWide, kRows),
         lines_on(kWide, kRows,
                  {{"loop", "", true, {{480, 10}, {560, 10}, {560, 54}, {480, 54}}, {}},
                   {"crease", "", false, {{500, 34}, {520, 38}, {540, 34}}, {}},
                   {"dangling", "", false, {{480, 20}, {500, 22}}, {}}},
                  {named({500, 5}, "outside", RegionRole::hole), named({520, 48}, "patch")}, 12.0));
  const int patch = c.region("patch");
  ASSERT_EQ(c.map.regions[std::size_t(patch)].internal_segments.size(), 2U);
  for (auto mode : {ConstructionMode::planar, ConstructionMode::rotative}) {
    MesherOptions o;
    o.mode = mode;
    const RegionMesher m(c.map, *c.surface, o);
    const auto& rep = m.reports()[std::size_t(patch)];
    ASSERT_TRUE(rep.meshed) << to_string(mode) << ": " << rep.failure;
    EXPECT_TRUE(mesh_problems(m.mesh(), c.map, *c.surface).empty()) << to_string(mode);
    // Still a disc: the segments are edges inside it, not cuts.
    EXPECT_EQ(euler_characteristic(m.mesh(), patch), 1) << to_string(mode);
    const auto edges = directed_edges(m.mesh(), patch);
    for (int s : c.map.regions[std::size_t(patch)].internal_segments) {
      const auto& chain = m.mesh().segment_nodes[std::size_t(s)];
      ASSERT_GE(chain.size(), 3U) << "segment " << s;
      for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
        EXPECT_TRUE(edges.count({chain[i], chain[i + 1]}) && edges.count({chain[i + 1], chain[i]}))
            << to_string(mode) << ": segment " << s << " edge " << i << " lacks a triangle on one side";
      }
    }
    const QualitySummary q = measure_quality(m.mesh(), patch);
    EXPECT_GT(q.gamma_mean, 0.9) << to_string(mode);
    EXPECT_GT(q.min_angle_deg, 10.0) << to_string(mode);
  }
}

TEST(MesherTiny, LoopShorterThanThreeEdgesGetsThreeNodes) {
  // A loop about 58 mm round at a 60 mm edge: one edge from its endpoint back to itself would enclose
  // nothing (and once crashed the triangulation); it gets the three edges a triangle needs.
  std::vector<Vec2> loop;
  for (int k = 0; k < 8; ++k) {
    const double t = 2 * std::numbers::pi * k / 8;
    loop.emplace_back(500 + 1.5 * std::cos(t), 30 + 1.5 * std::sin(t));
  }
  for (auto role : {RegionRole::mesh, RegionRole::hole}) {
    Case c(square_cell_cylinder(1000.0, kWide, kRows),
           lines_on(kWide, kRows, {{"dot", "", true, loop, {}}},
                    {named({500, 30}, "dot", role), named({200, 30}, "skin")}, 60.0));
    const RegionMesher m(c.map, *c.surface, front_only());
    const int dot = c.region("dot"), skin = c.region("skin");
    ASSERT_EQ(c.map.regions[std::size_t(dot)].boundaries.size(), 1U);
    const int s = c.map.regions[std::size_t(dot)].boundaries[0].uses[0].segment;
    EXPECT_EQ(m.boundary().segments[std::size_t(s)].uv.size(), 4U);
    EXPECT_TRUE(m.reports()[std::size_t(skin)].meshed) << m.reports()[std::size_t(skin)].failure;
    if (role == RegionRole::mesh) {
      EXPECT_TRUE(m.reports()[std::size_t(dot)].meshed) << m.reports()[std::size_t(dot)].failure;
      EXPECT_EQ(triangles_of(m.mesh(), dot).size(), 1U);
    }
    EXPECT_TRUE(mesh_problems(m.mesh(), c.map, *c.surface).empty());
  }
}

// A line drawn once round the cylinder from two points, u 0 and u = the period: both ends are one point on
// the surface, so the sketched curve is measured along its (u, v) length, not its chord.
TEST(MesherTiny, AFullTurnLineOfTwoPointsConformsToItsEdges) {
  Case c(square_cell_cylinder(1000.0, kWide, kRows),
         lines_on(kWide, kRows, {{"round", "", false, {{0, 32}, {double(kWide), 32}}, {}}}, {}, 60.0));
  const RegionMesher m(c.map, *c.surface, front_only());
  EXPECT_TRUE(mesh_problems(m.mesh(), c.map, *c.surface).empty());
  EXPECT_LT(line_conformance_mm(m.mesh(), c.map, *c.surface, 1.0), 1.0);
}

TEST(MesherTiny, InterfaceRegionIsMeshedOnItsInitializedNodes) {
  Case c(square_cell_cylinder(1000.0, kWide, kRows),
         lines_on(kWide, kRows, {{"loop", "", true, {{480, 10}, {520, 10}, {520, 50}, {480, 50}}, {}}},
                  {named({500, 30}, "seam-patch", RegionRole::interface),
                   named({10, 5}, "outside", RegionRole::hole)},
                  15.0));
  const RegionMesher m(c.map, *c.surface);
  const int id = c.region("seam-patch");
  EXPECT_TRUE(m.reports()[std::size_t(id)].meshed);
  EXPECT_GT(triangles_of(m.mesh(), id).size(), 20U);
  EXPECT_EQ(euler_characteristic(m.mesh(), id), 1);
  for (std::size_t s = 0; s < c.map.segments.size(); ++s) {
    const auto& chain = m.mesh().segment_nodes[s];
    ASSERT_EQ(chain.size(), m.boundary().segments[s].xyz.size());
    for (std::size_t i = 0; i < chain.size(); ++i)
      EXPECT_EQ(m.mesh().xyz[std::size_t(chain[i])], m.boundary().segments[s].xyz[i]);
  }
}

// ---------------------------------------------------------------------------------------------------------
// The Figure 5 rule and the front's components.

TEST(Figure5, TakesSOnlyWhereRWouldBe) {
  const Vec3 a(0, 0, 0), b(1, 0, 0), r(0.5, std::sqrt(3.0) / 2, 0);
  const double h = r.y();
  auto at = [&](double off, double height) { return Vec3(0.5 + off, height, 0); };
  EXPECT_TRUE(figure5_prefers_s(a, b, r, at(0, h), 0.8, 0.4));
  EXPECT_TRUE(figure5_prefers_s(a, b, r, at(0, 0.8 * h), 0.8, 0.4));    // lowest of the band
  EXPECT_FALSE(figure5_prefers_s(a, b, r, at(0, 0.79 * h), 0.8, 0.4));  // too low: a flat triangle
  EXPECT_TRUE(figure5_prefers_s(a, b, r, at(0, 1.25 * h), 0.8, 0.4));   // highest of the band
  EXPECT_FALSE(figure5_prefers_s(a, b, r, at(0, 1.26 * h), 0.8, 0.4));  // too high: a tall triangle
  EXPECT_TRUE(figure5_prefers_s(a, b, r, at(0.4, h), 0.8, 0.4));        // 0.4 |AB| off the bisector
  EXPECT_FALSE(figure5_prefers_s(a, b, r, at(-0.41, h), 0.8, 0.4));
  // In 3D the offset counts out of the plane too.
  EXPECT_FALSE(figure5_prefers_s(a, b, r, Vec3(0.5, h, 0.41), 0.8, 0.4));
  EXPECT_TRUE(figure5_prefers_s(a, b, r, Vec3(0.5, h, 0.39), 0.8, 0.4));
}

// The third outcome, S_c: on the bisector, S at height h gives S_c at (h^2 - 1/4) / 2h with circumradius
// (h^2 + 1/4) / 2h. It is taken from h = 1.547 (S_c's height reaches 0.8 of R's) to h = 2.396 (its radius
// reaches 1.25 of R's side), and never for S on the line through A-B.
TEST(Figure5, TakesTheCircumcentreWhereItsTriangleIsNearlyTheIdealOne) {
  const Vec3 a(0, 0, 0), b(1, 0, 0), r(0.5, std::sqrt(3.0) / 2, 0);
  auto above = [&](double height) { return Vec3(0.5, height, 0); };
  const auto c = figure5_circumcentre(a, b, r, above(1.6), 0.8);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->x(), 0.5, 1e-12);
  EXPECT_NEAR(c->y(), (1.6 * 1.6 - 0.25) / 3.2, 1e-12);
  EXPECT_NEAR((*c - a).norm(), (*c - above(1.6)).norm(), 1e-12);
  EXPECT_FALSE(figure5_circumcentre(a, b, r, above(1.54), 0.8));  // S_c too low: a flat triangle
  EXPECT_TRUE(figure5_circumcentre(a, b, r, above(1.55), 0.8));
  EXPECT_TRUE(figure5_circumcentre(a, b, r, above(2.39), 0.8));
  EXPECT_FALSE(figure5_circumcentre(a, b, r, above(2.40), 0.8));       // too large a triangle
  EXPECT_TRUE(figure5_circumcentre(a, b, r, Vec3(1.5, 0.5, 0), 0.8));  // off to the side: S_c at (0.5, 1)
  EXPECT_FALSE(figure5_circumcentre(a, b, r, Vec3(2.0, 0.5, 0), 0.8));
  EXPECT_FALSE(figure5_circumcentre(a, b, r, Vec3(2.0, 0, 0), 0.8));  // collinear with A-B
}

// ---------------------------------------------------------------------------------------------------------
// The head: every region meshed into one conforming mesh.

struct Head {
  ScanGrid scan;
  LineSet lines;
  GridSurface surface;
  RegionMap map;
  Head()
      : scan(sim::ideal_scan(sim::make_head_figure(), {})),
        lines(sim::head_default_lines({}, scan.metadata(), scan.n_angle(), scan.n_height())),
        surface(scan),
        map(decompose_regions(lines, &scan, &surface)) {}
  int region(const std::string& name) const { return map.find_region(name)->id; }
};

const Head& head() {
  static const Head h;
  return h;
}

TEST(MesherHead, BothModesGiveOneConformingMesh) {
  const Head& h = head();
  for (auto mode : {ConstructionMode::planar, ConstructionMode::rotative}) {
    // The front's own mesh (the 10-30k triangles); refinement to the error bounds is tested below.
    MesherOptions o;
    o.refine_to_error_bound = false;
    o.mode = mode;
    o.trace_front = true;
    const RegionMesher m(h.map, h.surface, o);
    const TriangleMesh& mesh = m.mesh();
    const auto problems = mesh_problems(mesh, h.map, h.surface, {}, false);
    EXPECT_TRUE(problems.empty()) << to_string(mode) << ": " << problems.size() << " problems, first "
                                  << (problems.empty() ? "" : problems.front());
    if (mode == ConstructionMode::rotative) {
      // Facing into the surface happens only where the scan itself steps (the occluded underside of the
      // nose, behind the ears), and rarely: 28 of 10,099 triangles, 5 outside the nose and the ears.
      std::size_t inward = 0, inward_elsewhere = 0;
      for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        if (testing::faces_outward(mesh, h.surface, t)) continue;
        ++inward;
        const std::string& name = h.map.regions[std::size_t(mesh.triangle_region[t])].name;
        inward_elsewhere += name != "nose" && name != "ear-left" && name != "ear-right";
      }
      EXPECT_LT(double(inward), 0.01 * double(mesh.triangle_count()));
      EXPECT_LT(double(inward_elsewhere), 0.001 * double(mesh.triangle_count()));
    }
    EXPECT_GT(mesh.triangle_count(), 5000U);
    EXPECT_LT(mesh.triangle_count(), 30000U);
    std::size_t split = 0;
    for (const Region& r : h.map.regions) {
      const auto& rep = m.reports()[std::size_t(r.id)];
      const bool meshed = !r.is_void && r.role != RegionRole::hole;
      EXPECT_EQ(rep.meshed, meshed) << r.name << ": " << rep.failure;
      EXPECT_TRUE(rep.failure.empty()) << rep.failure;
      if (!meshed) {
        EXPECT_TRUE(triangles_of(mesh, r.id).empty());
        continue;
      }
      EXPECT_EQ(rep.triangles, triangles_of(mesh, r.id).size());
      // One triangle a step, less the two each collapse of a short edge removes.
      EXPECT_EQ(rep.chose_r + rep.chose_s, rep.steps);
      EXPECT_EQ(rep.steps - 2 * rep.collapses, rep.triangles);
      // A region with k boundary cycles is a sphere with k discs cut out: V - E + F = 2 - k.
      EXPECT_EQ(euler_characteristic(mesh, r.id), 2 - long(r.boundaries.size())) << r.name;
      split += rep.max_front_parts > r.boundaries.size();
    }
    EXPECT_GT(split, 0U) << "no front ever split into parts";
    // Every animation line is a chain of mesh edges carrying its line id.
    std::map<std::pair<int, int>, int> line_of;
    for (const MeshEdge& e : mesh.edges) line_of[{e.a, e.b}] = e.line;
    for (std::size_t s = 0; s < h.map.segments.size(); ++s) {
      const Segment& seg = h.map.segments[s];
      if (seg.kind != SegmentKind::line || mesh.segment_nodes[s].empty()) continue;
      const auto& chain = mesh.segment_nodes[s];
      for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
        EXPECT_EQ(line_of[std::minmax(chain[i], chain[i + 1])], seg.lines.front());
      }
    }
    // Each triangle's region is the region its centroid lies in (but for a few along curved lines, where
    // the chord cuts the corner). A void's contour runs along samples and the void holds them, so a
    // triangle beside it whose centroid rounds onto one agrees too.
    std::size_t agree = 0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tr = mesh.triangles[t];
      const double ref = mesh.uv[std::size_t(tr[0])].x();
      const Vec2 c = (mesh.uv_near(tr[0], ref) + mesh.uv_near(tr[1], ref) + mesh.uv_near(tr[2], ref)) / 3.0;
      const int iu = int(std::lround(c.x())) % h.map.n_angle, iv = int(std::lround(c.y()));
      const int at = h.map.region_at_cell(iu, iv);
      agree += at == mesh.triangle_region[t] || (at >= 0 && h.map.regions[std::size_t(at)].is_void);
    }
    EXPECT_GT(double(agree) / double(mesh.triangle_count()), 0.97) << to_string(mode);
  }
}

TEST(MesherHead, BoundaryNodesAreTheInitializedOnesExactly) {
  const Head& h = head();
  const RegionMesher m(h.map, h.surface);
  const BoundaryNodes& b = m.boundary();
  for (std::size_t s = 0; s < h.map.segments.size(); ++s) {
    const auto& chain = m.mesh().segment_nodes[s];
    ASSERT_EQ(chain.size(), b.segments[s].uv.size()) << "segment " << s;
    for (std::size_t i = 0; i < chain.size(); ++i) {
      EXPECT_EQ(m.mesh().xyz[std::size_t(chain[i])], b.segments[s].xyz[i]);
    }
  }
}

TEST(MesherHead, SameSeedGivesTheSameMeshBitForBit) {
  const Head& h = head();
  MesherOptions o;
  o.seed = 7;
  const RegionMesher a(h.map, h.surface, o), b(h.map, h.surface, o);
  EXPECT_EQ(a.mesh().uv, b.mesh().uv);
  EXPECT_EQ(a.mesh().xyz, b.mesh().xyz);
  EXPECT_EQ(a.mesh().triangles, b.mesh().triangles);
  o.seed = 8;
  const RegionMesher c(h.map, h.surface, o);
  EXPECT_NE(a.mesh().triangles, c.mesh().triangles);
  EXPECT_TRUE(mesh_problems(c.mesh(), h.map, h.surface, {}, false).empty());
}

TEST(MesherHead, RemeshingOneRegionLeavesEveryOtherBitIdentical) {
  const Head& h = head();
  RegionMesher m(h.map, h.surface);
  std::vector<std::vector<std::array<Vec2, 3>>> before;
  for (const Region& r : h.map.regions) before.push_back(m.region_triangles(r.id));
  const int chin = h.region("chin");
  RegionPlan plan = m.plan(chin);
  plan.seed += 1;
  m.remesh_region(chin, plan);
  EXPECT_NE(m.region_triangles(chin), before[std::size_t(chin)]);
  const std::size_t coarse = m.reports()[std::size_t(chin)].triangles;
  plan.target_edge_mm = 2.0;  // from 4: inside the region only, the boundary keeps its nodes
  const auto& rep = m.remesh_region(chin, plan);
  EXPECT_TRUE(rep.meshed) << rep.failure;
  EXPECT_GT(rep.triangles, coarse * 2);
  for (const Region& r : h.map.regions) {
    if (r.id != chin) {
      EXPECT_EQ(m.region_triangles(r.id), before[std::size_t(r.id)]) << r.name;
    }
  }
  EXPECT_TRUE(mesh_problems(m.mesh(), h.map, h.surface, {}, false).empty());
}

TEST(MesherHead, ModesMixPerRegion) {
  const Head& h = head();
  MesherOptions o;
  o.mode = ConstructionMode::planar;
  const RegionMesher flat(h.map, h.surface, o);
  o.mode = ConstructionMode::rotative;
  const int chin = h.region("chin");
  o.plans[chin] = flat.plan(chin);  // the chin in 2d, everything else rotative
  const RegionMesher mixed(h.map, h.surface, o);
  EXPECT_EQ(mixed.reports()[std::size_t(chin)].plan.mode, ConstructionMode::planar);
  EXPECT_EQ(mixed.reports()[std::size_t(h.region("nose"))].plan.mode, ConstructionMode::rotative);
  // Regions are meshed on their own: the chin is the 2d mesher's chin exactly.
  EXPECT_EQ(mixed.region_triangles(chin), flat.region_triangles(chin));
  EXPECT_TRUE(mesh_problems(mixed.mesh(), h.map, h.surface, {}, false).empty());
}

TEST(MesherHead, MovedNodesStayOnTheSurfaceAndLineNodesOnTheirLine) {
  const Head& h = head();
  const RegionMesher m(h.map, h.surface);
  TriangleMesh mesh = m.mesh();
  const int forehead = h.region("forehead");
  int interior = -1, on_line = -1;
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    const NodeOrigin& o = mesh.node_origin[i];
    if (interior < 0 && o.kind == NodeOrigin::Kind::interior && o.id == forehead) interior = int(i);
    if (on_line < 0 && o.kind == NodeOrigin::Kind::segment &&
        h.map.segments[std::size_t(o.id)].kind == SegmentKind::line)
      on_line = int(i);
  }
  ASSERT_GE(interior, 0);
  ASSERT_GE(on_line, 0);
  const Vec2 to = mesh.uv[std::size_t(interior)] + Vec2(0.3, -0.2);
  const MoveResult moved = move_node(mesh, h.map, h.surface, interior, to);
  ASSERT_TRUE(moved.moved) << moved.reason;
  EXPECT_LT(std::abs(*h.surface.radial_offset(mesh.xyz[std::size_t(interior)])), 1e-9);
  EXPECT_TRUE(mesh_problems(mesh, h.map, h.surface, {}, false).empty());
  // Far away it would fold its triangles: refused, nothing changed.
  const TriangleMesh before = mesh;
  const MoveResult refused = move_node(mesh, h.map, h.surface, interior, to + Vec2(40, 0));
  EXPECT_FALSE(refused.moved);
  EXPECT_NE(refused.reason.find(fmt::format("node {}", interior)), std::string::npos) << refused.reason;
  EXPECT_EQ(mesh.uv, before.uv);
  // A line node pulled off its line lands back on the line's polyline.
  const Segment& seg = h.map.segments[std::size_t(mesh.node_origin[std::size_t(on_line)].id)];
  const MoveResult slid =
      move_node(mesh, h.map, h.surface, on_line, mesh.uv[std::size_t(on_line)] + Vec2(0.2, 0.3));
  if (slid.moved) {
    double best = 1e9;
    for (std::size_t i = 0; i + 1 < seg.points.size(); ++i) {
      const Vec2 a = seg.points[i], b = seg.points[i + 1];
      Vec2 p = slid.uv;
      p.x() += std::round((a.x() - p.x()) / h.map.n_angle) * h.map.n_angle;
      const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      best = std::min(best, (a + t * (b - a) - p).norm());
    }
    EXPECT_LT(best, 1e-9);
  } else {
    EXPECT_FALSE(slid.reason.empty());
  }
}

TEST(MesherHead, RemeshRefusesHolesAndBadEdgeLengths) {
  const Head& h = head();
  RegionMesher m(h.map, h.surface);
  try {
    m.remesh_region(h.region("mouth"), m.plan(h.region("mouth")));
    FAIL() << "a hole was remeshed";
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(e.what(), "region 'mouth' is a hole: it is not meshed");
  }
  RegionPlan plan = m.plan(h.region("nose"));
  plan.target_edge_mm = 0;
  try {
    m.remesh_region(h.region("nose"), plan);
    FAIL() << "a zero edge length was taken";
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(e.what(), "region 'nose': edge length must be positive (got 0)");
  }
}

// The paper's result: the rotative construction is clearly better than 2d where the surface is steep.
TEST(MesherHead, RotativeBeatsPlanarOnTheNoseAndChin) {
  const Head& h = head();
  MesherOptions o;  // the paper's method as it is: no clean-up after the front
  o.collapse_short_edges = false;
  o.flip_edges = false;
  o.smoothing_iterations = 0;
  o.mode = ConstructionMode::planar;
  const RegionMesher flat(h.map, h.surface, o);
  o.mode = ConstructionMode::rotative;
  const RegionMesher rot(h.map, h.surface, o);
  for (const char* name : {"nose", "chin"}) {
    const QualitySummary a = measure_quality(flat.mesh(), h.region(name));
    const QualitySummary b = measure_quality(rot.mesh(), h.region(name));
    EXPECT_GT(b.gamma_mean, a.gamma_mean + 0.1) << name;
    EXPECT_GT(b.share_gamma_above_0_9, a.share_gamma_above_0_9 + 0.2) << name;
    EXPECT_GT(b.edge_conformance, a.edge_conformance) << name;
  }
}

// ---------------------------------------------------------------------------------------------------------
// A steep analytic ridge (flanks at up to ~66 degrees to the cylinder) and the seam.

std::unique_ptr<Surface> ridge(int n_angle, int n_height) {
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * 100.0 / n_angle;
  RadialFunction f;
  f.eval = [](double theta, double) -> std::optional<std::array<double, 6>> {
    constexpr double kAmp = 40.0, kSigma = 0.06;
    double d = std::remainder(theta - std::numbers::pi, 2 * std::numbers::pi);
    const double g = std::exp(-d * d / (2 * kSigma * kSigma));
    const double s2 = kSigma * kSigma;
    return std::array<double, 6>{
        100.0 + kAmp * g, -kAmp * g * d / s2, 0.0, kAmp * g * (d * d / (s2 * s2) - 1.0 / s2), 0.0, 0.0};
  };
  return std::make_unique<AnalyticSurface>(std::move(f), n_angle, n_height, m);
}

TEST(MesherSteep, RotativeBeatsPlanarOnASteepRidge) {
  constexpr int kN = 256;
  Case c(ridge(kN, 128),
         lines_on(kN, 128, {{"box", "", true, {{98, 20}, {158, 20}, {158, 108}, {98, 108}}, {}}},
                  {named({128, 64}, "ridge"), named({10, 64}, "rest", RegionRole::hole)}, 4.0));
  MesherOptions o;
  o.collapse_short_edges = false;
  o.flip_edges = false;
  o.smoothing_iterations = 0;
  // The constructions' fronts are compared here, not refinement's choice of chart: without the clean-up
  // the rotative front is 2.87 mm from this ridge, and the conformal chart's (0.48 mm, gamma mean 0.940
  // against 0.986) would go on instead. With the clean-up neither is preferred (1.42 mm both).
  o.conformal_chart = false;
  o.mode = ConstructionMode::planar;
  const RegionMesher flat(*&c.map, *c.surface, o);
  o.mode = ConstructionMode::rotative;
  const RegionMesher rot(c.map, *c.surface, o);
  const int id = c.region("ridge");
  const QualitySummary a = measure_quality(flat.mesh(), id), b = measure_quality(rot.mesh(), id);
  EXPECT_TRUE(mesh_problems(flat.mesh(), c.map, *c.surface, {}, false).empty());
  for (const auto& pr : mesh_problems(rot.mesh(), c.map, *c.surface)) ADD_FAILURE() << pr;
  EXPECT_GT(b.gamma_mean, a.gamma_mean + 0.1);
  EXPECT_GT(b.share_gamma_above_0_9, 2 * a.share_gamma_above_0_9);
  EXPECT_GT(b.edge_conformance, a.edge_conformance + 0.2);
}

// A box region on a cylinder of radius 100 mm whose index cells are 2.5 : 1 on the surface (a u step of
// 2.45 mm, a v step of 1 mm), as a scan's often are.
Case oblong_cell_patch() {
  constexpr int kN = 256, kH = 160;
  GridMetadata m;
  m.height_step_mm = 1.0;
  return Case(std::make_unique<AnalyticSurface>(AnalyticSurface::cylinder(100.0, kN, kH, m)),
              lines_on(kN, kH, {{"box", "", true, {{60, 20}, {160, 20}, {160, 140}, {60, 140}}, {}}},
                       {named({100, 80}, "patch"), named({10, 80}, "rest", RegionRole::hole)}, 6.0));
}

// On oblong cells, with the chart's v scaled by the surface's metric the CDT's S are the surface's Delaunay
// neighbours, and the front's triangles are better shaped than in the index-space chart.
TEST(MesherChart, TheMetricChartShapesTrianglesBetterOnOblongCells) {
  const Case c = oblong_cell_patch();
  MesherOptions o = front_only();
  o.collapse_short_edges = false;
  o.flip_edges = false;
  o.smoothing_iterations = 0;
  o.metric_chart = false;
  const RegionMesher index_chart(c.map, *c.surface, o);
  o.metric_chart = true;
  const RegionMesher metric_chart(c.map, *c.surface, o);
  const int id = c.region("patch");
  const QualitySummary a = measure_quality(index_chart.mesh(), id);
  const QualitySummary b = measure_quality(metric_chart.mesh(), id);
  EXPECT_TRUE(mesh_problems(index_chart.mesh(), c.map, *c.surface).empty());
  EXPECT_TRUE(mesh_problems(metric_chart.mesh(), c.map, *c.surface).empty());
  std::cout << "index chart: gamma " << a.gamma_mean << ", " << a.share_gamma_above_0_9
            << " above 0.9; metric: " << b.gamma_mean << ", " << b.share_gamma_above_0_9 << "\n";
  EXPECT_GT(b.gamma_mean, a.gamma_mean + 0.01);
  EXPECT_GT(b.share_gamma_above_0_9, a.share_gamma_above_0_9 + 0.02);
}

// A 128 x 96 grid of rings stacked along the axis, each row's radius given by `radius_of_row`, with cells
// square on a 60 mm ring: the ledges of the chart tests.
ScanGrid ledge_grid(const std::function<float(int)>& radius_of_row) {
  constexpr int kN = 128, kH = 96;
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * 60.0 / kN;
  ScanGrid grid(kN, kH, m);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kN; ++u) grid.set_radius(u, v, radius_of_row(v));
  }
  return grid;
}

// A ledge along the rows, as under a jaw: a cylinder of 60 mm whose radius steps to 30 mm between rows 47
// and 48, so one row's sliver of index space holds 30 mm of surface. Meshed with no lines, as one band. In
// the scaled chart the ledge is that sliver, the front's R over it die and its triangles span it; in the
// arc chart it is as deep as on the surface, the front puts nodes on it and its triangles are shaped as
// elsewhere.
TEST(MesherChart, TheArcChartPutsNodesOnALedgeAlongTheRows) {
  constexpr int kN = 128, kH = 96;
  const ScanGrid grid = ledge_grid([](int v) { return v < 48 ? 60.0F : 30.0F; });
  const GridSurface surface(grid);
  const RegionMap map = decompose_regions(lines_on(kN, kH, {}, {}, 6.0), &grid, &surface);
  MesherOptions o = front_only();
  o.arc_chart = false;
  const RegionMesher scaled(map, surface, o);
  o.arc_chart = true;
  const RegionMesher arc(map, surface, o);
  const auto on_ledge = [](const TriangleMesh& mesh) {
    std::size_t n = 0;
    for (const Vec2& uv : mesh.uv) n += uv.y() > 47.1 && uv.y() < 47.9 ? 1 : 0;
    return n;
  };
  for (const RegionMeshReport& rep : arc.reports()) EXPECT_TRUE(rep.failure.empty()) << rep.failure;
  for (const std::string& p : mesh_problems(arc.mesh(), map, surface)) ADD_FAILURE() << p;
  // The scaled chart's front also leaves triangles facing into the surface over the ledge (4 on this
  // fixture), which the clean-up does not undo.
  const std::size_t scaled_problems = mesh_problems(scaled.mesh(), map, surface).size();
  const QualitySummary a = measure_quality(scaled.mesh(), -1);
  const QualitySummary b = measure_quality(arc.mesh(), -1);
  std::cout << "scaled chart: gamma " << a.gamma_mean << ", " << a.share_gamma_above_0_9 << " above 0.9, "
            << on_ledge(scaled.mesh()) << " nodes on the ledge; arc chart: " << b.gamma_mean << ", "
            << b.share_gamma_above_0_9 << ", " << on_ledge(arc.mesh())
            << "; problems of the scaled chart's mesh: " << scaled_problems << "\n";
  EXPECT_GT(on_ledge(arc.mesh()), on_ledge(scaled.mesh()) * 5 / 4);
  EXPECT_GT(b.gamma_mean, a.gamma_mean + 0.05);
  EXPECT_GT(b.share_gamma_above_0_9, a.share_gamma_above_0_9 + 0.05);
}

// Two rings around a cylinder of 60 mm 0.3 rows apart: the band between them holds no cell's centre. Its
// area is its boundary's own (0.3 rows of a 2 pi 60 mm circumference, the rows 2 pi 60 / 128 mm high), not
// 0 (which warned that it covers 0.0 mm^2, and would have refused it as lines lying on each other had its
// boundary collapsed); the band is meshed like any other.
TEST(MesherFailures, ABandNarrowerThanACellHasItsArea) {
  constexpr int kN = 128, kH = 64;
  Case c(square_cell_cylinder(60.0, kN, kH),
         lines_on(kN, kH,
                  {{"low", "", false, {{0, 30.1}, {64, 30.1}, {128, 30.1}}, {}},
                   {"high", "", false, {{0, 30.4}, {64, 30.4}, {128, 30.4}}, {}}},
                  {named({10, 30.25}, "band")}, 6.0));
  const int id = c.region("band");
  const double circumference = 2 * std::numbers::pi * 60.0, row = circumference / kN;
  EXPECT_NEAR(c.map.regions[std::size_t(id)].area_mm2, 0.3 * row * circumference,
              0.01 * 0.3 * row * circumference);
  for (const Diagnostic& d : c.map.diagnostics) {
    EXPECT_NE(d.code, Diagnostic::Code::small_region) << d.message;  // 333 mm^2 hold 21 of its triangles
  }
  const RegionMesher m(c.map, *c.surface, front_only());
  for (const Region& r : c.map.regions) {
    if (r.meshed()) {
      EXPECT_TRUE(m.reports()[std::size_t(r.id)].meshed) << r.name;
    }
  }
  for (const std::string& p : mesh_problems(m.mesh(), c.map, *c.surface)) ADD_FAILURE() << p;
}

// A 128 x 96 grid of the radius `radius_of(u, v)`, its rows as high as a column of a 40 mm cylinder is wide.
ScanGrid radius_grid(const std::function<float(int, int)>& radius_of) {
  constexpr int kN = 128, kH = 96;
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * 40.0 / kN;
  ScanGrid grid(kN, kH, m);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kN; ++u) grid.set_radius(u, v, radius_of(u, v));
  }
  return grid;
}

// A wall across the columns, as an ear's rim: a cylinder of 40 mm with a block of 60 mm over columns 48-79,
// so each of its sides is 20 mm of surface in one column of index space, which the scaled chart leaves a
// sliver and the arc chart (which stretches the columns only) too. One region inside a loop around the
// block, with a bound of 0.5 mm and no refinement round. Its first mesh is far over the bound (11.6 mm, where
// the loop crosses the walls); the conformal chart's, whose circles are the surface's on the walls too,
// comes to 7.8 mm with better triangles (gamma mean 0.932 -> 0.944), and goes on.
TEST(MesherChart, TheConformalChartFollowsAWallAcrossTheColumnsCloser) {
  constexpr int kN = 128, kH = 96;
  const ScanGrid grid = radius_grid([](int u, int) { return u >= 48 && u < 80 ? 60.0F : 40.0F; });
  const GridSurface surface(grid);
  RegionSettings block = named({64, 48}, "block");
  block.max_error_mm = 0.5;
  const RegionMap map =
      decompose_regions(lines_on(kN, kH, {{"loop", "", true, {{32, 16}, {96, 16}, {96, 80}, {32, 80}}, {}}},
                                 {block, named({5, 5}, "outside", RegionRole::hole)}, 6.0),
                        &grid, &surface);
  int id = -1;
  for (const Region& r : map.regions) id = r.name == "block" ? r.id : id;
  ASSERT_GE(id, 0);
  MesherOptions o;
  o.max_refinements = 0;  // the comparison of charts alone: no round shrinks the triangles afterwards
  o.conformal_chart = false;
  const RegionMesher without(map, surface, o);
  o.conformal_chart = true;
  const RegionMesher with(map, surface, o);
  const RegionMeshReport& a = without.reports()[std::size_t(id)];
  const RegionMeshReport& b = with.reports()[std::size_t(id)];
  ASSERT_TRUE(a.meshed && b.meshed) << a.failure << b.failure;
  for (const std::string& p : mesh_problems(with.mesh(), map, surface)) ADD_FAILURE() << p;
  const QualitySummary qa = measure_quality(without.mesh(), id);
  const QualitySummary qb = measure_quality(with.mesh(), id);
  std::cout << "without the conformal chart: error " << a.error_mm << " mm, gamma " << qa.gamma_mean << ", "
            << qa.share_gamma_above_0_9 << " above 0.9; with it: " << b.error_mm << " mm, " << qb.gamma_mean
            << ", " << qb.share_gamma_above_0_9 << "\n";
  EXPECT_FALSE(a.conformal_chart);
  EXPECT_TRUE(b.conformal_chart);
  EXPECT_GT(a.error_mm, 2 * block.max_error_mm.value_or(0));
  EXPECT_LT(b.error_mm, 0.75 * a.error_mm);
}

// A thin fin on a cylinder, as a blade or a flat ear seen edge on: a cylinder of 40 mm with a fin of 100 mm
// over columns 60-61 and rows 30-65, meshed with no lines, as one band. The arc chart holds the fin's ends
// at their 60 mm depth but shifts the fin's columns against their neighbours by that much above them, so
// the cells beside the fin are sheared 100 : 1 in it; the front's triangles then spanned the cylinder from
// fin to fin. Its lengths come out nearer the surface than the scaled chart's, its shapes far farther, and
// it is refused for them.
TEST(MesherChart, AFinsEndsDoNotShearTheChartOfTheCylinderAroundIt) {
  constexpr int kN = 128, kH = 96;
  const ScanGrid grid =
      radius_grid([](int u, int v) { return (u == 60 || u == 61) && v >= 30 && v <= 65 ? 100.0F : 40.0F; });
  const GridSurface surface(grid);
  const RegionMap map = decompose_regions(lines_on(kN, kH, {}, {}, 4.0), &grid, &surface);
  MesherOptions o;
  o.refine_to_error_bound = false;  // the chart's front and its clean-up: rounds would refine the fin
  const RegionMesher mesher(map, surface, o);
  for (const RegionMeshReport& rep : mesher.reports()) {
    EXPECT_TRUE(rep.failure.empty()) << rep.failure;
    EXPECT_FALSE(rep.arc_chart) << rep.name;
  }
  for (const std::string& p : mesh_problems(mesher.mesh(), map, surface, {}, false)) ADD_FAILURE() << p;
  // A few triangles on the fin's walls, one column wide in the scaled chart, face into the surface (6 of
  // about 5,800, as under the head's nose): the scan's own step, not the chart beside it.
  EXPECT_LE(mesh_problems(mesher.mesh(), map, surface).size(), 12U);
  // Away from the fin (columns 50-71), the cylinder's triangles are what a cylinder's are.
  const TriangleMesh& mesh = mesher.mesh();
  std::size_t far = 0, long_edges = 0;
  for (const auto& t : mesh.triangles) {
    bool near_fin = false;
    double longest = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      const double u = mesh.uv[std::size_t(t[k])].x();
      near_fin = near_fin || (u > 50 && u < 72);
      longest =
          std::max(longest, (mesh.xyz[std::size_t(t[k])] - mesh.xyz[std::size_t(t[(k + 1) % 3])]).norm());
    }
    if (near_fin) continue;
    ++far;
    long_edges += longest > 2 * 4.0 ? 1 : 0;
  }
  const QualitySummary q = measure_quality(mesh, -1);
  std::cout << "fin: gamma mean " << q.gamma_mean << ", " << q.share_gamma_above_0_9 << " above 0.9; "
            << long_edges << " of " << far
            << " triangles away from the fin with an edge over twice the target\n";
  EXPECT_GT(far, 500U);
  EXPECT_EQ(long_edges, 0U);
  EXPECT_GT(q.gamma_mean, 0.9);
}

// Ledges that step in and out again, meshed without the clean-up (--no-cleanup): the front's folds are still
// repaired, so no triangle is inverted in (u, v) whatever the seed. Before, this mesh had clockwise
// triangles.
TEST(MesherChart, WithoutTheCleanUpTheFrontsFoldsAreStillRepaired) {
  constexpr int kN = 128, kH = 96;
  const ScanGrid grid = ledge_grid([](int v) {
    return v < 24 ? 60.0F : v < 48 ? 30.0F : v < 72 ? 60.0F : 40.0F;
  });
  const GridSurface surface(grid);
  const RegionMap map = decompose_regions(lines_on(kN, kH, {}, {}, 6.0), &grid, &surface);
  MesherOptions o;
  o.collapse_short_edges = false;
  o.flip_edges = false;
  o.smoothing_iterations = 0;
  std::size_t inverted = 0;
  for (const std::uint64_t seed : {0, 1, 2, 3}) {
    o.seed = seed;
    const RegionMesher raw(map, surface, o);
    for (const RegionMeshReport& rep : raw.reports()) EXPECT_TRUE(rep.failure.empty()) << rep.failure;
    for (const std::string& p : mesh_problems(raw.mesh(), map, surface)) {
      if (p.find("inverted") != std::string::npos) {
        ++inverted;
        ADD_FAILURE() << "seed " << seed << ": " << p;
      }
    }
  }
  EXPECT_EQ(inverted, 0U);
}

// The three construction modes behind their one interface, on the oblong-cell patch: 2d builds R
// equilateral in index space, rotative equilateral on the surface, and the metric mode differs from
// rotative only by its chart, scaled to the cells' 1 : 2.45.
TEST(ConstructionModes, EachModeBuildsAndMeasuresInItsOwnSpace) {
  const Case c = oblong_cell_patch();
  const Surface& surface = *c.surface;
  RotativeOptions rot;
  rot.centre_tolerance_mm = 0.5;
  const auto planar = make_construction(ConstructionMode::planar, true, surface, rot);
  const auto rotative = make_construction(ConstructionMode::rotative, false, surface, rot);
  const auto metric = make_construction(ConstructionMode::rotative, true, surface, rot);
  EXPECT_EQ(planar->mode(), ConstructionMode::planar);
  EXPECT_EQ(rotative->mode(), ConstructionMode::rotative);
  EXPECT_EQ(metric->mode(), ConstructionMode::rotative);
  EXPECT_FALSE(planar->survival_on_surface());
  EXPECT_TRUE(rotative->survival_on_surface());
  EXPECT_TRUE(metric->survival_on_surface());
  // The surface modes fall back on the planar R; 2d has nothing to fall back on.
  EXPECT_EQ(planar->fallback(), nullptr);
  ASSERT_NE(rotative->fallback(), nullptr);
  EXPECT_EQ(rotative->fallback()->mode(), ConstructionMode::planar);

  auto node = [&](double u, double v) {
    LocalNode n;
    n.uv = {u, v};
    n.xyz = *surface.position(u, v);
    return n;
  };
  // An edge along u, 2 columns (4.9 mm) long, across the seam.
  const LocalNode a = node(255, 80), b = node(1, 80);
  const double side = (b.xyz - a.xyz).norm();
  LocalNode r2, r3;
  ASSERT_TRUE(planar->ideal(a, b, side, r2));
  ASSERT_TRUE(rotative->ideal(a, b, side, r3));
  // 2d: equilateral in index space (the apex sqrt(3) columns up), so 2.45 times too short in v on the
  // surface.
  const Vec3 pa = planar->space(a, a), pb = planar->space(b, a), p2 = planar->space(r2, a);
  EXPECT_NEAR((p2 - pa).norm(), 2.0, 1e-9);
  EXPECT_NEAR((p2 - pb).norm(), 2.0, 1e-9);
  EXPECT_NEAR(r2.uv.x(), 0.0, 1e-9);
  EXPECT_NEAR(r2.uv.y(), 80 + std::sqrt(3.0), 1e-9);
  EXPECT_LT(triangle_gamma(a.xyz, b.xyz, r2.xyz), 0.6);
  // Rotative: equilateral on the surface, on the same side of A-B, and measured there.
  EXPECT_NEAR((r3.xyz - a.xyz).norm(), side, 0.01 * side);
  EXPECT_NEAR((r3.xyz - b.xyz).norm(), side, 0.01 * side);
  EXPECT_GT(triangle_gamma(a.xyz, b.xyz, r3.xyz), 0.99);
  EXPECT_GT(r3.uv.y(), 80 + 3.5);
  EXPECT_EQ(rotative->space(r3, a), r3.xyz);
  // Each accepts the shape its own R makes and refuses the other's sliver; a surface mode also refuses a
  // triangle facing into the surface, which 2d cannot see.
  EXPECT_TRUE(planar->shaped(a, b, r2, 0.9));
  EXPECT_FALSE(rotative->shaped(a, b, r2, 0.9));
  EXPECT_TRUE(rotative->shaped(a, b, r3, 0.9));
  EXPECT_FALSE(planar->shaped(a, b, r3, 0.9));
  EXPECT_FALSE(rotative->shaped(b, a, r3, 0.0));
  // A point of each space back on the surface: 2d reads it as (u, v), the surface modes along the radial ray.
  LocalNode back;
  ASSERT_TRUE(planar->node_at(Vec3(10.5, 30.25, 0.0), a, b, back));
  EXPECT_NEAR(back.uv.x(), 10.5, 1e-9);
  EXPECT_NEAR(back.uv.y(), 30.25, 1e-9);
  ASSERT_TRUE(rotative->node_at(1.2 * r3.xyz - Vec3(0, 0, 0.2 * r3.xyz.z()), a, b, back));
  EXPECT_NEAR((back.xyz - r3.xyz).norm(), 0.0, 1e-6);
  EXPECT_NEAR(back.size, side, 0.01 * side);
  // The chart: index space for 2d and plain rotative, v scaled to the cells for the metric mode.
  const Region& patch = c.map.regions[std::size_t(c.region("patch"))];
  EXPECT_EQ(planar->chart_stretch(c.map, patch, {a, b}), 1.0);
  EXPECT_EQ(rotative->chart_stretch(c.map, patch, {a, b}), 1.0);
  EXPECT_NEAR(metric->chart_stretch(c.map, patch, {a, b}), 1.0 / (2 * std::numbers::pi * 100 / 256), 1e-3);
}

// Edge conformance is measured against the size the mesh was meant to have: a node the front placed
// carries the size field's value where it stands (here, with no curvature sizing and no refinement, the
// region's target everywhere), not the side the construction built it with (clamped to the edge it
// stood on, shortened where the surface bends).
TEST(MesherSizes, ANewNodeCarriesTheSizeFieldsSizeNotItsConstructionSide) {
  const Case c = oblong_cell_patch();
  for (const ConstructionMode mode : {ConstructionMode::planar, ConstructionMode::rotative}) {
    MesherOptions o = front_only();
    o.mode = mode;
    o.curvature_sizing = false;
    const RegionMesher mesher(c.map, *c.surface, o);
    const TriangleMesh& m = mesher.mesh();
    const double target = c.map.regions[std::size_t(c.region("patch"))].target_edge_mm;
    std::size_t interior = 0;
    for (std::size_t n = 0; n < m.node_count(); ++n) {
      if (m.node_origin[n].kind != NodeOrigin::Kind::interior) continue;
      ++interior;
      ASSERT_EQ(m.node_size_mm[n], target) << to_string(mode) << " node " << n;
    }
    EXPECT_GT(interior, 100U) << to_string(mode);
  }
}

// With the third outcome on, the front places nodes at circumcentres and the mesh stays conforming.
TEST(MesherChart, TheFigure5CircumcentreOutcomeMeshesConforming) {
  const Case c = oblong_cell_patch();
  for (const ConstructionMode mode : {ConstructionMode::planar, ConstructionMode::rotative}) {
    MesherOptions o = front_only();
    o.mode = mode;
    o.figure5_circumcentre = true;
    const RegionMesher mesher(c.map, *c.surface, o);
    const RegionMeshReport& rep = mesher.reports()[std::size_t(c.region("patch"))];
    EXPECT_TRUE(rep.meshed) << rep.failure;
    EXPECT_GT(rep.r_circumcentre, 0U) << to_string(mode);
    EXPECT_TRUE(mesh_problems(mesher.mesh(), c.map, *c.surface).empty()) << to_string(mode);
    o.figure5_circumcentre = false;
    EXPECT_EQ(RegionMesher(c.map, *c.surface, o).reports()[std::size_t(c.region("patch"))].r_circumcentre,
              0U);
  }
}

// ---------------------------------------------------------------------------------------------------------
// A scan with no lines: one region, its voids holes. The voids are the shapes real scans have: a blob, a
// ribbon of valid samples one sample wide between two voids, voids that touch only at a corner, and a
// staircase void one sample thick.

TEST(MesherVoids, AScanWithNoLinesMeshesAsOneRegionWithItsVoidsAsHoles) {
  constexpr int kN = 128, kH = 96;
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * 60.0 / kN;
  const AnalyticSurface cylinder = AnalyticSurface::cylinder(60.0, kN, kH, m);
  ScanGrid grid = cylinder.sample();
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kN; ++u) {
      const bool blob = std::hypot(u - 30.0, v - 40.0) < 9.0;
      const bool ribbon = u >= 60 && u < 75 && (v == 20 || v == 22);  // valid row 21 between them
      const bool corners =
          (u >= 90 && u < 100 && v >= 30 && v < 40) || (u >= 100 && u < 110 && v >= 40 && v < 50);
      const bool stair = u >= 20 && u < 70 && v == 70 + (u - 20) / 4;
      if (blob || ribbon || corners || stair) grid.set_void(u, v);
      // Valid samples on the axis (a hit where every ray meets): as good as void.
      if (u >= 10 && u < 20 && v >= 84 && v < 92) grid.set_radius(u, v, 0.0f);
    }
  }
  const GridSurface surface(grid);
  const LineSet none = lines_on(kN, kH, {}, {}, 4.0);
  const RegionMap map = decompose_regions(none, &grid, &surface);
  int meshed = 0, voids = 0;
  for (const Region& r : map.regions) {
    meshed += r.meshed();
    voids += r.is_void;
  }
  EXPECT_EQ(meshed, 1);
  EXPECT_EQ(voids, 5);  // the blob, the ribbon's pair, the two corner squares, the staircase, the axis
  const RegionMesher mesher(map, surface);
  for (const RegionMeshReport& r : mesher.reports()) EXPECT_TRUE(r.failure.empty()) << r.failure;
  for (const std::string& p : mesh_problems(mesher.mesh(), map, surface)) ADD_FAILURE() << p;
  // Every node is on the surface: no void edge's node sits where the scan has nothing.
  for (const Vec2& uv : mesher.mesh().uv) EXPECT_TRUE(surface.position(uv.x(), uv.y()).has_value());
  for (const Vec3& p : mesher.mesh().xyz) EXPECT_GT(std::hypot(p.x(), p.y()), 1.0);
  const QualitySummary q = measure_quality(mesher.mesh(), -1);
  EXPECT_GT(q.gamma_mean, 0.85);
  EXPECT_GT(mesher.mesh().triangle_count(), 500u);
}

// Lines drawn along a void's edge and just beside it, as an operator tracing an ear's cavity does: one
// line on the void's contour, one a third of a row below it meeting it at both ends, and a loop inside the
// void's first cells. The strip between the two lines holds no sample and the loop lies off the surface:
// neither is meshed (before, both went to the front and failed, "its boundary crosses itself"), and every
// region of surface round them meshes.
TEST(MesherVoids, LinesAlongAVoidsEdgeLeaveNoRegionThatCannotMesh) {
  GridMetadata meta;
  ScanGrid g = AnalyticSurface::cylinder(80.0, 256, 64, meta).sample();
  for (int iv = 10; iv < 20; ++iv)
    for (int iu = 120; iu < 136; ++iu) g.set_void(iu, iv);
  const GridSurface surf(g);
  const LineSet set =
      lines_on(256, 64,
               {{"contour", "", false, {{119.0, 9.0}, {136.0, 9.0}}, {}},
                {"beside", "", false, {{119.0, 9.0}, {119.6, 8.7}, {135.4, 8.7}, {136.0, 9.0}}, {}},
                {"in-void", "", true, {{122.2, 9.2}, {133.8, 9.2}, {133.8, 9.45}, {122.2, 9.45}}, {}},
                {"frame", "", true, {{100.0, 4.0}, {156.0, 4.0}, {156.0, 40.0}, {100.0, 40.0}}, {}}},
               {}, 6.0);
  const RegionMap map = decompose_regions(set, &g, &surf);
  // The strip between "contour" and "beside": on the left of "beside" as drawn.
  int strip = -1;
  for (const Segment& seg : map.segments)
    if (seg.kind == SegmentKind::line && seg.lines == std::vector<int>{1}) strip = seg.left_region;
  ASSERT_GE(strip, 0);
  EXPECT_FALSE(map.regions[std::size_t(strip)].meshed()) << map.regions[std::size_t(strip)].name;
  const RegionMesher mesher(map, surf);
  int meshed = 0;
  for (const RegionMeshReport& r : mesher.reports()) {
    EXPECT_TRUE(r.failure.empty()) << r.failure;
    meshed += r.meshed ? 1 : 0;
  }
  EXPECT_EQ(meshed, 2) << "the frame's inside and outside";
  for (const std::string& p : mesh_problems(mesher.mesh(), map, surf)) ADD_FAILURE() << p;
}

TEST(MesherSeam, NothingShowsAtTheSeam) {
  // No lines: one band region around the whole cylinder, between the bottom and top rows.
  constexpr int kN = 128;
  Case c(square_cell_cylinder(100.0, kN, 64), lines_on(kN, 64, {}, {}, 6.0));
  const RegionMesher m(c.map, *c.surface);
  const TriangleMesh& mesh = m.mesh();
  EXPECT_TRUE(mesh_problems(mesh, c.map, *c.surface).empty());
  EXPECT_EQ(euler_characteristic(mesh, 0), 0);  // a band: two boundary cycles
  // Triangles within two edge lengths (in 3D) of the seam's meridian against all of them.
  const double cell = 2 * std::numbers::pi * 100.0 / kN;
  const double reach = 2 * 6.0 / cell;  // two edge lengths in columns
  std::vector<int> near, crossing;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tr = mesh.triangles[t];
    bool is_near = false;
    double lo = 1e9, hi = -1e9;
    for (int k : tr) {
      const double u = mesh.uv[std::size_t(k)].x();
      is_near = is_near || std::min(u, kN - u) < reach;
      lo = std::min(lo, u);
      hi = std::max(hi, u);
    }
    if (is_near) near.push_back(int(t));
    if (hi - lo > kN / 2.0) crossing.push_back(int(t));
  }
  const QualitySummary all = measure_quality(mesh), seam = measure_quality(mesh, near);
  EXPECT_GT(crossing.size(), 5U) << "triangles must span the seam";
  EXPECT_GT(seam.gamma_mean, all.gamma_mean - 0.02);
  EXPECT_GT(seam.share_gamma_above_0_9, all.share_gamma_above_0_9 - 0.05);
  EXPECT_GE(seam.gamma_min, 0.3);
  // No line of edges along the seam: no interior node sits on it.
  std::size_t on_seam = 0;
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    const double u = mesh.uv[i].x();
    on_seam += mesh.node_origin[i].kind == NodeOrigin::Kind::interior && std::min(u, kN - u) < 1e-6;
  }
  EXPECT_EQ(on_seam, 0U);
}

// ---------------------------------------------------------------------------------------------------------
// Refinement to the error bound (docs/meshing.md). A patch on a cylinder of radius 50 mm at a 15 mm target:
// chords across the ring sag about 15^2 / (8 * 50) = 0.56 mm, far over a 0.1 mm bound, which needs edges
// of about sqrt(8 * 0.1 * 50) = 6.3 mm.

constexpr double kBendRadius = 50.0, kTightBound = 0.1;

Case bent_patch() {
  LineSet s = lines_on(256, 64, {{"patch", "", true, {{100, 10}, {140, 10}, {140, 50}, {100, 50}}, {}}},
                       {named({120, 30}, "patch"), named({10, 5}, "outside", RegionRole::hole)}, 15.0);
  s.defaults.max_error_mm = kTightBound;
  return Case(square_cell_cylinder(kBendRadius, 256, 64), std::move(s));
}

TEST(MesherRefinement, APatchOverItsBoundIsRefinedUntilItHolds) {
  const Case c = bent_patch();
  const int patch = c.region("patch");
  const RegionMesher coarse(c.map, *c.surface, front_only());
  const double coarse_error = approximation_error(coarse.mesh(), *c.surface, patch, 0.25).hausdorff_mm;
  EXPECT_GT(coarse_error, 3 * kTightBound);

  // Refinement alone, from a size field that is the target everywhere.
  MesherOptions refined = MesherOptions{};
  refined.curvature_sizing = false;
  const RegionMesher fine(c.map, *c.surface, refined);
  const RegionMeshReport& rep = fine.reports()[std::size_t(patch)];
  EXPECT_TRUE(rep.error_note.empty()) << rep.error_note;
  EXPECT_GE(rep.refinements, 1U);
  EXPECT_DOUBLE_EQ(rep.error_bound_mm, kTightBound);
  EXPECT_LE(rep.error_mm, kTightBound);
  // Measured independently, four times finer than the check samples.
  EXPECT_LE(approximation_error(fine.mesh(), *c.surface, patch, 0.25).hausdorff_mm, 1.2 * kTightBound);
  EXPECT_GT(2 * triangles_of(fine.mesh(), patch).size(), 3 * triangles_of(coarse.mesh(), patch).size());
  EXPECT_EQ(euler_characteristic(fine.mesh(), patch), 1);
  const auto problems = mesh_problems(fine.mesh(), c.map, *c.surface);
  EXPECT_TRUE(problems.empty()) << problems.front();
  // Deterministic like the rest of the mesher.
  const RegionMesher again(c.map, *c.surface, refined);
  EXPECT_EQ(again.mesh().uv, fine.mesh().uv);
  EXPECT_EQ(again.mesh().triangles, fine.mesh().triangles);
}

TEST(MesherRefinement, TheCurvatureSizeFieldMakesTheFirstMeshFollowTheBend) {
  const Case c = bent_patch();
  const int patch = c.region("patch");
  const RegionMesher target_only(c.map, *c.surface, front_only());
  MesherOptions o = front_only();
  o.curvature_sizing = true;
  const RegionMesher sized(c.map, *c.surface, o);
  // Smaller triangles across the bend from the start, so the unrefined mesh lies closer to the surface.
  EXPECT_GT(triangles_of(sized.mesh(), patch).size(), triangles_of(target_only.mesh(), patch).size());
  EXPECT_LT(approximation_error(sized.mesh(), *c.surface, patch, 0.25).hausdorff_mm,
            approximation_error(target_only.mesh(), *c.surface, patch, 0.25).hausdorff_mm);
  EXPECT_EQ(euler_characteristic(sized.mesh(), patch), 1);
  const auto problems = mesh_problems(sized.mesh(), c.map, *c.surface);
  EXPECT_TRUE(problems.empty()) << problems.front();
  // The boundary follows the same rule: no chord is longer than the bend allows an equilateral triangle,
  // sqrt(6 E R) = 5.5 mm (to the arc table's rounding).
  double longest = 0;
  for (const auto& chain : sized.mesh().segment_nodes) {
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      longest = std::max(
          longest,
          (sized.mesh().xyz[std::size_t(chain[i + 1])] - sized.mesh().xyz[std::size_t(chain[i])]).norm());
    }
  }
  EXPECT_LE(longest, 1.05 * std::sqrt(6 * kTightBound * kBendRadius));
  // Refined from there, it meets the bound.
  o.refine_to_error_bound = true;
  const RegionMesher refined(c.map, *c.surface, o);
  const RegionMeshReport& rep = refined.reports()[std::size_t(patch)];
  EXPECT_TRUE(rep.error_note.empty()) << rep.error_note;
  EXPECT_LE(approximation_error(refined.mesh(), *c.surface, patch, 0.25).hausdorff_mm, 1.2 * kTightBound);
}

TEST(MesherRefinement, BoundaryChordsAlongABendKeepTheBound) {
  const Case c = bent_patch();
  auto worst_sag = [&](const RegionMesher& m) {
    double worst = 0;
    for (const auto& chain : m.mesh().segment_nodes) {
      for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
        // A chord between two points of the circle of radius R at distance d strays R - sqrt(R^2 - d^2/4)
        // (the cylinder's straight direction adds no sag).
        const Vec3 a = m.mesh().xyz[std::size_t(chain[i])], b = m.mesh().xyz[std::size_t(chain[i + 1])];
        const double d = std::hypot(a.x() - b.x(), a.y() - b.y());
        worst = std::max(worst, kBendRadius - std::sqrt(kBendRadius * kBendRadius - d * d / 4));
      }
    }
    return worst;
  };
  MesherOptions plain = front_only();
  EXPECT_GT(worst_sag(RegionMesher(c.map, *c.surface, plain)), 3 * kTightBound);
  plain.boundary.follow_error_bound = true;
  const RegionMesher capped(c.map, *c.surface, plain);
  EXPECT_LE(worst_sag(capped), 1.05 * kTightBound);
  // Not denser than it needs: the longest ring chord is close to the 6.3 mm the bound allows.
  double longest = 0;
  for (const auto& chain : capped.mesh().segment_nodes) {
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      longest = std::max(
          longest,
          (capped.mesh().xyz[std::size_t(chain[i])] - capped.mesh().xyz[std::size_t(chain[i + 1])]).norm());
    }
  }
  EXPECT_GT(longest, 0.8 * std::sqrt(8 * kTightBound * kBendRadius));
}

// The spacing an error note says its region's error was sampled at, which must be one the check samples at:
// a quarter of the region's target edge (at least 0.5 mm, and at least the summary's spacing), or the
// summary's own (spacing_for_smallest_edge of the smallest meshed region's target), which the mesh's
// Hausdorff distances are sampled at. NaN where the note names none.
double note_spacing(const RegionMesher& m, const RegionMeshReport& rep) {
  const std::string key = "(sampled every ";
  const std::size_t at = rep.error_note.find(key);
  if (at == std::string::npos) return std::nan("");
  const double named = std::stod(rep.error_note.substr(at + key.size()));
  double smallest = std::numeric_limits<double>::infinity();
  for (const RegionMeshReport& r : m.reports()) {
    if (r.meshed) smallest = std::min(smallest, r.plan.target_edge_mm);
  }
  const double summary = spacing_for_smallest_edge(smallest);
  const double own = std::max(summary, std::max(0.5, rep.plan.target_edge_mm / 4));
  const auto as_written = [](double mm) { return std::round(mm * 100) / 100; };
  EXPECT_TRUE(named == as_written(own) || named == as_written(summary))
      << rep.error_note << " (own " << own << ", summary " << summary << ")";
  return named;
}

TEST(MesherRefinement, ABoundThatCannotBeMetIsReportedNamingTheRegion) {
  const Case c = bent_patch();
  const int patch = c.region("patch");
  MesherOptions o;
  o.max_refinements = 0;
  const RegionMesher m(c.map, *c.surface, o);
  const RegionMeshReport& rep = m.reports()[std::size_t(patch)];
  EXPECT_TRUE(rep.meshed);
  EXPECT_EQ(rep.refinements, 0U);
  EXPECT_GT(rep.error_mm, kTightBound);
  EXPECT_EQ(rep.error_note.rfind(fmt::format("region 'patch' (id {}): error {:.2f} mm (sampled every {:.2f} "
                                             "mm) still above its bound 0.1 mm after 0 refinements (no "
                                             "refinement rounds left",
                                             patch, rep.error_mm, note_spacing(m, rep)),
                                 0),
            0U)
      << rep.error_note;
}

// A bound no chord meets (1e-4 mm, or 1e-300 mm) is no reason to take the whole front down to its smallest
// side: the construction's tolerance stops at 0.2 % of the target edge, so the unrefined front is the one
// its boundary (at its sag floor, a tenth of the target) asks for; refinement stops at its growth cap; and
// the note says how far the mesh is from the bound. Before, the front shortened every side to its floor and
// a 1e-300 mm bound spent the mesh's whole triangle budget and refused the region.
TEST(MesherRefinement, AnUnreachableBoundStopsAtTheGrowthCapAndSaysSo) {
  Case c = bent_patch();
  const int patch = c.region("patch");
  for (const double bound : {1e-4, 1e-300}) {
    c.map.regions[std::size_t(patch)].max_error_mm = bound;
    MesherOptions unrefined_options;
    unrefined_options.refine_to_error_bound = false;
    const RegionMesher unrefined(c.map, *c.surface, unrefined_options);
    const std::size_t first = triangles_of(unrefined.mesh(), patch).size();
    EXPECT_LT(first, 2000U) << bound;  // the boundary's 1.5 mm floor graded to 15 mm over a 40 x 40 mm patch
    const RegionMesher m(c.map, *c.surface);
    const RegionMeshReport& rep = m.reports()[std::size_t(patch)];
    ASSERT_TRUE(rep.meshed) << rep.failure;
    const std::size_t n = triangles_of(m.mesh(), patch).size();
    EXPECT_GT(n, first) << bound;
    EXPECT_LT(n, 10 * first) << bound;  // the cap of 4, and the round that passes it
    EXPECT_EQ(
        rep.error_note.rfind(fmt::format("region 'patch' (id {}): error {:.2f} mm (sampled every {:.2f} mm) "
                                         "still above its bound {:g} mm",
                                         patch, rep.error_mm, note_spacing(m, rep), bound),
                             0),
        0U)
        << rep.error_note;
    EXPECT_NE(rep.error_note.find("times its unrefined triangle count, past the cap of 4"), std::string::npos)
        << rep.error_note;
    const auto problems = mesh_problems(m.mesh(), c.map, *c.surface);
    EXPECT_TRUE(problems.empty()) << problems.front();
  }
}

TEST(MesherRefinement, TheHeadsRegionsHoldTheirBoundsOrSayWhy) {
  const Head& h = head();
  const RegionMesher plain(h.map, h.surface, [] {
    MesherOptions o;
    o.refine_to_error_bound = false;
    return o;
  }());
  const RegionMesher m(h.map, h.surface);
  EXPECT_TRUE(mesh_problems(m.mesh(), h.map, h.surface, {}, false).empty());
  for (const auto& rep : m.reports()) {
    if (!rep.meshed) continue;
    const double bound = h.map.regions[std::size_t(rep.region)].max_error_mm;
    EXPECT_DOUBLE_EQ(rep.error_bound_mm, bound);
    if (rep.error_note.empty()) {
      EXPECT_LE(rep.error_mm, bound) << rep.name;
    } else {
      const std::string head = fmt::format("region '{}' (id {}): error ", rep.name, rep.region);
      EXPECT_EQ(rep.error_note.rfind(head, 0), 0U) << rep.error_note;
      // The error as the note writes it reads as over the bound (never "0.05 mm still above its bound 0.05").
      EXPECT_GT(std::stod(rep.error_note.substr(head.size())), bound) << rep.error_note;
      // It names the spacing the error was sampled at, which can be coarser than the summary's.
      EXPECT_FALSE(std::isnan(note_spacing(m, rep))) << rep.error_note;
      // The note's rounds are the rounds tried; where an earlier round's mesh is kept, it says which, and
      // that is the count the report gives.
      const std::string kept =
          rep.refinements == 0
              ? std::string("; the unrefined mesh, whose error this is, came closest and is kept")
              : fmt::format("; the mesh after {} refinement{}, whose error this is, came closest and is kept",
                            rep.refinements, rep.refinements == 1 ? "" : "s");
      const bool earlier = rep.error_note.find("came closest and is kept") != std::string::npos;
      const bool nearly = rep.error_note.find("came within 25 % of the lowest") != std::string::npos;
      if (earlier) {
        EXPECT_NE(rep.error_note.find(kept), std::string::npos) << rep.error_note;
      } else if (nearly) {
        // The unrefined mesh kept for coming nearly as close: the report gives its own round and error.
        EXPECT_EQ(rep.refinements, 0U) << rep.error_note;
        EXPECT_NE(rep.error_note.find(fmt::format("error {:.2f} mm", rep.error_mm)), std::string::npos)
            << rep.error_note;
      } else {
        EXPECT_NE(rep.error_note.find(fmt::format(" after {} refinement", rep.refinements)),
                  std::string::npos)
            << rep.error_note;
      }
      // A boundary is blamed by what lies across it.
      EXPECT_EQ(rep.error_note.find("whose nodes the neighbouring regions share"), std::string::npos)
          << rep.error_note;
    }
  }
  // The smooth regions meet their bounds, refined or not; the lips need smaller triangles than their target
  // to (from the curvature size field, or refinement).
  for (const char* name : {"chin", "forehead", "crown", "back", "jaw-left", "jaw-right", "lower-lip-left",
                           "lower-lip-right", "upper-lip-left"}) {
    const auto& rep = m.reports()[std::size_t(h.map.find_region(name)->id)];
    EXPECT_TRUE(rep.error_note.empty()) << rep.error_note;
  }
  const RegionMesher unsized(h.map, h.surface, [] {
    MesherOptions o;
    o.refine_to_error_bound = false;
    o.curvature_sizing = false;
    return o;
  }());
  const int lip = h.map.find_region("lower-lip-left")->id;
  EXPECT_GT(m.reports()[std::size_t(lip)].triangles, unsized.reports()[std::size_t(lip)].triangles);
  // Denser where refined.
  const auto approx_plain = approximation_error_by_region(plain.mesh(), h.surface, 1.0);
  const auto approx = approximation_error_by_region(m.mesh(), h.surface, 1.0);
  EXPECT_LT(approx.total.mesh_to_surface_rms_mm, approx_plain.total.mesh_to_surface_rms_mm);
  EXPECT_GT(m.mesh().triangle_count(), plain.mesh().triangle_count());
  // The cap is checked before a round from the size field's integral: a region stopped by it keeps a mesh
  // within the cap of its unrefined one, and the note says how far the round would have gone. The nose's
  // occluded steps would take it far past it.
  const double cap = MesherOptions{}.max_refinement_growth;
  std::size_t predicted = 0;
  for (const auto& rep : m.reports()) {
    if (!rep.meshed) continue;
    const std::size_t unrefined = plain.reports()[std::size_t(rep.region)].triangles;
    if (rep.error_note.find("the last round took it to") == std::string::npos) {
      EXPECT_LE(double(rep.triangles), cap * double(unrefined)) << rep.name << ": " << rep.error_note;
    }
    const std::size_t at = rep.error_note.find("the next round would take it to about ");
    if (at == std::string::npos) continue;
    ++predicted;
    const double times =
        std::stod(rep.error_note.substr(at + std::string("the next round would take it to about ").size()));
    EXPECT_GT(times, cap) << rep.error_note;
  }
  const auto& nose = m.reports()[std::size_t(h.map.find_region("nose")->id)];
  EXPECT_NE(nose.error_note.find("the next round would take it to about "), std::string::npos)
      << nose.error_note;
  EXPECT_GE(predicted, 1U);
}

// A strip between two nearly parallel lines about one equilateral triangle's height apart (0.87 of the
// target edge): the paper's case for interdependent initialization. Drawn as four lines (a long side each,
// and the two short ends), or as one thin closed loop, whose two long sides are one segment. Everything
// outside the strip is a hole.
Case strip_between_lines(double width_edges, double tilt_cells, bool one_loop) {
  constexpr int n_angle = 512, n_height = 128;
  const double cell = 2 * std::numbers::pi * 400.0 / n_angle;  // square cells, mm
  const double edge = 20.0;  // about four cells: lines closer than two grid units meet (docs/regions.md)
  const double w = width_edges * edge / cell;
  const Vec2 a(100, 60), b(300, 60), c(300, 60 + w + tilt_cells), d(100, 60 + w);
  std::vector<AnimationLine> lines;
  if (one_loop) {
    lines.push_back({"strip", "", true, {a, b, c, d}, {}});
  } else {
    lines = {{"bottom", "", false, {a, b}, {}},
             {"top", "", false, {d, c}, {}},
             {"left", "", false, {a, d}, {}},
             {"right", "", false, {b, c}, {}}};
  }
  return Case(
      square_cell_cylinder(400.0, n_angle, n_height),
      lines_on(n_angle, n_height, std::move(lines),
               {named(Vec2(200, 60 + 0.5 * w), "strip"), named(Vec2(20, 20), "outside", RegionRole::hole)},
               edge));
}

TEST(MesherBoundary, NodesOfNearlyParallelLinesAlternateSoTheStripBetweenIsWellShaped) {
  for (const bool one_loop : {false, true}) {
    for (const double tilt : {0.0, 0.4}) {
      const Case c = strip_between_lines(0.87, tilt, one_loop);
      const std::string what = fmt::format("{}, tilted {} cells", one_loop ? "one loop" : "four lines", tilt);
      const int strip = c.region("strip");
      MesherOptions on = front_only(), off = front_only();
      off.boundary.relax_neighbours = false;
      const RegionMesher relaxed(c.map, *c.surface, on), placed(c.map, *c.surface, off);
      const QualitySummary q_on = measure_quality(relaxed.mesh(), strip);
      const QualitySummary q_off = measure_quality(placed.mesh(), strip);
      // Placed on their own, the two sides' nodes face each other and the strip is cut into right
      // triangles; relaxed, they alternate and the triangles are nearly equilateral, at the same edge.
      EXPECT_LT(q_off.share_gamma_above_0_9, 0.1) << what;
      EXPECT_GT(q_on.gamma_mean, 0.97) << what;
      EXPECT_GT(q_on.share_gamma_above_0_9, 0.9) << what;
      EXPECT_GT(q_on.min_angle_deg, 20.0) << what;
      EXPECT_LE(q_on.triangles, q_off.triangles + 4) << what;
      for (std::size_t sg = 0; sg < c.map.segments.size(); ++sg) {
        EXPECT_EQ(relaxed.boundary().segments[sg].uv.size(), placed.boundary().segments[sg].uv.size())
            << what;
      }
      const auto problems = mesh_problems(relaxed.mesh(), c.map, *c.surface, {}, false);
      EXPECT_TRUE(problems.empty()) << what << ": " << problems.front();
    }
  }
}

TEST(MesherBoundary, TwoLinesAroundTheWholeTurnAlternateAllTheWayRound) {
  // Two lines around the whole turn, 0.87 of the edge apart, both starting at u = 0 and drawn as many
  // points in a row (as a pen gives them: none of them a corner): their nodes face each other at the
  // shared start and must alternate everywhere else, in both directions from it.
  constexpr int n_angle = 512, n_height = 128;
  const double cell = 2 * std::numbers::pi * 400.0 / n_angle;
  const double edge = 20.0, w = 0.87 * edge / cell;
  std::vector<Vec2> low, high;
  for (int u = 0; u < n_angle; u += 3) {
    low.emplace_back(u, 60);
    high.emplace_back(u, 60 + w);
  }
  low.emplace_back(n_angle, 60);
  high.emplace_back(n_angle, 60 + w);
  const Case c(
      square_cell_cylinder(400.0, n_angle, n_height),
      lines_on(n_angle, n_height, {{"low", "", false, low, {}}, {"high", "", false, high, {}}},
               {named(Vec2(100, 60 + 0.5 * w), "strip"), named(Vec2(100, 20), "below", RegionRole::hole),
                named(Vec2(100, 100), "above", RegionRole::hole)},
               edge));
  const int strip = c.region("strip");
  const RegionMesher m(c.map, *c.surface, front_only());
  const QualitySummary q = measure_quality(m.mesh(), strip);
  EXPECT_GT(q.gamma_mean, 0.97);
  EXPECT_GT(q.share_gamma_above_0_9, 0.9);
  // Measured per quarter of the turn, so a stretch where the sides fall back into line shows.
  for (int quarter = 0; quarter < 4; ++quarter) {
    std::vector<int> ids;
    for (const int t : triangles_of(m.mesh(), strip)) {
      const auto& tri = m.mesh().triangles[std::size_t(t)];
      const double u = m.mesh().uv[std::size_t(tri[0])].x();
      if (int(u / (n_angle / 4)) == quarter) ids.push_back(t);
    }
    ASSERT_FALSE(ids.empty());
    EXPECT_GT(measure_quality(m.mesh(), ids).share_gamma_above_0_9, 0.8) << "quarter " << quarter;
  }
}

TEST(MesherBudget, RegionsPastTheTriangleBudgetAreRefusedByNameAndTheRestIsMeshed) {
  const Head& h = head();
  MesherOptions o;
  o.max_triangles = 3000;
  const RegionMesher m(h.map, h.surface, o);
  EXPECT_LE(m.mesh().triangle_count(), o.max_triangles);
  std::size_t meshed = 0;
  std::vector<int> refused;
  for (const auto& rep : m.reports()) {
    if (rep.meshed) ++meshed;
    if (rep.failure_code != MeshFailure::over_budget) continue;
    refused.push_back(rep.region);
    EXPECT_EQ(rep.failure.rfind(fmt::format("region '{}' (id {})", rep.name, rep.region), 0), 0U)
        << rep.failure;
    EXPECT_NE(rep.failure.find("the mesh's budget of 3000"), std::string::npos) << rep.failure;
  }
  EXPECT_GT(meshed, 0U);
  EXPECT_FALSE(refused.empty());
  const auto problems = mesh_problems(m.mesh(), h.map, h.surface, refused, false);
  EXPECT_TRUE(problems.empty()) << problems.front();
}

// The same mesh, node for node and report for report, whether the regions are meshed side by side or one
// after another in id order.
void expect_same_meshing(const RegionMesher& a, const RegionMesher& b) {
  const TriangleMesh &ma = a.mesh(), &mb = b.mesh();
  EXPECT_EQ(ma.triangles, mb.triangles);
  EXPECT_EQ(ma.triangle_region, mb.triangle_region);
  ASSERT_EQ(ma.xyz.size(), mb.xyz.size());
  for (std::size_t i = 0; i < ma.xyz.size(); ++i) {
    ASSERT_EQ(ma.xyz[i], mb.xyz[i]) << "node " << i;
    ASSERT_EQ(ma.uv[i], mb.uv[i]) << "node " << i;
  }
  ASSERT_EQ(a.reports().size(), b.reports().size());
  for (std::size_t r = 0; r < a.reports().size(); ++r) {
    const auto &ra = a.reports()[r], &rb = b.reports()[r];
    EXPECT_EQ(ra.meshed, rb.meshed) << ra.name;
    EXPECT_EQ(ra.failure, rb.failure) << ra.name;
    EXPECT_EQ(ra.triangles, rb.triangles) << ra.name;
    EXPECT_EQ(ra.refinements, rb.refinements) << ra.name;
    EXPECT_EQ(ra.error_mm, rb.error_mm) << ra.name;
    EXPECT_EQ(ra.error_note, rb.error_note) << ra.name;
  }
}

TEST(MesherThreads, TheHeadMeshesTheSameSideBySideAsOneRegionAfterAnother) {
  const Head& h = head();
  MesherOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const RegionMesher a(h.map, h.surface, one), b(h.map, h.surface, two);
  EXPECT_GT(a.mesh().triangle_count(), 10000U);
  expect_same_meshing(a, b);
}

TEST(MesherThreads, ABudgetThatBindsRefusesTheRegionsTheIdOrderRefuses) {
  // Past what the first regions in id order take, so side by side every region fits the whole budget
  // alone, but the order refuses some: the replay must mesh those again one by one.
  const Head& h = head();
  MesherOptions one, two;
  one.threads = 1;
  one.max_triangles = 8000;
  two = one;
  two.threads = 2;
  const RegionMesher a(h.map, h.surface, one), b(h.map, h.surface, two);
  std::size_t refused = 0, meshed = 0;
  for (const auto& rep : a.reports()) {
    refused += rep.failure_code == MeshFailure::over_budget;
    meshed += rep.meshed;
  }
  EXPECT_GT(refused, 0U);
  EXPECT_GT(meshed, 3U);
  EXPECT_LE(a.mesh().triangle_count(), one.max_triangles);
  expect_same_meshing(a, b);
}

TEST(MesherBudget, ATinyEdgeIsRefusedBeforeItsFrontRunsAndARemeshKeepsTheMeshItHad) {
  const Case c = bent_patch();
  const int patch = c.region("patch");
  RegionMesher m(c.map, *c.surface, front_only());
  const TriangleMesh before = m.mesh();
  // 0.05 mm over a 40 x 40 mm patch asks for about 850,000 triangles: past the automatic budget.
  try {
    m.remesh_region(patch, RegionPlan{ConstructionMode::rotative, 1, 0.05});
    ADD_FAILURE() << "a remesh past the budget was accepted";
  } catch (const ArgumentError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("region 'patch' (id 0) would need about ", 0), 0U) << what;
    EXPECT_NE(what.find("the region keeps the mesh it had"), std::string::npos) << what;
  }
  EXPECT_EQ(m.reports()[std::size_t(patch)].failure_code, MeshFailure::none);
  EXPECT_EQ(m.plan(patch).target_edge_mm, 15.0);
  EXPECT_EQ(m.mesh().triangles, before.triangles);
  EXPECT_EQ(m.mesh().uv, before.uv);
}

TEST(MesherBudget, RegionsFarPastTheBudgetGetNoBoundaryAndAreRefusedAtOnce) {
  const Head& h = head();
  MesherOptions o;
  for (const Region& r : h.map.regions) {
    if (r.meshed()) o.plans[r.id] = RegionPlan{ConstructionMode::rotative, 1, 0.01};
  }
  // At 0.01 mm the head asks for billions of triangles; nothing is placed, nothing is meshed.
  RegionMesher m(h.map, h.surface, o);
  EXPECT_EQ(m.mesh().triangle_count(), 0U);
  for (const Region& r : h.map.regions) {
    if (!r.meshed()) continue;
    const auto& rep = m.reports()[std::size_t(r.id)];
    EXPECT_EQ(rep.failure_code, MeshFailure::over_budget) << r.name;
    EXPECT_NE(rep.failure.find("refused before its boundary was placed"), std::string::npos) << rep.failure;
    EXPECT_NE(rep.failure.find("target edge of 0.01 mm"), std::string::npos) << rep.failure;
  }
  for (const auto& seg : m.boundary().segments) EXPECT_TRUE(seg.uv.empty());
  EXPECT_THROW(m.remesh_region(h.map.find_region("chin")->id, RegionPlan{ConstructionMode::rotative, 1, 4.0}),
               ArgumentError);
  // Restored from its snapshot (a saved mesh folder reloaded), the mesher refuses the same way, from the
  // empty chains, instead of meshing a region with no boundary.
  RegionMesher restored = RegionMesher::restore(h.map, h.surface, o, m.snapshot());
  try {
    (void)restored.remesh_region(h.map.find_region("chin")->id,
                                 RegionPlan{ConstructionMode::rotative, 1, 4.0});
    ADD_FAILURE() << "a region with no boundary was remeshed";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("refused for the triangle budget before its boundary was placed"),
              std::string::npos)
        << e.what();
  }
}

// ---------------------------------------------------------------------------------------------------------
// The mesher as a project keeps it: saved and restored, edited, cancelled.

void expect_same_mesh(const TriangleMesh& a, const TriangleMesh& b) {
  EXPECT_EQ(a.uv, b.uv);
  EXPECT_EQ(a.xyz, b.xyz);
  EXPECT_EQ(a.node_size_mm, b.node_size_mm);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.triangle_region, b.triangle_region);
  EXPECT_EQ(a.segment_nodes, b.segment_nodes);
  EXPECT_EQ(a.segment_line, b.segment_line);
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t e = 0; e < a.edges.size(); ++e) {
    EXPECT_TRUE(a.edges[e].a == b.edges[e].a && a.edges[e].b == b.edges[e].b &&
                a.edges[e].segment == b.edges[e].segment && a.edges[e].line == b.edges[e].line)
        << "edge " << e;
  }
  for (std::size_t n = 0; n < a.node_origin.size() && n < b.node_origin.size(); ++n) {
    EXPECT_TRUE(a.node_origin[n].kind == b.node_origin[n].kind && a.node_origin[n].id == b.node_origin[n].id)
        << "node " << n;
  }
}

MesherOptions quick() {
  MesherOptions o;
  o.refine_to_error_bound = false;
  return o;
}

TEST(MesherState, ARestoredMesherIsTheSavedOneAndRemeshesAsItWould) {
  const Head& h = head();
  RegionMesher original(h.map, h.surface, quick());
  RegionMesher restored = RegionMesher::restore(h.map, h.surface, quick(), original.snapshot());
  expect_same_mesh(restored.mesh(), original.mesh());
  ASSERT_EQ(restored.reports().size(), original.reports().size());
  for (std::size_t r = 0; r < original.reports().size(); ++r) {
    EXPECT_EQ(restored.reports()[r].triangles, original.reports()[r].triangles);
    EXPECT_EQ(restored.plan(int(r)).seed, original.plan(int(r)).seed);
  }
  // Remeshing a region of each gives the same mesh: the restored parts are the meshed ones.
  const int chin = h.region("chin");
  RegionPlan plan = original.plan(chin);
  plan.seed += 5;
  original.remesh_region(chin, plan);
  restored.remesh_region(chin, plan);
  expect_same_mesh(restored.mesh(), original.mesh());
}

TEST(MesherState, AMovedNodeStaysMovedWhenAnotherRegionIsRemeshed) {
  const Head& h = head();
  RegionMesher m(h.map, h.surface, quick());
  const int forehead = h.region("forehead"), chin = h.region("chin");
  int interior = -1, on_chin = -1;
  for (std::size_t i = 0; i < m.mesh().node_count(); ++i) {
    const NodeOrigin& o = m.mesh().node_origin[i];
    if (interior < 0 && o.kind == NodeOrigin::Kind::interior && o.id == forehead) interior = int(i);
    if (on_chin < 0 && o.kind == NodeOrigin::Kind::segment) {
      const Segment& seg = h.map.segments[std::size_t(o.id)];
      if (seg.left_region == chin || seg.right_region == chin) on_chin = int(i);
    }
  }
  ASSERT_GE(interior, 0);
  ASSERT_GE(on_chin, 0);
  const MoveResult moved = m.move_node(interior, m.mesh().uv[std::size_t(interior)] + Vec2(0.3, -0.2));
  ASSERT_TRUE(moved.moved) << moved.reason;
  EXPECT_EQ(m.mesh().uv[std::size_t(interior)], moved.uv);
  const auto forehead_after_move = m.region_triangles(forehead);
  // A chin boundary node slid along its segment: the chin remeshed next is built on it.
  const Vec2 from = m.mesh().uv[std::size_t(on_chin)];
  MoveResult slid;
  for (const Vec2& d : {Vec2(0.15, 0.1), Vec2(-0.15, -0.1), Vec2(0.1, -0.15), Vec2(-0.1, 0.15)}) {
    slid = m.move_node(on_chin, from + d);
    if (slid.moved) break;
  }
  ASSERT_TRUE(slid.moved) << slid.reason;
  RegionPlan plan = m.plan(chin);
  plan.seed += 1;
  m.remesh_region(chin, plan);
  EXPECT_EQ(m.region_triangles(forehead), forehead_after_move);
  EXPECT_EQ(m.mesh().uv[std::size_t(on_chin)], slid.uv);
  bool chin_uses_it = false;
  for (std::size_t t = 0; t < m.mesh().triangles.size(); ++t) {
    if (m.mesh().triangle_region[t] != chin) continue;
    for (const int n : m.mesh().triangles[t]) chin_uses_it = chin_uses_it || n == on_chin;
  }
  EXPECT_TRUE(chin_uses_it);
  EXPECT_TRUE(mesh_problems(m.mesh(), h.map, h.surface, {}, false).empty());
  // And the moves survive a save and restore.
  const RegionMesher restored = RegionMesher::restore(h.map, h.surface, quick(), m.snapshot());
  expect_same_mesh(restored.mesh(), m.mesh());
}

TEST(MesherState, CancellingStopsTheMesherAndLeavesARemeshUndone) {
  const Head& h = head();
  int regions_seen = 0;
  Progress progress([&](const ProgressState& s) {
    if (!s.stages.empty() && !s.stages.back().detail.empty()) ++regions_seen;
  });
  int calls = 0;
  Progress* cancelling_ptr = nullptr;
  Progress cancelling([&](const ProgressState&) {
    if (++calls == 4) cancelling_ptr->cancel();  // a few regions in: the next check stops it
  });
  cancelling_ptr = &cancelling;
  {
    const auto stage = cancelling.stage("mesh", 1, 1);
    EXPECT_THROW(RegionMesher(h.map, h.surface, quick(), &cancelling), Cancelled);
  }
  EXPECT_EQ(calls, 4);
  // Reported region by region.
  {
    const auto stage = progress.stage("mesh", 1, 1);
    RegionMesher m(h.map, h.surface, quick(), &progress);
    EXPECT_EQ(regions_seen, int(h.map.regions.size()));  // one report naming each region
    const TriangleMesh before = m.mesh();
    const int chin = h.region("chin");
    const auto chin_before = m.region_triangles(chin);
    RegionPlan plan = m.plan(chin);
    plan.seed += 3;
    Progress stop;
    stop.cancel();
    EXPECT_THROW(m.remesh_region(chin, plan, &stop), Cancelled);
    expect_same_mesh(m.mesh(), before);
    EXPECT_EQ(m.region_triangles(chin), chin_before);
    EXPECT_EQ(m.plan(chin).seed, plan.seed - 3);
  }
}

TEST(MesherState, ASnapshotOfOtherLinesIsRefusedSayingWhat) {
  const Head& h = head();
  const RegionMesher m(h.map, h.surface, quick());
  MesherSnapshot fewer = m.snapshot();
  fewer.plans.pop_back();
  try {
    (void)RegionMesher::restore(h.map, h.surface, quick(), fewer);
    FAIL() << "restored a snapshot with a plan missing";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("plans and"), std::string::npos) << e.what();
  }
  MesherSnapshot crossed = m.snapshot();
  // A forehead triangle made to use a chin node.
  const int forehead = h.region("forehead"), chin = h.region("chin");
  int chin_node = -1;
  for (std::size_t i = 0; i < crossed.mesh.node_count() && chin_node < 0; ++i) {
    const NodeOrigin& o = crossed.mesh.node_origin[i];
    if (o.kind == NodeOrigin::Kind::interior && o.id == chin) chin_node = int(i);
  }
  ASSERT_GE(chin_node, 0);
  for (std::size_t t = 0; t < crossed.mesh.triangles.size(); ++t) {
    if (crossed.mesh.triangle_region[t] == forehead) {
      crossed.mesh.triangles[t][0] = chin_node;
      break;
    }
  }
  EXPECT_THROW((void)RegionMesher::restore(h.map, h.surface, quick(), crossed), ArgumentError);
}

}  // namespace
}  // namespace scanmesh::meshing

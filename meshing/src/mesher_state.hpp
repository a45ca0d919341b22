#pragma once
// The region mesher's shared state (docs/meshing.md, "The region mesher"): what the front, refinement,
// clean-up and assembly read and write, split by those stages into their own sources
//   front_mesh.cpp   one region's advancing front on its CDT (region_cdt.hpp)
//   construction_modes.{hpp,cpp}  the construction modes, one class each, and the Figure 5 rule
//   refine.cpp       the size field, the triangle budget, retries and refinement to the error bound
//   assemble.cpp     the shared boundary nodes, clean-up and the one conforming mesh
//   mesher.cpp       the public RegionMesher: every region side by side, remeshing, editing, restoring
// Internal to the module: no CGAL here, so every stage but the front compiles without it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "scanmesh/meshing/mesher.hpp"
#include "size_field.hpp"

namespace scanmesh::meshing {

inline double wrap_u(double u, double period) {
  double w = std::fmod(u, period);
  if (w < 0) w += period;
  if (w >= period) w -= period;
  return w;
}

// p with its u moved by whole periods to lie within half a period of ref's.
inline Vec2 unwrapped_near(const Vec2& p, const Vec2& ref, double period) {
  return {p.x() + std::round((ref.x() - p.x()) / period) * period, p.y()};
}

// The midpoint of a-b in index space, across the seam when that is the shorter way.
inline Vec2 midpoint_uv(const Vec2& a, const Vec2& b, double period) {
  return 0.5 * (a + unwrapped_near(b, a, period));
}

inline std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27U)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31U);
}

// A spread of at most about 2,048 of a region's cells, (column, row) in grid order: every k-th cell the
// map gives the region. Empty where the map has no cells for it.
inline std::vector<std::pair<int, int>> region_cell_spread(const RegionMap& map, const Region& reg) {
  std::vector<std::pair<int, int>> out;
  const std::size_t grid_cells = std::size_t(map.n_angle) * std::size_t(map.n_height);
  if (map.cell_region.size() != grid_cells || reg.cells == 0) return out;
  constexpr std::size_t kSamples = 2048;
  const std::size_t stride = std::max<std::size_t>(1, reg.cells / kSamples);
  std::size_t seen = 0;
  for (std::size_t c = 0; c < grid_cells; ++c) {
    if (map.cell_region[c] != reg.id || seen++ % stride != 0) continue;
    out.emplace_back(int(c % std::size_t(map.n_angle)), int(c / std::size_t(map.n_angle)));
  }
  return out;
}

// A region this small (mm^2) has no area to mesh: a sliver between lines that overlap to rounding.
inline constexpr double kNoArea_mm2 = 1e-6;

// The automatic triangle budget (MesherOptions::max_triangles = 0) is never below this, so that a small
// grid of a smooth surface can still be meshed finer than its samples.
inline constexpr std::size_t kLeastTriangleBudget = 250'000;

// The least gamma an S or a lowered R may give before the mesher looks for another choice.
inline constexpr double kMinGamma = 0.15;

// A node of the region being meshed: the boundary's own (global id >= 0) or one the front placed.
struct LocalNode {
  Vec2 uv;  // u in [0, period)
  Vec3 xyz;
  double size = 0;
  int global = -1;              // boundary node id, -1 for a new node
  bool over_tolerance = false;  // a rotative R whose new edges sag more than the region allows
};

// The subdivision depth of the triangle counts the budget uses.
inline constexpr int kWantedDepth = 8;

// One region's triangles and new nodes: what a remesh replaces.
struct RegionPart {
  std::vector<LocalNode> nodes;               // boundary nodes first (global >= 0), then new ones
  std::vector<std::array<int, 3>> triangles;  // local ids
  RegionMeshReport report;
};

struct FlatGrid;  // region_cdt.hpp
struct Chart;     // region_cdt.hpp

// The chart a region's front is meshed in (docs/meshing.md, "The advancing front", Chart): `automatic`
// is the conformal chart where the region has one, else the arc chart where it fits the region, else the
// scaled chart (each only where the boundary goes into it); `scaled` the scaled chart.
enum class ChartChoice : std::uint8_t { automatic, scaled };

struct RegionMesher::State {
  const RegionMap* map = nullptr;
  const Surface* surface = nullptr;
  MesherOptions options;
  BoundaryNodes boundary;
  // Boundary nodes, shared by every region: endpoints and the inner nodes of segment chains.
  std::vector<Vec2> b_uv;
  std::vector<Vec3> b_xyz;
  std::vector<double> b_size;
  std::vector<NodeOrigin> b_origin;
  std::vector<std::vector<int>> chains;  // per segment, boundary node ids start -> end
  std::vector<RegionPlan> plans;
  std::vector<RegionPart> parts;
  std::vector<RegionMeshReport> reports;
  TriangleMesh mesh;
  // Per mesh node: the region whose part holds it as a new node and its local id there; -1, -1 for
  // boundary nodes (b_uv). Rebuilt with the mesh.
  std::vector<std::array<int, 2>> node_home;
  Progress* progress = nullptr;          // borrowed for the call under way
  std::unique_ptr<SampleCache> samples;  // what every region's size field reads from the scan
  // Per region: the triangles its area asks for at its target edge where that was past the budget before
  // the boundary was placed (it has no boundary and is refused); 0 for the others.
  std::vector<double> unplaced;
  // Per region, what it asked of the triangle budget while it was meshed, over every attempt and round:
  // the most triangles its size field wanted, and the most its front built.
  struct BudgetDemand {
    double wanted = 0;
    std::size_t built = 0;
  };
  std::vector<BudgetDemand> demand;
  bool whole_budget = false;  // regions meshed side by side each see the whole budget (mesh_all_regions)

  void build_boundary_nodes();
  void mesh_all_regions();
  void restore_parts();
  void mesh_region(int region, const SampleCache* cache = nullptr);
  void front_mesh(int region, const SizeField& size, std::uint64_t attempt = 0,
                  ChartChoice chart = ChartChoice::automatic);
  struct FrontRun;  // front_mesh.cpp
  void valid_front_mesh(int region, const SizeField& size, ChartChoice chart = ChartChoice::automatic);
  // Per region, its conformal chart's grid once a front has asked for it (null where it has none), so that
  // attempts and refinement rounds flatten the surface once. Each region's slot is touched only by the
  // thread meshing it.
  std::vector<std::shared_ptr<const FlatGrid>> flat_grids;
  std::vector<std::uint8_t> flat_known;
  std::shared_ptr<const FlatGrid> conformal_grid(int region, const SampleCache& cache, const Chart& chart,
                                                 const std::vector<LocalNode>& nodes);
  struct Misshapen {
    std::size_t inverted = 0;  // clockwise or flat in index space
    std::size_t inward = 0;    // facing into the surface (the surface modes), of the others
  };
  Misshapen misshapen_triangles(const RegionPart& part, int region) const;
  SizeField initial_size(int region, const SampleCache& cache);
  void refine_to_bound(int region, SizeField& size);
  std::size_t budget_left(int region) const;
  std::string over_budget_reason(int region, double smallest, std::size_t left, bool estimate,
                                 double count) const;
  std::size_t triangle_budget() const {
    return options.max_triangles > 0
               ? options.max_triangles
               : std::max(kLeastTriangleBudget, 2 * std::size_t(map->n_angle) * std::size_t(map->n_height));
  }
  TriangleMesh part_mesh(const RegionPart& part, int region, const std::vector<int>* local_of) const;
  void improve(RegionPart& part, int region, const std::vector<int>& local_of);
  void assemble();
};

}  // namespace scanmesh::meshing

#pragma once
// The region mesher (DESIGN.md 4.1, the paper's 3.3-5): boundary initialization, then an advancing front
// per region whose new triangles come from an ideal node R or the constrained-Delaunay node S, in one of
// two construction modes, all assembled into one conforming mesh.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scanmesh/base/progress.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/boundary.hpp"
#include "scanmesh/meshing/construction.hpp"
#include "scanmesh/meshing/mesh.hpp"
#include "scanmesh/meshing/mesh_edit.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing {

/// How the ideal node R of a front edge is constructed.
enum class ConstructionMode {
  planar,    ///< "2d": the equilateral triangle in grid index space, mapped to the surface (the baseline)
  rotative,  ///< the triangle stood on the edge in 3D and rotated about it onto the surface
};
const char* to_string(ConstructionMode mode) noexcept;  ///< "2d" or "rotative"
/// Parses "2d" or "rotative"; throws ArgumentError naming the value otherwise.
ConstructionMode parse_construction_mode(std::string_view text);

/// What one region is meshed with; remeshing a region changes only these.
struct RegionPlan {
  ConstructionMode mode = ConstructionMode::rotative;
  std::uint64_t seed = 1;     ///< seeds the random choice of the next front edge
  double target_edge_mm = 0;  ///< inside the region; the boundary keeps the nodes it was initialized with
  friend bool operator==(const RegionPlan&, const RegionPlan&) = default;
};

struct MesherOptions {
  ConstructionMode mode = ConstructionMode::rotative;  ///< for every region unless a plan says otherwise
  /// Mixed into every region's own seed (RegionMap::Region::seed), so one number reseeds the whole mesh.
  std::uint64_t seed = 0;
  BoundaryOptions boundary;
  RotativeOptions rotative;
  /// The Figure 5 rule (docs/meshing.md): S replaces a surviving R when S's projection on the edge's
  /// bisector reaches l1 of R's height and S lies within l2 of the edge length of the bisector.
  double l1 = 0.8, l2 = 0.4;
  /// The rule's third outcome: a new node at S_c, the circumcentre of A-B-S, where the triangle on it is
  /// close to the ideal one (figure5_circumcentre). Off by default: it measures worse than the two-outcome
  /// rule on the head and on a plain patch (docs/meshing.md, "The Figure 5 rule").
  bool figure5_circumcentre = false;
  /// Counts the front's components after every join (RegionMeshReport::max_front_parts); costs a walk of
  /// the front each time, so it is off by default.
  bool trace_front = false;
  /// In rotative mode, the region's CDT lives in a chart whose v is scaled by the surface's typical ratio
  /// of mm per v step to mm per u step over the region (docs/meshing.md, "The advancing front", Chart), so
  /// its empty-circle test, and with it the candidate S, follow the surface's first fundamental form
  /// rather than index space. 2d mode stays the paper's index-space method.
  bool metric_chart = true;
  /// With the metric chart, a region whose surface steps over ledges along its rows (under a jaw, round a
  /// neck, an ear's rim) takes its chart's v from the surface's arc length down each column instead, so
  /// the chart holds the ledge at its depth and the front puts nodes on it (docs/meshing.md, "The arc
  /// chart"). Chosen per region where it is nearer the surface than the scaled chart and does not distort
  /// the cells' shapes more, and the region has no conformal chart. The few triangles its front leaves
  /// inverted in (u, v) are repaired by the clean-up (refill_folds); a region where some remain is meshed
  /// in the scaled chart instead.
  bool arc_chart = true;
  /// With the metric chart, a region that does not wrap round the cylinder is meshed in its conformal
  /// chart where it has one: a least-squares conformal flattening of the scan's surface over the region,
  /// whose circles are the surface's to first order on every triangle and which holds a wall across the
  /// columns (an ear's rim) at its width (docs/meshing.md, "The conformal chart"). A region has none where
  /// its box is too large even on every sixth sample, where the flattening folds a cell, or where its
  /// boundary does not go into it.
  bool conformal_chart = true;
  /// The clean-up after each region's front closes (docs/meshing.md): the repair of folds, collapses of
  /// the front's short edges (collapse_short_edges), edge flips that raise the smaller gamma of a pair,
  /// then twice `smoothing_iterations` sweeps over the region's new nodes followed by flips. None touches
  /// a segment's edges or nodes. Off all three, the mesh is the advancing front's own with only its folds
  /// repaired.
  bool collapse_short_edges = true;
  bool flip_edges = true;
  int smoothing_iterations = 2;
  /// The first size field of each region follows the surface's curvature (docs/meshing.md, "The size
  /// field"): where an equilateral triangle of the target edge would sag more than the region's error
  /// bound, the size is lowered to one that does not (never below a fifth of the target), and graded.
  /// The boundary follows the same rule (BoundaryOptions::follow_surface_curvature). Off by default: on
  /// the head it costs 60 % more triangles and 70 % more time for a modest gain, while the occluded steps
  /// that miss their bounds stay as they are (docs/meshing.md has the measurement).
  bool curvature_sizing = false;
  /// The whole mesh's triangle budget: a region whose size field asks for more triangles than the budget
  /// has left after the regions meshed before it is refused (MeshFailure::over_budget), and refinement
  /// stops before a round that would pass it. Bounds the time and memory a tiny edge or bound can cost.
  /// 0 (the default) is two triangles per sample of the scan's grid -- the grid's own triangulation, past
  /// which a mesh holds no detail the scan has -- but at least 250,000.
  std::size_t max_triangles = 0;
  /// Refinement to each region's error bound (Region::max_error_mm, docs/meshing.md): a region whose mesh
  /// lies farther from the surface than the bound is meshed again, denser where the error is and graded
  /// around it, at most `max_refinements` times and never below `min_refined_edge_mm` (or 5 % of the
  /// region's target); of the rounds tried, the mesh closest to the bound is kept. RegionMeshReport says how
  /// many rounds it took, or why the bound does not hold.
  bool refine_to_error_bound = true;
  int max_refinements = 4;
  double min_refined_edge_mm = 0.3;
  /// Refinement stops once a region has this many times the triangles it had before it.
  double max_refinement_growth = 4;
  /// Threads the regions are meshed on: 0 (the default) as many as the machine has, 1 one region after
  /// another in id order, with refinement's error checks on that one thread too. The mesh does not depend
  /// on it (docs/meshing.md, "Regions side by side").
  unsigned threads = 0;
  /// Plans for single regions (by region id) instead of the defaults above: how a saved mesh with
  /// remeshed regions is rebuilt exactly.
  std::map<int, RegionPlan> plans;
};

/// Why a region to be meshed was not (RegionMeshReport::failure_code), so a front-end can act on the kind.
enum class MeshFailure {
  none,                     ///< meshed, or not to be meshed (a hole, a void)
  boundary_without_nodes,   ///< a segment of its boundary got no nodes
  no_boundary,              ///< it has no boundary to start a front from
  boundary_collapses,       ///< two of its segments got the same nodes: the region is thinner than its edges
  nodes_coincide,           ///< two boundary nodes lie on the same point of index space
  boundary_crosses_itself,  ///< two boundary chords intersect
  boundary_edge_lost,       ///< a boundary node lies on another boundary edge
  boundary_edge_repeated,   ///< its boundary uses one edge twice in one direction
  boundary_open,            ///< its boundary does not close around an area
  step_limit,               ///< the front did not close within its step budget
  internal,                 ///< the front reached a state it should never reach (a bug)
  over_budget,              ///< its size field asks for more triangles than the mesh's budget has left
  // New kinds go last: saved meshes (export/mesh_state.hpp) keep the kind as its number.
};
/// A stable name for scripts: "boundary_collapses", ..., "none".
const char* to_string(MeshFailure failure) noexcept;

/// What happened in one region.
struct RegionMeshReport {
  int region = -1;
  std::string name;
  RegionPlan plan;
  bool meshed = false;  ///< false for holes, voids, and regions that failed
  std::string failure;  ///< why a region to be meshed was not, naming it; empty when it was
  MeshFailure failure_code = MeshFailure::none;  ///< the kind of failure; none when `failure` is empty
  std::size_t nodes = 0;                         ///< interior nodes placed by the front
  bool arc_chart = false;        ///< the front ran in the arc or the conformal chart (MesherOptions)
  bool conformal_chart = false;  ///< the front ran in the conformal chart (MesherOptions::conformal_chart)
  bool annulus_chart = false;    ///< its chart was the annulus round the cylinder, not index space cut open
  std::size_t triangles = 0;
  std::size_t steps = 0;             ///< front steps (one triangle each)
  std::size_t chose_r = 0;           ///< triangles on a new node R
  std::size_t chose_s = 0;           ///< triangles on an existing node S
  std::size_t r_not_built = 0;       ///< no R could be constructed (off the surface, beyond the grid)
  std::size_t r_died = 0;            ///< R built but its triangle would not survive in the CDT
  std::size_t r_too_close = 0;       ///< R would survive but lie too close to another front node or edge
  std::size_t r_over_tolerance = 0;  ///< rotative R kept though no shorter side met the region's error bound
  std::size_t r_captured = 0;        ///< R survived but the Figure 5 rule preferred S
  std::size_t r_circumcentre = 0;    ///< new nodes at S_c, Figure 5's third outcome, instead of at R
  std::size_t r_lowered = 0;    ///< R built lower over the edge where neither R nor S made a good triangle
  std::size_t r_planar = 0;     ///< rotative mode: the planar R where no rotative R or S would do
  std::size_t s_forced = 0;     ///< S taken though its triangle is invalid: nothing else was possible
  std::size_t front_joins = 0;  ///< steps that joined two front parts at S (a split or a merge)
  std::size_t max_front_parts = 0;  ///< most front components seen at once
  std::size_t collapses = 0;        ///< short edges the clean-up collapsed (each removes a node)
  std::size_t flips = 0;  ///< edges flipped by the clean-up (a fold's neighbourhood refilled counts as one)
  std::size_t smoothing_moves = 0;  ///< node moves made by the clean-up's repair of folds and smoothing
  std::size_t refinements = 0;      ///< rounds of refinement to the error bound that remeshed the region
  double error_mm = 0;         ///< largest triangle error the refinement check measured (0 when not checked)
  double error_bound_mm = 0;   ///< the region's max_error_mm
  std::string error_note;      ///< why the error bound does not hold, naming the region; empty when it does
  double seconds = 0;          ///< the whole region, clean-up and refinement included
  double cleanup_seconds = 0;  ///< the clean-up alone
};

/// The chart a meshed region's front ran in (docs/meshing.md, "The chart's metric"): "conformal", "arc"
/// or "scaled".
const char* chart_kind(const RegionMeshReport& report) noexcept;

/// The Figure 5 rule (docs/meshing.md): whether the existing node S is taken although the triangle on the
/// new node R would survive -- when S lies where R would be: its projection on the bisector of A-B within
/// [l1, 1 / l1] of R's height above A-B, and at most l2 |AB| away from the bisector. Points in any
/// Euclidean space (index space with z = 0 for 2d, 3D for rotative).
bool figure5_prefers_s(const Vec3& a, const Vec3& b, const Vec3& r, const Vec3& s, double l1, double l2);

/// The Figure 5 rule's third outcome (docs/meshing.md): S_c, the circumcentre of A-B-S, where a new node
/// there makes a triangle on A-B close to the ideal one -- its height above A-B at least l1 of R's, its
/// distance to A and B (and S) within [l1, 1 / l1] of R's -- so the sizes grade evenly towards S. nullopt
/// when the rule does not pick it (or A, B, S are collinear). Same spaces as figure5_prefers_s.
std::optional<Vec3> figure5_circumcentre(const Vec3& a, const Vec3& b, const Vec3& r, const Vec3& s,
                                         double l1);

/// The plan a region gets unless told otherwise: the options' mode, the region's seed mixed with the
/// options' seed, the region's target edge length.
RegionPlan default_plan(const Region& region, const MesherOptions& options);

/// Everything a RegionMesher keeps between calls, as plain data: what a saved mesh holds so that it reloads
/// as it was (export/mesh_state.hpp) without meshing again.
struct MesherSnapshot {
  BoundaryNodes boundary;                 ///< as initialized, with node moves applied
  TriangleMesh mesh;                      ///< the whole mesh, boundary nodes first
  std::vector<RegionPlan> plans;          ///< per region id
  std::vector<RegionMeshReport> reports;  ///< per region id
};

/// Meshes every meshed region of `map` on `surface`; both are borrowed and must outlive the mesher.
/// Keeps each region's part so one region can be remeshed, and nodes moved, afterwards.
///
/// Not thread-safe: one thread at a time may call it (the const members may be called concurrently with
/// each other). A `progress` passed to a call is borrowed for that call: it is told each region as it is
/// meshed, and a cancel() there makes the call throw Cancelled at its next check, leaving the mesher as it
/// was before the call (a constructor then throws, so no mesher exists).
class RegionMesher {
 public:
  /// Initializes the boundary and meshes every region. Throws ArgumentError where the boundary cannot be
  /// placed (a segment through a void); a region that cannot be meshed is reported, not thrown. Throws
  /// Cancelled when `progress` is cancelled.
  RegionMesher(const RegionMap& map, const Surface& surface, const MesherOptions& options = {},
               Progress* progress = nullptr);
  /// A mesher as `snapshot` left it, on the `map` and `surface` it was made on, without meshing anything.
  /// Throws ArgumentError naming what does not fit (counts of regions or segments, node ids, node origins,
  /// a triangle using another region's nodes): the snapshot belongs to other lines or is damaged.
  static RegionMesher restore(const RegionMap& map, const Surface& surface, const MesherOptions& options,
                              MesherSnapshot snapshot);
  ~RegionMesher();
  RegionMesher(RegionMesher&&) noexcept;
  RegionMesher& operator=(RegionMesher&&) noexcept;

  const TriangleMesh& mesh() const noexcept;
  const std::vector<RegionMeshReport>& reports() const noexcept;
  const RegionPlan& plan(int region) const;
  const RegionMap& map() const noexcept;
  const Surface& surface() const noexcept;
  const BoundaryNodes& boundary() const noexcept;
  /// The state to save, such that restore() gives this mesher back.
  MesherSnapshot snapshot() const;

  /// Meshes one region again with another plan; every other region's nodes and triangles stay
  /// bit-identical (node ids after the region's own may shift). Throws ArgumentError for a region that is
  /// not meshed (a hole, a void) or a non-positive edge length, Cancelled (the mesher unchanged) when
  /// `progress` is cancelled.
  const RegionMeshReport& remesh_region(int region, const RegionPlan& plan, Progress* progress = nullptr);

  /// Moves one node as meshing::move_node does (mesh_edit.hpp: interior nodes on the surface, segment nodes
  /// along their segment, endpoints never) and keeps the move: a later remesh of a region builds on the
  /// moved node. Throws ArgumentError for a node id out of range.
  MoveResult move_node(int node, const Vec2& target_uv);

  /// The mesh's triangles of one region, as node-coordinate triples: what stays identical on remeshing
  /// a neighbour.
  std::vector<std::array<Vec2, 3>> region_triangles(int region) const;

 private:
  struct State;
  explicit RegionMesher(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace scanmesh::meshing

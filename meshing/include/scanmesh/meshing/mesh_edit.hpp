#pragma once
// Edits of a finished mesh (DESIGN.md 4.1, "User interaction"): moving one node, smoothing, edge flips,
// and the repair of triangles that fold.
// Every edit keeps nodes on the surface, segment nodes on their segment's polyline, endpoints where they are,
// and every animation line an edge chain; an edit that would invert a triangle is not made.
// Quality is gamma = 2 r_in / r_circ of the triangle in 3D (1 equilateral, 0 degenerate).
#include <cstddef>
#include <string>
#include <vector>

#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing {

struct MoveResult {
  bool moved = false;
  std::string reason;       ///< why the node did not move, naming it; empty when it moved
  Vec2 uv = Vec2::Zero();   ///< where the node is after the call: grid index space, u in [0, n_angle)
  Vec3 xyz = Vec3::Zero();  ///< turntable frame, mm, on the surface
};

/// Moves `node` towards `target_uv` (grid index space; u is taken modulo n_angle, nearest the node's u).
///  - interior node: to target_uv itself;
///  - segment node: to the nearest point of its segment's polyline (RegionMap::segments[id].points), which
///    must lie strictly between its previous and next node on the segment's chain;
///  - endpoint: never.
/// The node's xyz becomes the surface position at its new (u, v). Refused, with the mesh unchanged, where the
/// surface is undefined or any incident triangle would invert or degenerate, in (u, v) or against the surface
/// normal in 3D. `map` and `surface` must be the ones the mesh was built from. Throws ArgumentError for a
/// node id out of range or a segment node whose segment is not in `map` or `mesh.segment_nodes`.
MoveResult move_node(TriangleMesh& mesh, const RegionMap& map, const Surface& surface, int node,
                     const Vec2& target_uv);

struct SmoothOptions {
  int iterations = 3;        ///< sweeps over the nodes, >= 0
  std::vector<int> regions;  ///< move only interior nodes of these regions; empty: of every region
};

/// Laplacian smoothing on the surface: each interior node (in node-id order, each move seen by the next)
/// steps towards the 3D average of its neighbours within the tangent plane (the step mapped to (u, v)
/// through the surface's Jacobian) and is put on the surface there, or half or a quarter of the way. A move
/// is kept only if no incident triangle inverts and the smallest gamma of its incident triangles does not
/// drop. Endpoint and segment nodes never move, so nothing crosses a line. Returns the number of moves made.
/// Throws ArgumentError for negative iterations.
std::size_t smooth_mesh(TriangleMesh& mesh, const RegionMap& map, const Surface& surface,
                        const SmoothOptions& options = {});

struct FlipOptions {
  int max_passes = 10;  ///< sweeps over the edges, until one flips nothing; >= 0
  double surface_tolerance_mm =
      0.1;                    ///< how far the new edge, and the surface under the old, may lie from the other
  double min_gain = 1e-6;     ///< the pair's smaller gamma must rise by more than this
  bool rebuild_edges = true;  ///< rebuild mesh.edges afterwards (a caller that rebuilds later skips it)
};

/// Flips interior edges (on no segment, both triangles of the same region) where the flip raises the
/// smaller gamma of the two triangles, the new pair is not inverted in (u, v) nor against the surface
/// normal, the new edge's midpoint and quarter points lie within the tolerance of the surface (to its
/// closest point, not along the radial ray, which on a steep flank overstates the distance many times),
/// and the surface under the old edge lies within the tolerance of the new pair, or no farther than from the
/// old one. Segment edges never flip,
/// so lines and region boundaries stay; node positions and the triangle count do not change. Rebuilds
/// mesh.edges. Returns the number of flips. Throws ArgumentError for negative passes or tolerance.
std::size_t flip_edges(TriangleMesh& mesh, const Surface& surface, const FlipOptions& options = {});

struct CollapseOptions {
  double collapse_below = 0.7;  ///< an edge shorter than this many times its size is collapsed; > 0
  double longest_after =
      2.0;             ///< no edge of the new star longer than this many times its size; > collapse_below
  int max_passes = 3;  ///< passes over the short edges, until one collapses nothing; >= 0
  double surface_tolerance_mm = 0.1;  ///< how far the removed node may lie from the triangles that replace it
  std::vector<int> regions;           ///< edit only triangles of these regions; empty: of every region
  bool rebuild_edges = true;  ///< rebuild mesh.edges afterwards (a caller that rebuilds later skips it)
};

struct CollapseCount {
  std::size_t collapses = 0;
  std::vector<int> renumbered;  ///< per node id before the call: its id after it, -1 for a removed node
};

/// Collapses short interior edges (on no segment, both triangles of one region; an edge's size is the mean
/// node_size_mm of its ends), shortest against its size first: an interior end moves onto the other where
/// the two ends share exactly two neighbours, no triangle of the new star has a fault or an edge longer
/// than longest_after times its size, the star's smallest gamma does not drop, and the removed node lies
/// within the tolerance of the new star. The front leaves such edges where it closes and where two size
/// grades meet. Endpoint and segment nodes stay, so lines and region boundaries do not change; removed
/// nodes leave the mesh and the others keep their order. Throws ArgumentError for negative passes or
/// tolerance, or ratios out of range.
CollapseCount collapse_short_edges(TriangleMesh& mesh, const Surface& surface,
                                   const CollapseOptions& options = {});

struct UntangleCount {
  std::size_t flips = 0, moves = 0;
};

/// Repairs triangles of `regions` (empty: every region) that are inverted or flat in (u, v) or face into the
/// surface: each such triangle has one of its edges flipped where both new triangles are free of faults
/// (segment edges never flip), or else one of its interior nodes moved to the (u, v) centroid of its
/// neighbours, or a half, a quarter or three quarters of the way there, on the surface, where none of its
/// triangles has a fault. Up to four passes, until one repairs nothing; a triangle whose neighbourhood
/// changed in a pass waits for the next. Endpoint and segment nodes never move. Does not rebuild
/// mesh.edges. Returns the flips and moves made.
UntangleCount untangle(TriangleMesh& mesh, const Surface& surface, const std::vector<int>& regions = {});

/// Refills the neighbourhood of each triangle of `regions` (empty: every region) that is still inverted in
/// (u, v) after untangle (or has its centroid where the surface is undefined): its triangles within one, two
/// or three node rings (of its own region) are replaced by the constrained Delaunay triangulation of the same
/// nodes in unwrapped (u, v), every boundary and segment edge kept, where that leaves fewer inverted
/// triangles (and then fewer facing into the surface). Nodes do not move and the triangle count does not
/// change. Does not rebuild mesh.edges. Returns the number of neighbourhoods refilled.
std::size_t refill_folds(TriangleMesh& mesh, const Surface& surface, const std::vector<int>& regions = {});

}  // namespace scanmesh::meshing

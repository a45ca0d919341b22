#pragma once
// The mesher's output: one conforming triangle mesh over the cylinder's index space, positioned on the
// surface, with the region of every triangle and the animation line of every edge kept.
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::meshing {

/// Where a mesh node comes from; fixes what an edit may do with it.
struct NodeOrigin {
  enum class Kind {
    endpoint,  ///< a RegionMap endpoint: where segments meet; never moves
    segment,   ///< on a segment's chain, between its endpoints: moves only along the segment
    interior,  ///< placed by the advancing front inside a region: moves freely on the surface
  };
  Kind kind = Kind::interior;
  int id = -1;  ///< endpoint id, segment id or region id, by kind
};

/// One undirected mesh edge (a < b).
struct MeshEdge {
  int a = -1, b = -1;
  int segment = -1;  ///< the RegionMap segment it lies on, -1 inside a region
  int line = -1;     ///< the first animation line of that segment (index into LineSet::lines), -1 if none
};

struct TriangleMesh {
  int n_angle = 0, n_height = 0;  ///< the index space: u periodic with period n_angle, v in [0, n_height-1]
  std::vector<Vec2> uv;           ///< per node: grid index coordinates, u in [0, n_angle)
  std::vector<Vec3> xyz;          ///< per node: turntable frame, mm, on the surface
  std::vector<double> node_size_mm;     ///< per node: the local target edge length h there (mm): the
                                        ///< boundary's size, or the size field's where a new node stands
  std::vector<NodeOrigin> node_origin;  ///< per node
  /// Counter-clockwise in (u, v) with u unwrapped across the seam, so normals point away from the axis.
  std::vector<std::array<int, 3>> triangles;
  std::vector<int> triangle_region;  ///< per triangle: RegionMap region id
  std::vector<MeshEdge> edges;       ///< every edge once, sorted by (a, b)
  /// Per RegionMap segment: its chain of node ids from start endpoint to end endpoint (empty where the
  /// segment touches no meshed region). Animation lines are exactly these chains.
  std::vector<std::vector<int>> segment_nodes;
  std::vector<int> segment_line;  ///< per segment: its first animation line, -1 for borders and void edges

  std::size_t node_count() const noexcept { return uv.size(); }
  std::size_t triangle_count() const noexcept { return triangles.size(); }
  /// u of node `n` shifted by whole turns to lie nearest `ref_u` (for a triangle across the seam).
  Vec2 uv_near(int n, double ref_u) const noexcept;
  /// Checks that the mesh is consistent: a non-empty index space (n_angle >= 1, n_height >= 2) unless the
  /// mesh is empty, one entry
  /// per node in uv, xyz, node_size_mm and node_origin, one region per triangle, and every node id in
  /// triangles, edges and segment chains in range. Throws ArgumentError "<caller>: <what is wrong>". Every
  /// function that takes a mesh from outside the mesher checks it so.
  void validate(std::string_view caller) const;
  /// Rebuilds `edges` from the triangles and the segment chains (an edge lies on a segment when its nodes
  /// are consecutive on that segment's chain).
  void rebuild_edges();
};

}  // namespace scanmesh::meshing

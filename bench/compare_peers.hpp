#pragma once
// The peers of the side-by-side benchmark (bench/compare_bench.cpp): gmsh and CGAL, each fed one region's
// boundary exactly as the product's mesher placed it, each returning a TriangleMesh the project's own
// quality measures can read. gmsh and CGAL headers stay in the peers' .cpp files.
#include <array>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::bench {

/// One region's boundary as the mesher's result holds it, laid out in one chart of index space: u is
/// unwrapped so that the loops are plain polygons (a region that wraps the turn has no such chart and is
/// not made into a RegionInput).
struct RegionInput {
  const Surface* surface = nullptr;  ///< borrowed
  int n_angle = 0, n_height = 0;
  int region = -1;              ///< RegionMap region id, kept as every output triangle's region
  double target_mm = 0;         ///< the region's target edge length
  double bound_mm = 0;          ///< the region's error bound (0: none)
  std::vector<Vec2> uv;         ///< boundary nodes, u unwrapped into the chart
  std::vector<Vec3> xyz;        ///< the same nodes on the surface, as the mesher placed them
  std::vector<double> size_mm;  ///< the boundary initialization's local size at each node
  /// Closed loops of indices into uv (the first node is not repeated): the outer one counter-clockwise
  /// first, then the holes clockwise.
  std::vector<std::vector<int>> loops;
  /// Open chains of indices into uv inside the region (internal segments), kept as edges by every peer.
  std::vector<std::vector<int>> lines;

  /// The target edge length in index units at (u, v): target_mm / (EG - F^2)^(1/4), the metric's area
  /// scale (mm per index unit, the geometric mean of the two principal stretches). An isotropic 2D mesher
  /// given this size makes triangles of the target's area in 3D; on a steep flank, where the metric is
  /// strongly anisotropic, their shape in 3D still degrades -- which is what the comparison shows. Read
  /// bilinearly from a table sampled at every grid point of the chart's bounding box (set_up_size_table),
  /// so a peer calling it pays no surface evaluation.
  double size_uv(double u, double v) const;
  /// The size in mm a mesher working on the surface itself gets at (u, v): the target, lowered where the
  /// surface curves more than an equilateral triangle of the target follows within bound_mm -- the
  /// product's own first size rule (docs/meshing.md, "The size field"): sqrt(6 bound / k), k the largest
  /// principal curvature, never below a fifth of the target, and not lowered over a step in the scan
  /// (k x cell > 1). Read from the same table layout as size_uv.
  double surface_size_mm(double u, double v) const;
  void set_up_size_table();

  double min_u = 0, min_v = 0;  ///< the table's origin (whole index units)
  int table_w = 0, table_h = 0;
  std::vector<double> table;     ///< size_uv at (min_u + i, min_v + j), row-major by j
  std::vector<double> table_mm;  ///< surface_size_mm at the same points
  /// One of the tables read bilinearly at (u, v), clamped to the table.
  double bilinear(const std::vector<double>& values, double u, double v) const;
};

/// A surface seen through a chart whose v is scaled by `scale` (v' = scale v), so that a peer meshing
/// index space can be given cells that are square on the surface on average: every answer is the inner
/// surface's at (u, v' / scale), with the v derivatives and the fundamental forms' v terms scaled to match.
class ScaledSurface final : public Surface {
 public:
  ScaledSurface(const Surface& inner, double scale);
  std::optional<SurfacePoint> evaluate(double u, double v) const override;
  std::optional<Vec3> position(double u, double v) const override;
  const GridMetadata& layout() const override { return layout_; }
  double period_u() const override { return inner_->period_u(); }
  double v_min() const override { return scale_ * inner_->v_min(); }
  double v_max() const override { return scale_ * inner_->v_max(); }
  double scale() const noexcept { return scale_; }

 private:
  const Surface* inner_;
  double scale_;
  GridMetadata layout_;
};

/// The v scale that makes a region's cells square on average: the median of sqrt(G / E) over the grid
/// points of its chart's bounding box where the surface is defined (as the metric construction's chart
/// does over the region's own cells), clamped to [1/4, 4].
double square_cell_scale(const RegionInput& in);

/// `in` in the chart scaled by `scaled.scale()`: its nodes' v scaled, its surface `scaled` (borrowed), its
/// size table computed again in the scaled chart.
RegionInput scaled_input(const RegionInput& in, const ScaledSurface& scaled);

/// What a peer made of one region: a mesh of that region alone, positioned on (or, for the grid-mesh
/// peers, near) the surface, with node_size_mm = the boundary's size at boundary nodes and the region's
/// target elsewhere. `failure` is set (and the mesh empty) when the peer could not mesh the region.
struct PeerResult {
  meshing::TriangleMesh mesh;
  double seconds = 0;        ///< the peer's algorithm alone (what the table's time column shows)
  double setup_seconds = 0;  ///< building its input (gmsh model, grid mesh), stated apart
  std::string failure;
  std::string note;  ///< anything the reader of the table must know (boundary nodes added, ...)
};

/// gmsh's 2D algorithm number for BAMG, its anisotropic mesher.
inline constexpr int kBamg = 7;

/// gmsh 4.8 (built-in kernel) in the chart's plane: every boundary node a point, every boundary edge a
/// line kept as one mesh edge (transfinite, 2 nodes). `algorithm`: 6 Frontal-Delaunay or 5 Delaunay, the
/// size from RegionInput::size_uv through a size callback; or kBamg, the size the surface's own metric in
/// index space (its first fundamental form over the squared surface size, surface_size_mm), given as a
/// tensor background view: the anisotropic input the plane's best mesher takes.
PeerResult gmsh_mesh(const RegionInput& in, int algorithm);

/// gmsh 4.8 on the scan surface itself: the region's full-resolution grid mesh (grid_triangulation) given
/// to gmsh as a discrete surface bounded by discrete curves that carry exactly our boundary nodes and
/// edges, reparametrized by gmsh (createGeometry, on the surface only, so the curves keep their mesh), then
/// remeshed by `algorithm` (6 Frontal-Delaunay) to the region's target in 3D. A region with internal lines
/// is not run (a curve inside a discrete surface would need the surface split along it).
PeerResult gmsh_surface_mesh(const RegionInput& in, int algorithm);

/// CGAL Mesh_2: a CDT of the boundary refined with Delaunay_mesh_size_criteria_2's rule (shape bound 0.125,
/// i.e. a smallest angle of 20.7 degrees; longest edge at most size_uv at the triangle's centroid), then
/// optionally lloyd_optimize_mesh_2 (10 iterations).
PeerResult cgal_mesh2(const RegionInput& in, bool lloyd);

/// CGAL isotropic_remeshing, 10 iterations (from the grid's resolution 3 fall short), to target_mm, of the
/// region's full-resolution grid mesh (every grid point inside the region, joined to the boundary nodes by a
/// CDT in the chart: two triangles per grid cell away from the boundary), the boundary and the internal lines
/// protected.
PeerResult cgal_isotropic(const RegionInput& in);

/// CGAL edge_collapse with Garland-Heckbert plane quadrics of the same grid mesh, stopped at `vertices`
/// vertices, boundary and line edges constrained (their nodes stay).
PeerResult cgal_decimation(const RegionInput& in, std::size_t vertices);

namespace detail {

/// A mesh of one region from peer output in the chart: `uv` unwrapped, `xyz` per node, `boundary` per node
/// (index into in.uv, or -1 for a node the peer placed), triangles in any orientation (made
/// counter-clockwise in the chart here).
meshing::TriangleMesh region_mesh(const RegionInput& in, const std::vector<Vec2>& uv,
                                  const std::vector<Vec3>& xyz, const std::vector<int>& boundary,
                                  std::vector<std::array<int, 3>> triangles);

/// The region's full-resolution grid mesh (as cgal_isotropic starts from): every grid point inside the
/// region joined to the boundary nodes by a CDT in the chart. Per node its 3D point and its boundary index
/// (into in.uv, or -1 for a grid point), and its triangles, counter-clockwise in the chart.
struct GridTriangulation {
  std::vector<Vec3> xyz;
  std::vector<int> boundary;
  std::vector<std::array<int, 3>> triangles;
  std::size_t grid_points = 0;
};
GridTriangulation grid_triangulation(const RegionInput& in);

/// The boundary node at exactly this chart position, or -1 (peers copy the coordinates they were given).
class BoundaryLookup {
 public:
  explicit BoundaryLookup(const RegionInput& in);
  int find(double u, double v) const;
  int find(const Vec3& xyz) const;

 private:
  std::vector<std::pair<std::array<double, 2>, int>> by_uv_;
  std::vector<std::pair<std::array<double, 3>, int>> by_xyz_;
};

}  // namespace detail

}  // namespace scanmesh::bench

#pragma once
// The unmeshed region's constrained Delaunay triangulation and the chart it lives in (docs/meshing.md,
// "The advancing front": Chart, R survives). Included by the front and this module's own source only:
// CGAL's headers are slow to compile.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <array>
#include <memory>
#include <numbers>
#include <vector>

#include "mesher_state.hpp"

namespace scanmesh::meshing {

// The unmeshed region's constrained Delaunay triangulation lives in a chart of the cylinder:
//  - a region that leaves some stretch of angle free is cut open there: the chart is index space itself,
//    u unwrapped from the cut, so the CDT is index space's exactly;
//  - a band around the cylinder (or a region that covers every angle) goes through the conformal map
//    (u, v) -> exp(2 pi (v - v0) / P) (cos(2 pi u / P), -sin(2 pi u / P)), which takes the periodic index
//    space onto an annulus with no seam, keeps orientation and angles, and so is index space's Delaunay up
//    to second order in the triangle size.
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_2;
struct FaceInfo {
  bool domain = true;   // inside the region being meshed (faces created by insertions always are)
  bool meshed = false;  // already one of the front's triangles
};
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel>;
using FaceBase0 = CGAL::Triangulation_face_base_with_info_2<FaceInfo, Kernel>;
using FaceBase = CGAL::Constrained_triangulation_face_base_2<Kernel, FaceBase0>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase, FaceBase>;
using Cdt =
    CGAL::Constrained_Delaunay_triangulation_2<Kernel, Tds,
                                               CGAL::No_constraint_intersection_requiring_constructions_tag>;
using VertexHandle = Cdt::Vertex_handle;
using FaceHandle = Cdt::Face_handle;

// The arc chart's v (ArcGrid, docs/meshing.md "The chart's metric"): at every whole (u, v) of a box over the
// region, the surface's arc length down its column from the box's first row, in units of the region's
// typical u step in mm. Between whole (u, v) it is bilinear. Increasing in v along every column, so the map
// (u, v) -> (u, v') folds nowhere: each cell goes to a trapezoid with vertical sides. Where a column steps
// over an occluded ledge (under a jaw, a nose or an ear), v' grows by the ledge's depth, so the chart holds
// the ledge as the surface does instead of as one row's sliver.
struct ArcGrid {
  int i0 = 0, j0 = 0;     // the first column (unwrapped as the chart unwraps u) and row
  int w = 0, h = 0;       // columns i0 .. i0 + w and rows j0 .. j0 + h
  std::vector<double> v;  // per whole (u, v), row-major: the chart's v there
  double centre = 0;      // the v' the annulus chart puts on its unit circle

  double at(double u, double vv) const {
    const double fu = std::clamp(u - i0, 0.0, double(w));
    const int i = std::min(int(fu), w - 1);
    const double su = fu - i;
    const double fv = vv - j0;
    const int j = std::clamp(int(std::floor(fv)), 0, h - 1);
    const double sv = fv - j;  // beyond the box: extended along its first or last row's slope
    const auto node = [&](int a, int b) { return v[std::size_t(b) * std::size_t(w + 1) + std::size_t(a)]; };
    const double lo = (1 - su) * node(i, j) + su * node(i + 1, j);
    const double hi = (1 - su) * node(i, j + 1) + su * node(i + 1, j + 1);
    return lo + sv * (hi - lo);
  }
};

// The conformal chart (FlatGrid, docs/meshing.md "The conformal chart"): at every whole (u, v) of a box over
// the region, the point a least-squares conformal flattening of the scan's surface over the box puts there,
// in units of the region's typical u step; bilinear between. Where a wall crosses the columns (an ear's
// rim, a nose's flank), one column holds many millimetres of surface, which neither the scaled chart nor
// the arc chart (which stretches the columns only) gives room to; the conformal chart holds it at its
// width, and its circles are the surface's to first order everywhere, not only on average.
struct FlatGrid {
  int i0 = 0, j0 = 0;                    // the first column (unwrapped as the chart unwraps u) and row
  int w = 0, h = 0;                      // samples at columns i0 + step * (0 .. w), rows j0 + step * (0 .. h)
  int step = 1;                          // whole (u, v) between samples (more than one in a large box)
  std::vector<std::array<double, 2>> p;  // per sample, row-major: the chart's point there

  Point at(double u, double vv) const {
    // Inside the box, bilinear; beyond it, extended along the edge cells' own slopes.
    const double fu = (u - i0) / step, fv = (vv - j0) / step;
    const int i = std::clamp(int(std::floor(fu)), 0, w - 1);
    const int j = std::clamp(int(std::floor(fv)), 0, h - 1);
    const double su = fu - i, sv = fv - j;
    const auto node = [&](int a, int b) -> const std::array<double, 2>& {
      return p[std::size_t(b) * std::size_t(w + 1) + std::size_t(a)];
    };
    const auto mix = [&](int k) {
      const double lo = (1 - su) * node(i, j)[std::size_t(k)] + su * node(i + 1, j)[std::size_t(k)];
      const double hi = (1 - su) * node(i, j + 1)[std::size_t(k)] + su * node(i + 1, j + 1)[std::size_t(k)];
      return lo + sv * (hi - lo);
    };
    return {mix(0), mix(1)};
  }
};

struct Chart {
  bool annulus = true;
  double k = 0, v0 = 0, u0 = 0, period = 0;
  double stretch = 1;  // v's scale against u: the region's typical mm per v step over mm per u step
  std::shared_ptr<const ArcGrid> arc;    // when set, v' comes from it instead of stretch * v
  std::shared_ptr<const FlatGrid> flat;  // when set (cut charts only), the chart's point comes from it
  Chart() = default;
  Chart(int n_angle, int n_height, double v_stretch)
      : k(2.0 * std::numbers::pi / n_angle), v0(0.5 * (n_height - 1)), period(n_angle), stretch(v_stretch) {}
  /// Index space cut open at u = cut (u unwrapped into [cut, cut + P)).
  static Chart cut_at(int n_angle, int n_height, double v_stretch, double cut) {
    Chart c(n_angle, n_height, v_stretch);
    c.annulus = false;
    c.u0 = cut;
    return c;
  }
  /// u as the chart unwraps it: into [u0, u0 + P) for a cut chart, [0, P) for the annulus.
  double unwrapped_u(double u) const {
    double w = std::fmod(u - u0, period);
    if (w < 0) w += period;
    return u0 + w;
  }
  Point operator()(const Vec2& uv) const {
    const double u = unwrapped_u(uv.x());
    if (!annulus) {
      if (flat) return flat->at(u, uv.y());
      return {u, arc ? arc->at(u, uv.y()) : stretch * uv.y()};
    }
    const double rho = std::exp(k * (arc ? arc->at(u, uv.y()) - arc->centre : stretch * (uv.y() - v0)));
    return {rho * std::cos(k * uv.x()), -rho * std::sin(k * uv.x())};
  }
};

// The chart a region is meshed in (see Chart): cut open in the middle of the widest stretch of angle its
// boundary nodes leave free, where no boundary chord crosses; the annulus when the region wraps around the
// cylinder or no such cut exists. v is scaled by `stretch` (Construction::chart_stretch).
Chart chart_for(const RegionMap& map, const Region& reg, const std::vector<LocalNode>& nodes,
                const std::vector<std::array<int, 2>>& chords, double stretch);

// The box of whole (u, v) a region's grid charts cover: the columns and rows its nodes span, two more each
// way (every column for the annulus), u unwrapped as `chart` unwraps it.
struct GridBox {
  int i0 = 0, j0 = 0, w = 0, h = 0;
  int mid_row = 0;  // the middle of the nodes' rows, from j0
};
GridBox chart_box(const RegionMap& map, const Chart& chart, const std::vector<LocalNode>& nodes);

// The median over `cells` (a spread of a region's cells, region_cell_spread) of the 3D distance to the next
// column (mm): the unit of the arc and conformal charts. 0 where there are none.
double median_u_step(const std::vector<std::pair<int, int>>& cells, const SampleCache& cache);

// The squared log of the ratio of the singular values of the map from the surface triangle (p0, p1, p2)
// to the chart triangle (c0, c1, c2): 0 for a similarity (and where either is degenerate).
double anisotropy2(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec2& c0, const Vec2& c1,
                   const Vec2& c2);

// The mean of anisotropy2 over the two triangles of each valid cell of `cells` (a spread of a region's
// cells) in the plain chart (u, stretch * v): 0 where the plain chart is conformal.
double plain_chart_shape(const std::vector<std::pair<int, int>>& cells, const SampleCache& cache,
                         double stretch);

// The arc chart's grid for a region (see ArcGrid) in `chart` (cut or annulus): over the columns and rows its
// nodes span, two cells more each way; the u step unit the region's median of its cells' u steps in mm.
// Null where the region has no cells in the map.
std::shared_ptr<const ArcGrid> arc_grid_for(const RegionMap& map, const Region& reg, const SampleCache& cache,
                                            const Chart& chart, const std::vector<LocalNode>& nodes);

// The conformal chart's grid for a region in a cut chart (see FlatGrid): over the box arc_grid_for takes,
// the least-squares conformal map of the surface there, aligned to the plain chart. Null for the annulus,
// for a box too large to flatten quickly, or where the flattening folds a cell.
std::shared_ptr<const FlatGrid> flat_grid_for(const RegionMap& map, const Region& reg,
                                              const SampleCache& cache, const Chart& chart,
                                              const std::vector<LocalNode>& nodes);

// Whether a surviving R would still crowd the front: a node of its future link closer than half the side,
// or a front edge of the link nearer than 0.4 of the side. Measured in the chart, relative to A-B there.
bool crowds_front(const Point& r, const std::vector<Cdt::Edge>& link, const VertexHandle& a,
                  const VertexHandle& b, double side_share);

// Whether the chart segment from vertex `from` to point `to` stays clear of the front: it crosses no
// constrained edge and passes through no vertex.
bool segment_clear(const Cdt& cdt, const VertexHandle& from, const Point& to);

enum class SurfaceConflict { none, inside, crowded };

// The surface Delaunay test of a rotative R (see region_cdt.cpp).
SurfaceConflict surface_conflict(const Cdt& cdt, const std::vector<LocalNode>& nodes, const FaceHandle& f,
                                 const FaceHandle& lf, int a, int b, const Vec3& r, double side);

}  // namespace scanmesh::meshing

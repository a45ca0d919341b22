#pragma once
// The unmeshed region's constrained Delaunay triangulation and the chart it lives in (docs/meshing.md,
// "The advancing front": Chart, R survives). Included by the front and this module's own source only:
// CGAL's headers are slow to compile.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <array>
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

struct Chart {
  bool annulus = true;
  double k = 0, v0 = 0, u0 = 0, period = 0;
  double stretch = 1;  // v's scale against u: the region's typical mm per v step over mm per u step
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
  Point operator()(const Vec2& uv) const {
    if (!annulus) {
      double u = std::fmod(uv.x() - u0, period);
      if (u < 0) u += period;
      return {u0 + u, stretch * uv.y()};
    }
    const double rho = std::exp(k * stretch * (uv.y() - v0));
    return {rho * std::cos(k * uv.x()), -rho * std::sin(k * uv.x())};
  }
};

// The chart a region is meshed in (see Chart): cut open in the middle of the widest stretch of angle its
// boundary nodes leave free, where no boundary chord crosses; the annulus when the region wraps around the
// cylinder or no such cut exists. v is scaled by `stretch` (Construction::chart_stretch).
Chart chart_for(const RegionMap& map, const Region& reg, const std::vector<LocalNode>& nodes,
                const std::vector<std::array<int, 2>>& chords, double stretch);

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

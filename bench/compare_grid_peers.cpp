// The peers that start from the scan itself: CGAL isotropic remeshing and Garland-Heckbert decimation of
// the region's full-resolution grid mesh.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Constrained_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <fmt/format.h>
#include <chrono>
#include <cmath>
#include <map>

#include "compare_peers.hpp"

namespace scanmesh::bench {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point2 = K::Point_2;
using Point3 = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point3>;
using Clock = std::chrono::steady_clock;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMS = CGAL::Surface_mesh_simplification;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct FaceInfo {
  int depth = -1;  // nesting depth inside the boundary loops: odd inside the region
};
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K>;
using Fb =
    CGAL::Triangulation_face_base_with_info_2<FaceInfo, K, CGAL::Constrained_triangulation_face_base_2<K>>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds>;

// Nesting depth of every face: 0 outside, 1 in the region, 2 in its holes.
void mark_depth(Cdt& cdt) {
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().depth = -1;
  std::vector<Cdt::Face_handle> frontier{cdt.infinite_face()}, next;
  cdt.infinite_face()->info().depth = 0;
  for (int level = 0; !frontier.empty(); ++level) {
    std::vector<Cdt::Face_handle> stack = frontier;
    next.clear();
    while (!stack.empty()) {
      const Cdt::Face_handle f = stack.back();
      stack.pop_back();
      for (int i = 0; i < 3; ++i) {
        const Cdt::Face_handle g = f->neighbor(i);
        if (g->info().depth >= 0) continue;
        if (cdt.is_constrained({f, i})) {
          next.push_back(g);
        } else {
          g->info().depth = level;
          stack.push_back(g);
        }
      }
    }
    frontier.clear();
    for (const auto& g : next) {
      if (g->info().depth >= 0) continue;
      g->info().depth = level + 1;
      frontier.push_back(g);
    }
  }
}

// The region's grid mesh: every grid point (u, v integer, in the chart) strictly inside the region and not
// within a quarter cell of a boundary edge, with the boundary nodes, triangulated by a CDT of the boundary
// in the chart -- away from the boundary that is two triangles per grid cell, as a full-resolution export
// of the scan would be. Grid points sit on the scan (Surface::position at a sample point is the sample).
// Border and internal-line edges are marked constrained.
struct GridMesh {
  Mesh mesh;
  Mesh::Property_map<Mesh::Edge_index, bool> constrained;
  std::size_t grid_points = 0;
};

GridMesh grid_mesh(const RegionInput& in) {
  Cdt cdt;
  std::vector<Cdt::Vertex_handle> vh(in.uv.size());
  for (std::size_t i = 0; i < in.uv.size(); ++i) {
    vh[i] = cdt.insert(Point2(in.uv[i].x(), in.uv[i].y()));
    vh[i]->info() = int(i);
  }
  for (const auto& loop : in.loops) {
    for (std::size_t i = 0; i < loop.size(); ++i) {
      cdt.insert_constraint(vh[std::size_t(loop[i])], vh[std::size_t(loop[(i + 1) % loop.size()])]);
    }
  }
  for (const auto& line : in.lines) {
    for (std::size_t i = 0; i + 1 < line.size(); ++i) {
      cdt.insert_constraint(vh[std::size_t(line[i])], vh[std::size_t(line[i + 1])]);
    }
  }
  mark_depth(cdt);
  // Grid points inside, found against the boundary-only CDT before any is inserted.
  double lo_u = 1e300, hi_u = -1e300, lo_v = 1e300, hi_v = -1e300;
  for (const Vec2& p : in.uv) {
    lo_u = std::min(lo_u, p.x());
    hi_u = std::max(hi_u, p.x());
    lo_v = std::min(lo_v, p.y());
    hi_v = std::max(hi_v, p.y());
  }
  std::vector<std::pair<Point2, Vec3>> inside;
  for (double v = std::ceil(lo_v); v <= hi_v; v += 1) {
    for (double u = std::ceil(lo_u); u <= hi_u; u += 1) {
      const Point2 p(u, v);
      const Cdt::Face_handle f = cdt.locate(p);
      if (cdt.is_infinite(f) || f->info().depth % 2 != 1) continue;
      bool near = false;
      for (int i = 0; i < 3 && !near; ++i) {
        if (!cdt.is_constrained({f, i})) continue;
        const Point2 &a = f->vertex(cdt.cw(i))->point(), &b = f->vertex(cdt.ccw(i))->point();
        near = CGAL::squared_distance(p, K::Segment_2(a, b)) < 0.25 * 0.25;
      }
      if (near) continue;
      const auto q = in.surface->position(u, v);
      if (q) inside.emplace_back(p, *q);
    }
  }
  std::vector<Vec3> grid_xyz;
  for (const auto& [p, q] : inside) {
    const std::size_t before = cdt.number_of_vertices();
    const Cdt::Vertex_handle v = cdt.insert(p);
    if (cdt.number_of_vertices() == before) continue;  // landed on a boundary node
    v->info() = int(in.uv.size() + grid_xyz.size());
    grid_xyz.push_back(q);
  }
  mark_depth(cdt);

  GridMesh g;
  g.grid_points = grid_xyz.size();
  std::vector<Mesh::Vertex_index> mv(in.uv.size() + grid_xyz.size(), Mesh::null_vertex());
  auto vertex = [&](const Cdt::Vertex_handle& v) {
    const int i = v->info();
    if (mv[std::size_t(i)] == Mesh::null_vertex()) {
      const Vec3 q = i < int(in.uv.size()) ? in.xyz[std::size_t(i)] : grid_xyz[std::size_t(i) - in.uv.size()];
      mv[std::size_t(i)] = g.mesh.add_vertex(Point3(q.x(), q.y(), q.z()));
    }
    return mv[std::size_t(i)];
  };
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (f->info().depth % 2 != 1) continue;
    g.mesh.add_face(vertex(f->vertex(0)), vertex(f->vertex(1)), vertex(f->vertex(2)));
  }
  g.constrained = g.mesh.add_property_map<Mesh::Edge_index, bool>("e:constrained", false).first;
  for (auto e = cdt.finite_edges_begin(); e != cdt.finite_edges_end(); ++e) {
    if (!cdt.is_constrained(*e)) continue;
    const int a = e->first->vertex(cdt.cw(e->second))->info(),
              b = e->first->vertex(cdt.ccw(e->second))->info();
    const auto va = mv[std::size_t(a)], vb = mv[std::size_t(b)];
    if (va == Mesh::null_vertex() || vb == Mesh::null_vertex()) continue;
    const auto h = g.mesh.halfedge(va, vb);
    if (h != Mesh::null_halfedge()) g.constrained[g.mesh.edge(h)] = true;
  }
  return g;
}

// The peer's own 3D output as a region mesh: boundary nodes recognised by their exact position (both peers
// keep them where they were), every other vertex's (u, v) from Surface::parameter_of, unwrapped into the
// chart next to the region.
PeerResult to_result(const RegionInput& in, const Mesh& mesh, PeerResult out) {
  const detail::BoundaryLookup lookup(in);
  const double period = in.n_angle;
  const double ref_u =
      in.min_u + 0.5 * in.table_w;  // the chart's middle: every vertex lies within half a turn
  std::map<Mesh::Vertex_index, int> index_of;
  std::vector<Vec2> uv;
  std::vector<Vec3> xyz;
  std::vector<int> boundary;
  for (const auto v : mesh.vertices()) {
    const Point3& p = mesh.point(v);
    const Vec3 q(p.x(), p.y(), p.z());
    const int b = lookup.find(q);
    Vec2 t = b >= 0 ? in.uv[std::size_t(b)] : in.surface->parameter_of(q);
    t.x() += std::round((ref_u - t.x()) / period) * period;
    index_of[v] = int(uv.size());
    uv.push_back(t);
    xyz.push_back(q);
    boundary.push_back(b);
  }
  std::vector<std::array<int, 3>> triangles;
  for (const auto f : mesh.faces()) {
    std::array<int, 3> t{};
    std::size_t k = 0;
    for (const auto v : mesh.vertices_around_face(mesh.halfedge(f))) {
      if (k < 3) t[k] = index_of[v];
      ++k;
    }
    if (k == 3) triangles.push_back(t);
  }
  if (triangles.empty()) {
    out.failure = "no triangles left";
  } else {
    out.mesh = detail::region_mesh(in, uv, xyz, boundary, std::move(triangles));
  }
  return out;
}

}  // namespace

namespace detail {

GridTriangulation grid_triangulation(const RegionInput& in) {
  const GridMesh g = grid_mesh(in);
  const BoundaryLookup lookup(in);
  GridTriangulation t;
  t.grid_points = g.grid_points;
  std::map<Mesh::Vertex_index, int> index_of;
  for (const auto v : g.mesh.vertices()) {
    const Point3& p = g.mesh.point(v);
    const Vec3 q(p.x(), p.y(), p.z());
    index_of[v] = int(t.xyz.size());
    t.xyz.push_back(q);
    t.boundary.push_back(lookup.find(q));
  }
  for (const auto f : g.mesh.faces()) {
    std::array<int, 3> tri{};
    std::size_t k = 0;
    for (const auto v : g.mesh.vertices_around_face(g.mesh.halfedge(f))) {
      if (k < 3) tri[k] = index_of[v];
      ++k;
    }
    if (k == 3) t.triangles.push_back(tri);
  }
  return t;
}

}  // namespace detail

PeerResult cgal_isotropic(const RegionInput& in) {
  PeerResult out;
  const auto t_setup = Clock::now();
  GridMesh g = grid_mesh(in);
  out.setup_seconds = since(t_setup);
  // protect_constraints keeps every boundary node and edge (CGAL asks that no protected edge be longer
  // than 4/3 of the target, which the boundary initialization's chords are not).
  double longest = 0;
  for (const auto e : g.mesh.edges()) {
    if (!g.constrained[e]) continue;
    const auto h = g.mesh.halfedge(e);
    longest = std::max(longest, std::sqrt(CGAL::squared_distance(g.mesh.point(g.mesh.source(h)),
                                                                 g.mesh.point(g.mesh.target(h)))));
  }
  if (longest > 4.0 / 3.0 * in.target_mm) {
    out.note += fmt::format("a boundary edge of {:.2f} mm exceeds 4/3 of the target; ", longest);
  }
  const auto t = Clock::now();
  PMP::isotropic_remeshing(faces(g.mesh), in.target_mm, g.mesh,
                           PMP::parameters::number_of_iterations(10)
                               .edge_is_constrained_map(g.constrained)
                               .protect_constraints(true));
  out.seconds = since(t);
  g.mesh.collect_garbage();
  out.note += fmt::format("grid mesh of {} grid points; ", g.grid_points);
  return to_result(in, g.mesh, std::move(out));
}

namespace {

// Stops the collapse once the mesh is down to the given vertex count (each collapse removes one vertex).
struct VertexCountStop {
  const Mesh* mesh;
  std::size_t vertices;
  template <typename F, typename Profile>
  bool operator()(const F&, const Profile&, std::size_t, std::size_t) const {
    return mesh->number_of_vertices() <= vertices;
  }
};

}  // namespace

PeerResult cgal_decimation(const RegionInput& in, std::size_t vertices) {
  PeerResult out;
  const auto t_setup = Clock::now();
  GridMesh g = grid_mesh(in);
  out.setup_seconds = since(t_setup);
  const std::size_t start = g.mesh.number_of_vertices();
  if (start <= vertices) {
    out.failure = fmt::format("grid mesh has only {} vertices, not more than the {} asked", start, vertices);
    return out;
  }
  using Policies = SMS::GarlandHeckbert_plane_policies<Mesh, K>;
  using Placement = SMS::Constrained_placement<Policies::Get_placement, decltype(g.constrained)>;
  const auto t = Clock::now();
  Policies gh(g.mesh);
  const Placement placement(g.constrained, gh.get_placement());
  SMS::edge_collapse(g.mesh, VertexCountStop{&g.mesh, vertices},
                     CGAL::parameters::get_cost(gh.get_cost())
                         .get_placement(placement)
                         .edge_is_constrained_map(g.constrained));
  out.seconds = since(t);
  g.mesh.collect_garbage();
  if (g.mesh.number_of_vertices() != vertices) {
    out.note += fmt::format("stopped at {} vertices (asked {}); ", g.mesh.number_of_vertices(), vertices);
  }
  out.note += fmt::format("from {} grid points; ", g.grid_points);
  return to_result(in, g.mesh, std::move(out));
}

}  // namespace scanmesh::bench

// CGAL Mesh_2 as a peer: Delaunay refinement of the region's boundary CDT in the chart, optionally Lloyd.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_mesh_face_base_2.h>
#include <CGAL/Delaunay_mesh_size_criteria_2.h>
#include <CGAL/Delaunay_mesh_vertex_base_2.h>
#include <CGAL/Delaunay_mesher_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/lloyd_optimize_mesh_2.h>

#include <fmt/format.h>
#include <chrono>
#include <list>
#include <map>

#include "compare_peers.hpp"

namespace scanmesh::bench {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Delaunay_mesh_vertex_base_2<K>;
using Fb = CGAL::Delaunay_mesh_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds>;
using Point = K::Point_2;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Delaunay_mesh_size_criteria_2 with its one size bound made local: a triangle is too big when its longest
// edge exceeds RegionInput::size_uv at its centroid. The shape rule (squared sine of the smallest angle
// below the bound) and the priority order are the base class's.
class LocalSizeCriteria : public CGAL::Delaunay_mesh_size_criteria_2<Cdt> {
  using Base = CGAL::Delaunay_mesh_size_criteria_2<Cdt>;

 public:
  using Quality = Base::Quality;
  LocalSizeCriteria(double shape_bound, const RegionInput& in)
      : CGAL::Delaunay_mesh_criteria_2<Cdt>(shape_bound), Base(shape_bound, 0.0), in_(&in) {}

  class Is_bad : public Base::Is_bad {
   public:
    Is_bad(double shape_bound, const RegionInput& in, const K& geom)
        : Base::Is_bad(shape_bound, 0.0, geom), in_(&in) {}
    CGAL::Mesh_2::Face_badness operator()(const Quality q) const { return Base::Is_bad::operator()(q); }
    CGAL::Mesh_2::Face_badness operator()(const Cdt::Face_handle& fh, Quality& q) const {
      const CGAL::Mesh_2::Face_badness shape = Base::Is_bad::operator()(fh, q);  // size bound 0: shape only
      const Point &a = fh->vertex(0)->point(), &b = fh->vertex(1)->point(), &c = fh->vertex(2)->point();
      const double longest2 = std::max(
          {CGAL::squared_distance(a, b), CGAL::squared_distance(b, c), CGAL::squared_distance(c, a)});
      const double s = in_->size_uv((a.x() + b.x() + c.x()) / 3, (a.y() + b.y() + c.y()) / 3);
      q.second = longest2 / (s * s);
      if (q.size() > 1) {
        q.first = 1;
        return CGAL::Mesh_2::IMPERATIVELY_BAD;
      }
      return shape;
    }

   private:
    const RegionInput* in_;
  };
  Is_bad is_bad_object() const { return Is_bad(this->bound(), *in_, this->traits); }

 private:
  const RegionInput* in_;
};

// A point inside every hole of the region: the centroid of one face of each (faces at even nesting depth
// > 0 of the boundary's CDT), so that the mesher and Lloyd leave the holes empty.
std::list<Point> hole_seeds(const RegionInput& in) {
  Cdt cdt;
  for (const auto& loop : in.loops) {
    for (std::size_t i = 0; i < loop.size(); ++i) {
      const Vec2 &p = in.uv[std::size_t(loop[i])], &q = in.uv[std::size_t(loop[(i + 1) % loop.size()])];
      cdt.insert_constraint(Point(p.x(), p.y()), Point(q.x(), q.y()));
    }
  }
  std::map<Cdt::Face_handle, int> depth;
  std::vector<Cdt::Face_handle> frontier{cdt.infinite_face()}, next;
  depth[cdt.infinite_face()] = 0;
  std::list<Point> seeds;
  for (int level = 0; !frontier.empty(); ++level) {
    // Flood the current level across unconstrained edges, collecting the faces beyond constrained ones.
    std::vector<Cdt::Face_handle> stack = frontier;
    next.clear();
    while (!stack.empty()) {
      const Cdt::Face_handle f = stack.back();
      stack.pop_back();
      for (int i = 0; i < 3; ++i) {
        const Cdt::Face_handle g = f->neighbor(i);
        if (depth.count(g) != 0) continue;
        if (cdt.is_constrained({f, i})) {
          next.push_back(g);
        } else {
          depth[g] = level;
          stack.push_back(g);
        }
      }
    }
    frontier.clear();
    for (const auto& g : next) {
      if (depth.count(g) != 0) continue;
      depth[g] = level + 1;
      frontier.push_back(g);
      if ((level + 1) % 2 == 0)
        seeds.push_back(CGAL::centroid(g->vertex(0)->point(), g->vertex(1)->point(), g->vertex(2)->point()));
    }
  }
  return seeds;
}

}  // namespace

PeerResult cgal_mesh2(const RegionInput& in, bool lloyd) {
  PeerResult out;
  const std::list<Point> seeds = hole_seeds(in);
  const auto t = Clock::now();
  Cdt cdt;
  std::vector<Cdt::Vertex_handle> vh(in.uv.size());
  for (std::size_t i = 0; i < in.uv.size(); ++i) vh[i] = cdt.insert(Point(in.uv[i].x(), in.uv[i].y()));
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
  CGAL::refine_Delaunay_mesh_2(cdt, seeds.begin(), seeds.end(), LocalSizeCriteria(0.125, in), false);
  if (lloyd) {
    CGAL::lloyd_optimize_mesh_2(cdt, CGAL::parameters::max_iteration_number = 10,
                                CGAL::parameters::seeds_begin = seeds.begin(),
                                CGAL::parameters::seeds_end = seeds.end());
  }
  out.seconds = since(t);

  const detail::BoundaryLookup lookup(in);
  std::map<Cdt::Vertex_handle, int> index_of;
  std::vector<Vec2> uv;
  std::vector<Vec3> xyz;
  std::vector<int> boundary;
  std::vector<std::array<int, 3>> triangles;
  std::size_t on_constraint_added = 0, unplaced = 0;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (!f->is_in_domain()) continue;
    std::array<int, 3> tri{};
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const Cdt::Vertex_handle v = f->vertex(k);
      auto it = index_of.find(v);
      if (it == index_of.end()) {
        const Point& p = v->point();
        const int b = lookup.find(p.x(), p.y());
        const auto q =
            b >= 0 ? std::optional<Vec3>(in.xyz[std::size_t(b)]) : in.surface->position(p.x(), p.y());
        if (!q) {
          ++unplaced;
          index_of[v] = -1;
          ok = false;
          continue;
        }
        if (b < 0 && cdt.are_there_incident_constraints(v)) ++on_constraint_added;
        it = index_of.emplace(v, int(uv.size())).first;
        uv.emplace_back(p.x(), p.y());
        xyz.push_back(*q);
        boundary.push_back(b);
      }
      ok = ok && it->second >= 0;
      tri[std::size_t(k)] = it->second;
    }
    if (ok) triangles.push_back(tri);
  }
  // Delaunay refinement splits boundary edges a circumcentre would encroach on: those Steiner points are
  // Mesh_2's own, and the mesh no longer matches its neighbours there. Say how many.
  if (on_constraint_added > 0)
    out.note += fmt::format("{} nodes added on the boundary; ", on_constraint_added);
  if (unplaced > 0) out.note += fmt::format("{} nodes over void dropped; ", unplaced);
  if (triangles.empty()) {
    out.failure = "Mesh_2 made no triangles";
  } else {
    out.mesh = detail::region_mesh(in, uv, xyz, boundary, std::move(triangles));
  }
  return out;
}

}  // namespace scanmesh::bench

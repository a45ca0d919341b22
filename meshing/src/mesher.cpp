#include "scanmesh/meshing/mesher.hpp"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>
#include <numeric>
#include <random>
#include <thread>
#include <unordered_map>

#include "front.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"
#include "scanmesh/meshing/mesh_edit.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "size_field.hpp"

namespace scanmesh::meshing {

const char* to_string(ConstructionMode mode) noexcept {
  return mode == ConstructionMode::planar ? "2d" : "rotative";
}

ConstructionMode parse_construction_mode(std::string_view text) {
  if (text == "2d") return ConstructionMode::planar;
  if (text == "rotative") return ConstructionMode::rotative;
  throw ArgumentError(fmt::format("unknown construction mode '{}': expected 2d or rotative", text));
}

const char* to_string(MeshFailure failure) noexcept {
  switch (failure) {
    case MeshFailure::none:
      return "none";
    case MeshFailure::boundary_without_nodes:
      return "boundary_without_nodes";
    case MeshFailure::no_boundary:
      return "no_boundary";
    case MeshFailure::boundary_collapses:
      return "boundary_collapses";
    case MeshFailure::nodes_coincide:
      return "nodes_coincide";
    case MeshFailure::boundary_crosses_itself:
      return "boundary_crosses_itself";
    case MeshFailure::boundary_edge_lost:
      return "boundary_edge_lost";
    case MeshFailure::boundary_edge_repeated:
      return "boundary_edge_repeated";
    case MeshFailure::boundary_open:
      return "boundary_open";
    case MeshFailure::step_limit:
      return "step_limit";
    case MeshFailure::over_budget:
      return "over_budget";
    case MeshFailure::internal:
      return "internal";
  }
  return "internal";
}

namespace {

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

double wrap_u(double u, double period) {
  double w = std::fmod(u, period);
  if (w < 0) w += period;
  if (w >= period) w -= period;
  return w;
}

// p with its u moved by whole periods to lie within half a period of ref's.
Vec2 unwrapped_near(const Vec2& p, const Vec2& ref, double period) {
  return {p.x() + std::round((ref.x() - p.x()) / period) * period, p.y()};
}

// The midpoint of a-b in index space, across the seam when that is the shorter way.
Vec2 midpoint_uv(const Vec2& a, const Vec2& b, double period) {
  return 0.5 * (a + unwrapped_near(b, a, period));
}

// How many triangles the size field asks for over the triangle a-b-c (index space unwrapped, with its
// surface points): the integral of 1 / (sqrt(3)/4 h^2), halving the triangle's sides on the surface until
// the size over each piece is nearly constant.
double wanted_triangles(const Surface& surface, const SizeField& size, const std::array<Vec2, 3>& uv,
                        const std::array<Vec3, 3>& xyz, int depth) {
  const double area = 0.5 * (xyz[1] - xyz[0]).cross(xyz[2] - xyz[0]).norm();
  const double ha = size.at(uv[0]), hb = size.at(uv[1]), hc = size.at(uv[2]);
  const double longest =
      std::max({(xyz[1] - xyz[0]).norm(), (xyz[2] - xyz[1]).norm(), (xyz[0] - xyz[2]).norm()});
  // A piece is integrated whole once the size over it is nearly constant and it is short enough for its
  // chord triangle's area to be the surface's.
  constexpr double kFlatPieceMm = 20;
  if (depth == 0 || (std::max({ha, hb, hc}) < 1.25 * std::min({ha, hb, hc}) && longest < kFlatPieceMm)) {
    const double inv = (1 / (ha * ha) + 1 / (hb * hb) + 1 / (hc * hc)) / 3;
    return area * inv / (std::sqrt(3.0) / 4);
  }
  std::array<Vec2, 3> mid_uv;
  std::array<Vec3, 3> mid_xyz;
  for (int k = 0; k < 3; ++k) {
    const int l = (k + 1) % 3;
    mid_uv[std::size_t(k)] = 0.5 * (uv[std::size_t(k)] + uv[std::size_t(l)]);
    const auto p = surface.position(mid_uv[std::size_t(k)].x(), mid_uv[std::size_t(k)].y());
    mid_xyz[std::size_t(k)] = p ? *p : Vec3(0.5 * (xyz[std::size_t(k)] + xyz[std::size_t(l)]));
  }
  double n = wanted_triangles(surface, size, {uv[0], mid_uv[0], mid_uv[2]}, {xyz[0], mid_xyz[0], mid_xyz[2]},
                              depth - 1);
  n += wanted_triangles(surface, size, {mid_uv[0], uv[1], mid_uv[1]}, {mid_xyz[0], xyz[1], mid_xyz[1]},
                        depth - 1);
  n += wanted_triangles(surface, size, {mid_uv[2], mid_uv[1], uv[2]}, {mid_xyz[2], mid_xyz[1], xyz[2]},
                        depth - 1);
  n += wanted_triangles(surface, size, mid_uv, mid_xyz, depth - 1);
  return n;
}

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27U)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31U);
}

// A region this small (mm^2) has no area to mesh: a sliver between lines that overlap to rounding.
constexpr double kNoArea_mm2 = 1e-6;

// The automatic triangle budget (MesherOptions::max_triangles = 0) is never below this, so that a small
// grid of a smooth surface can still be meshed finer than its samples.
constexpr std::size_t kLeastTriangleBudget = 250'000;

// The least gamma an S or a lowered R may give before the mesher looks for another choice.
constexpr double kMinGamma = 0.15;

// How much longer a v step is than a u step on the region's surface, from the first fundamental form at its
// boundary nodes: the median of sqrt(G / E). Scaling the chart's v by it makes the chart's circles the
// surface's on average over the region, so the CDT's empty-circle test (and with it S) is the surface's
// rather than index space's, whose cells on a scan are often 2 : 1. The median keeps steep flanks, where
// G grows without bound, from setting it.
template <class Nodes>
double v_stretch(const Surface& surface, const Nodes& nodes) {
  std::vector<double> ratio;
  ratio.reserve(nodes.size());
  for (const auto& n : nodes) {
    const auto t = surface.tangents(n.uv.x(), std::clamp(n.uv.y(), surface.v_min(), surface.v_max()));
    if (!t) continue;
    const double su = t->du.norm(), sv = t->dv.norm();
    if (su > 0 && sv > 0 && std::isfinite(sv / su)) ratio.push_back(sv / su);
  }
  if (ratio.empty()) return 1.0;
  const auto mid = ratio.begin() + std::ptrdiff_t(ratio.size() / 2);
  std::nth_element(ratio.begin(), mid, ratio.end());
  constexpr double kMaxStretch = 8;
  return std::clamp(*mid, 1 / kMaxStretch, kMaxStretch);
}

// The chart a region is meshed in (see Chart): cut open in the middle of the widest stretch of angle its
// boundary nodes leave free, where no boundary chord crosses; the annulus when the region wraps around the
// cylinder or no such cut exists.
template <class Nodes>
Chart chart_for(const Surface& surface, const RegionMap& map, const Region& reg, const Nodes& nodes,
                const std::vector<std::array<int, 2>>& chords, bool metric) {
  const double period = map.n_angle;
  const double stretch = metric ? v_stretch(surface, nodes) : 1.0;
  const Chart annulus(map.n_angle, map.n_height, stretch);
  for (const BoundaryCycle& cycle : reg.boundaries) {
    if (cycle.kind == BoundaryCycle::Kind::wrap) return annulus;
  }
  std::vector<double> us;
  us.reserve(nodes.size());
  for (const auto& n : nodes) us.push_back(wrap_u(n.uv.x(), period));
  if (us.empty()) return annulus;
  std::sort(us.begin(), us.end());
  double gap = us.front() + period - us.back(), cut = us.back() + 0.5 * gap;
  for (std::size_t i = 1; i < us.size(); ++i) {
    if (us[i] - us[i - 1] > gap) {
      gap = us[i] - us[i - 1];
      cut = us[i - 1] + 0.5 * gap;
    }
  }
  cut = wrap_u(cut, period);
  if (gap < 1.0) return annulus;
  for (const auto& [p, q] : chords) {
    const double up = nodes[std::size_t(p)].uv.x();
    double uq = nodes[std::size_t(q)].uv.x();
    uq += std::round((up - uq) / period) * period;
    const double lo = std::min(up, uq), hi = std::max(up, uq);
    const double c =
        cut + std::ceil((lo - cut) / period) * period;  // the first copy of the cut at or above lo
    if (c <= hi) return annulus;
  }
  return Chart::cut_at(map.n_angle, map.n_height, stretch, cut);
}

// A node of the region being meshed: the boundary's own (global id >= 0) or one the front placed.
struct LocalNode {
  Vec2 uv;  // u in [0, period)
  Vec3 xyz;
  double size = 0;
  int global = -1;              // boundary node id, -1 for a new node
  bool over_tolerance = false;  // a rotative R whose new edges sag more than the region allows
};

}  // namespace

// One region's triangles and new nodes: what a remesh replaces.
struct RegionPart {
  std::vector<LocalNode> nodes;               // boundary nodes first (global >= 0), then new ones
  std::vector<std::array<int, 3>> triangles;  // local ids
  RegionMeshReport report;
};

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
  void front_mesh(int region, const SizeField& size, std::uint64_t attempt = 0);
  void valid_front_mesh(int region, const SizeField& size);
  std::size_t inverted_triangles(const RegionPart& part) const;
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

void RegionMesher::State::build_boundary_nodes() {
  const double period = map->n_angle;
  std::vector<int> endpoint_node(map->endpoints.size(), -1);
  chains.assign(map->segments.size(), {});
  auto add = [&](const Vec2& uv, const Vec3& xyz, double size, NodeOrigin origin) {
    b_uv.emplace_back(wrap_u(uv.x(), period), uv.y());
    b_xyz.push_back(xyz);
    b_size.push_back(size);
    b_origin.push_back(origin);
    return int(b_uv.size()) - 1;
  };
  for (std::size_t s = 0; s < map->segments.size(); ++s) {
    const SegmentNodes& sn = boundary.segments[s];
    if (sn.uv.size() < 2) continue;
    const Segment& seg = map->segments[s];
    auto& chain = chains[s];
    const std::size_t n = sn.uv.size();
    for (std::size_t i = 0; i < n; ++i) {
      const bool first = i == 0, last = i + 1 == n;
      if (first || last) {
        const int e = first ? seg.start : seg.end;
        if (endpoint_node[std::size_t(e)] < 0) {
          endpoint_node[std::size_t(e)] = add(sn.uv[i], sn.xyz[i], boundary.endpoint_size_mm[std::size_t(e)],
                                              {NodeOrigin::Kind::endpoint, e});
        }
        chain.push_back(endpoint_node[std::size_t(e)]);
      } else {
        // The local size: the mean of the two chords the node joins, which the initialization made
        // equal to the graded size there.
        const double size = 0.5 * ((sn.xyz[i] - sn.xyz[i - 1]).norm() + (sn.xyz[i + 1] - sn.xyz[i]).norm());
        chain.push_back(add(sn.uv[i], sn.xyz[i], size, {NodeOrigin::Kind::segment, int(s)}));
      }
    }
  }
}

namespace {

// The apex of the ideal triangle on A->B in the construction mode's own space. Returns false when there is
// none on the surface.
bool ideal_node(const Surface& surface, ConstructionMode mode, const RotativeOptions& rot, const LocalNode& a,
                const LocalNode& b_in, double side_mm, LocalNode& out) {
  const double period = surface.period_u();
  LocalNode b = b_in;
  b.uv.x() += std::round((a.uv.x() - b.uv.x()) / period) * period;
  if (mode == ConstructionMode::rotative) {
    const auto r = rotative_apex(surface, {a.uv, a.xyz}, {b.uv, b.xyz}, side_mm, rot);
    if (!r) return false;
    out.uv = {wrap_u(r->node.uv.x(), period), r->node.uv.y()};
    out.xyz = r->node.xyz;
    out.size = r->side_mm;
    out.over_tolerance = !r->within_tolerance;
    return true;
  }
  // 2d: the equilateral triangle in index space, its side scaled by the edge's own mm per index unit.
  const Vec2 ab = b.uv - a.uv;
  const double len_uv = ab.norm();
  const double len_mm = (b.xyz - a.xyz).norm();
  if (!(len_uv > 0) || !(len_mm > 0)) return false;
  const double side_uv = side_mm * len_uv / len_mm;
  const double height = std::sqrt(std::max(0.0, side_uv * side_uv - 0.25 * len_uv * len_uv));
  const Vec2 r = 0.5 * (a.uv + b.uv) + height * Vec2(-ab.y(), ab.x()) / len_uv;
  if (r.y() < surface.v_min() || r.y() > surface.v_max()) return false;
  const auto p = surface.position(r.x(), r.y());
  if (!p) return false;
  out.uv = {wrap_u(r.x(), period), r.y()};
  out.xyz = *p;
  out.size = side_mm;
  return true;
}

}  // namespace

bool figure5_prefers_s(const Vec3& a, const Vec3& b, const Vec3& r, const Vec3& s, double l1, double l2) {
  const Vec3 m = 0.5 * (a + b);
  const double base = (b - a).norm();
  const Vec3 t = (b - a) / base;
  Vec3 n = (r - m) - (r - m).dot(t) * t;
  const double h_r = n.norm();
  if (!(h_r > 0)) return false;
  n /= h_r;
  const double h_s = (s - m).dot(n);
  const double off = ((s - m) - h_s * n).norm();
  return h_s >= l1 * h_r && h_s <= h_r / l1 && off <= l2 * base;
}

std::optional<Vec3> figure5_circumcentre(const Vec3& a, const Vec3& b, const Vec3& r, const Vec3& s,
                                         double l1) {
  const Vec3 m = 0.5 * (a + b);
  const Vec3 ab = b - a, as = s - a;
  const Vec3 nrm = ab.cross(as);
  const double n2 = nrm.squaredNorm();
  const double base = ab.norm();
  if (!(n2 > 1e-18 * ab.squaredNorm() * as.squaredNorm()) || !(base > 0)) return std::nullopt;
  const Vec3 t = ab / base;
  Vec3 up = (r - m) - (r - m).dot(t) * t;
  const double h_r = up.norm();
  if (!(h_r > 0)) return std::nullopt;
  up /= h_r;
  const Vec3 c = a + (as.squaredNorm() * nrm.cross(ab) + ab.squaredNorm() * as.cross(nrm)) / (2.0 * n2);
  const double rho = (c - a).norm(), side = (r - a).norm();
  const double h_c = (c - m).dot(up);
  if (h_c >= l1 * h_r && rho >= l1 * side && rho <= side / l1) return c;
  return std::nullopt;
}

namespace {

// Whether a surviving R would still crowd the front: a node of its future link closer than half the side,
// or a front edge of the link nearer than 0.4 of the side (R would make a sliver with it later, which no
// choice could then avoid). Measured in the chart, relative to the edge A-B there.
bool crowds_front(const Point& r, const std::vector<Cdt::Edge>& link, const VertexHandle& a,
                  const VertexHandle& b, double side_share) {
  const double side2 = side_share * side_share * CGAL::squared_distance(a->point(), b->point());
  for (const auto& [f, i] : link) {
    const VertexHandle p = f->vertex(Cdt::ccw(i)), q = f->vertex(Cdt::cw(i));
    if ((p == a && q == b) || (p == b && q == a)) continue;
    for (const VertexHandle& v : {p, q}) {
      if (v != a && v != b && CGAL::squared_distance(r, v->point()) < 0.25 * side2) return true;
    }
    if (f->is_constrained(i) && p != a && p != b && q != a && q != b &&
        CGAL::squared_distance(r, Kernel::Segment_2(p->point(), q->point())) < 0.16 * side2) {
      return true;
    }
  }
  return false;
}

// Whether the chart segment from vertex `from` to point `to` stays clear of the front: it crosses no
// constrained edge and passes through no vertex. Walks the triangulation from `from` face by face.
bool segment_clear(const Cdt& cdt, const VertexHandle& from, const Point& to) {
  const Point& p = from->point();
  // The face of from's star that the segment enters.
  FaceHandle g;
  {
    auto fc = cdt.incident_faces(from);
    const auto done = fc;
    bool found = false;
    do {
      if (!cdt.is_infinite(fc)) {
        const int i = fc->index(from);
        const Point& x = fc->vertex(Cdt::ccw(i))->point();
        const Point& y = fc->vertex(Cdt::cw(i))->point();
        const auto ox = CGAL::orientation(p, x, to), oy = CGAL::orientation(p, y, to);
        if (ox == CGAL::COLLINEAR && CGAL::collinear_are_ordered_along_line(p, x, to) && x != to)
          return false;
        if (ox == CGAL::LEFT_TURN && oy == CGAL::RIGHT_TURN) {
          g = fc;
          found = true;
          break;
        }
      }
    } while (++fc != done);
    if (!found) return false;
  }
  // Step through the faces the segment crosses until one holds `to`.
  int entry = g->index(from);  // the edge opposite `from` is where the segment leaves g
  for (int steps = 0; steps < 4096; ++steps) {
    const Point& x = g->vertex(Cdt::ccw(entry))->point();
    const Point& y = g->vertex(Cdt::cw(entry))->point();
    if (CGAL::orientation(x, y, to) != CGAL::RIGHT_TURN) return true;  // `to` lies in g (or on its far edge)
    if (g->is_constrained(entry)) return false;
    const FaceHandle h = g->neighbor(entry);
    if (cdt.is_infinite(h)) return false;
    const int back = h->index(g);
    const Point& o = h->vertex(back)->point();
    const auto side = CGAL::orientation(p, to, o);
    if (side == CGAL::COLLINEAR) {
      if (o == to) return true;
      return false;  // through a vertex
    }
    // The segment leaves h through the edge between o and the entry vertex on o's other side.
    entry = side == CGAL::LEFT_TURN ? Cdt::ccw(back) : Cdt::cw(back);
    g = h;
  }
  return false;
}

enum class SurfaceConflict { none, inside, crowded };

// The surface Delaunay test of a rotative R: nodes near R reached from the faces A-B-S and R's chart face
// without crossing the front; one inside the 3D circumsphere of A-B-R kills R, one closer than half the
// side to R, or a front edge closer than 0.4 of it, crowds it.
SurfaceConflict surface_conflict(const Cdt& cdt, const std::vector<LocalNode>& nodes, const FaceHandle& f,
                                 const FaceHandle& lf, int a, int b, const Vec3& r, double side) {
  const Vec3& pa = nodes[std::size_t(a)].xyz;
  const Vec3& pb = nodes[std::size_t(b)].xyz;
  const Vec3 ab = pb - pa, ar = r - pa;
  const Vec3 nrm = ab.cross(ar);
  const double n2 = nrm.squaredNorm();
  if (!(n2 > 0)) return SurfaceConflict::inside;
  const Vec3 centre = pa + (ar.squaredNorm() * nrm.cross(ab) + ab.squaredNorm() * ar.cross(nrm)) / (2.0 * n2);
  const double rho2 = (centre - pa).squaredNorm() * (1.0 - 1e-9);
  const double reach = std::sqrt(rho2) + side;
  std::array<FaceHandle, 64> queue;
  std::size_t head = 0, tail = 0;
  queue[tail++] = f;
  if (lf != f) queue[tail++] = lf;
  auto near_point = [&](const Vec3& p) { return (p - centre).norm() < reach; };
  while (head < tail) {
    const FaceHandle g = queue[head++];
    for (int i = 0; i < 3; ++i) {
      const int v = g->vertex(i)->info();
      if (v == a || v == b) continue;
      const Vec3& p = nodes[std::size_t(v)].xyz;
      if ((p - r).squaredNorm() < 0.25 * side * side) return SurfaceConflict::crowded;
      if ((p - centre).squaredNorm() < rho2) return SurfaceConflict::inside;
    }
    for (int i = 0; i < 3; ++i) {
      const int p = g->vertex(Cdt::ccw(i))->info(), q = g->vertex(Cdt::cw(i))->info();
      if (g->is_constrained(i)) {
        if (p == a || p == b || q == a || q == b) continue;
        const Vec3& x = nodes[std::size_t(p)].xyz;
        const Vec3& y = nodes[std::size_t(q)].xyz;
        const Vec3 d = y - x;
        const double t = std::clamp((r - x).dot(d) / std::max(d.squaredNorm(), 1e-300), 0.0, 1.0);
        if ((x + t * d - r).squaredNorm() < 0.16 * side * side) return SurfaceConflict::crowded;
        continue;
      }
      const FaceHandle h = g->neighbor(i);
      if (cdt.is_infinite(h) || !h->info().domain || h->info().meshed || tail == queue.size()) continue;
      if (std::find(queue.begin(), queue.begin() + std::ptrdiff_t(tail), h) !=
          queue.begin() + std::ptrdiff_t(tail))
        continue;
      if (!near_point(nodes[std::size_t(h->vertex(h->index(g))->info())].xyz) &&
          !near_point(nodes[std::size_t(p)].xyz) && !near_point(nodes[std::size_t(q)].xyz))
        continue;
      queue[tail++] = h;
    }
  }
  return SurfaceConflict::none;
}

// The node on the surface at a point of the mode's space (in_space): rotative, where the radial ray through
// it meets the surface; 2d, at that point of index space. Its size is its mean 3D distance to A and B.
bool node_at(const Surface& surface, ConstructionMode mode, const Vec3& p, const LocalNode& a,
             const LocalNode& b, LocalNode& out) {
  const double period = surface.period_u();
  const Vec2 uv = mode == ConstructionMode::rotative ? surface.parameter_of(p) : Vec2(p.x(), p.y());
  if (!(uv.y() >= surface.v_min() && uv.y() <= surface.v_max())) return false;
  const auto q = surface.position(uv.x(), uv.y());
  if (!q) return false;
  out.uv = {wrap_u(uv.x(), period), uv.y()};
  out.xyz = *q;
  out.size = 0.5 * ((*q - a.xyz).norm() + (*q - b.xyz).norm());
  return out.size > 0;
}

Vec3 in_space(const LocalNode& p, const LocalNode& ref, ConstructionMode mode, double period) {
  if (mode == ConstructionMode::rotative) return p.xyz;
  const double u = p.uv.x() + std::round((ref.uv.x() - p.uv.x()) / period) * period;
  return {u, p.uv.y(), 0.0};
}

}  // namespace

// The size field a region is first meshed with (docs/meshing.md, "The size field"): its target edge,
// lowered where the surface curves more than an equilateral triangle of that size follows within the
// region's error bound, and graded. The curvature is read over the samples the region's boundary spans
// (in u the complement of the widest gap between its nodes, in v its rows), with two samples of margin.
SizeField RegionMesher::State::initial_size(int region, const SampleCache& cache) {
  const RegionPlan& plan = plans[std::size_t(region)];
  const Region& reg = map->regions[std::size_t(region)];
  SizeField size(cache, plan.target_edge_mm, options.boundary.gradation);
  if (!options.curvature_sizing || !(reg.max_error_mm > 0)) return size;
  std::vector<double> us;
  double v0 = std::numeric_limits<double>::infinity(), v1 = -v0;
  auto take = [&](int segment) {
    for (const int g : chains[std::size_t(segment)]) {
      us.push_back(b_uv[std::size_t(g)].x());
      v0 = std::min(v0, b_uv[std::size_t(g)].y());
      v1 = std::max(v1, b_uv[std::size_t(g)].y());
    }
  };
  for (const BoundaryCycle& cycle : reg.boundaries) {
    for (const SegmentUse& use : cycle.uses) take(use.segment);
  }
  for (const int s : reg.internal_segments) take(s);
  if (us.empty()) return size;
  const double period = map->n_angle;
  std::sort(us.begin(), us.end());
  double gap = us.front() + period - us.back(), start = us.front();
  for (std::size_t i = 1; i < us.size(); ++i) {
    if (us[i] - us[i - 1] > gap) {
      gap = us[i] - us[i - 1];
      start = us[i];
    }
  }
  constexpr double kMargin = 2;
  const double floor_mm = std::max(options.min_refined_edge_mm, kCurvatureFloorShare * plan.target_edge_mm);
  size.lower_to_curvature(start - kMargin, period - gap + 2 * kMargin, v0 - kMargin, v1 + kMargin,
                          reg.max_error_mm, floor_mm);
  size.settle();
  return size;
}

// Why a region is refused for the triangle budget, with the advice that helps: a larger target edge, and
// a larger error bound where the bound (refinement, or the rotative construction's tolerance) may have made
// the triangles smaller than the target.
std::string RegionMesher::State::over_budget_reason(int region, double smallest, std::size_t left,
                                                    bool estimate, double count) const {
  const Region& reg = map->regions[std::size_t(region)];
  const double target = plans[std::size_t(region)].target_edge_mm;
  const std::size_t budget = triangle_budget();
  const std::string share =
      left == budget ? fmt::format("the mesh's triangle budget of {}", budget)
                     : fmt::format("the {} triangles left of the mesh's budget of {}", left, budget);
  const std::string said = estimate ? fmt::format("would need about {:.0f} triangles", count)
                                    : fmt::format("reached {} triangles before its front closed", left);
  const std::string against = estimate ? "more than " + share : "all of " + share;
  const bool sized_down = smallest < 0.99 * target;
  const bool tight_bound = reg.max_error_mm > 0 && reg.max_error_mm < 0.01 * target;
  return fmt::format(
      "region '{}' (id {}) {} at its target edge of {:g} mm{} and error bound of {:g} mm, {}; give it a "
      "larger target edge{}",
      reg.name, region, said, target,
      sized_down ? fmt::format(" (sizes down to {:.2f} mm)", smallest) : std::string(), reg.max_error_mm,
      against, sized_down || tight_bound ? " or error bound" : "");
}

// Triangles the whole mesh may still spend on `region`: the budget less every other meshed region's.
std::size_t RegionMesher::State::budget_left(int region) const {
  if (whole_budget) return triangle_budget();
  std::size_t used = 0;
  for (std::size_t r = 0; r < parts.size(); ++r) {
    if (int(r) != region && parts[r].report.meshed) used += parts[r].triangles.size();
  }
  const std::size_t budget = triangle_budget();
  return budget > used ? budget - used : 0;
}

void RegionMesher::State::mesh_region(int region, const SampleCache* cache) {
  const auto t0 = std::chrono::steady_clock::now();
  if (cache == nullptr) {
    if (!samples) samples = std::make_unique<SampleCache>(*surface, map->n_angle, map->n_height);
    cache = samples.get();
  }
  SizeField size = initial_size(region, *cache);
  valid_front_mesh(region, size);
  RegionMeshReport& rep = parts[std::size_t(region)].report;
  rep.error_bound_mm = map->regions[std::size_t(region)].max_error_mm;
  if (options.refine_to_error_bound && rep.meshed && rep.error_bound_mm > 0) refine_to_bound(region, size);
  parts[std::size_t(region)].report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void RegionMesher::State::front_mesh(int region, const SizeField& size, std::uint64_t attempt) {
  const auto t0 = std::chrono::steady_clock::now();
  const Region& reg = map->regions[std::size_t(region)];
  const RegionPlan& plan = plans[std::size_t(region)];
  RegionPart part;
  RegionMeshReport& rep = part.report;
  rep.region = region;
  rep.name = reg.name;
  rep.plan = plan;
  auto finish = [&](MeshFailure code, std::string failure) {
    rep.failure = std::move(failure);
    rep.failure_code = code;
    rep.meshed = rep.failure.empty();
    if (std::size_t(region) < demand.size()) {
      demand[std::size_t(region)].built = std::max(demand[std::size_t(region)].built, part.triangles.size());
    }
    if (!rep.meshed) part.triangles.clear();
    rep.triangles = part.triangles.size();
    rep.nodes = 0;
    for (const LocalNode& n : part.nodes) rep.nodes += n.global < 0 ? 1 : 0;
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    parts[std::size_t(region)] = std::move(part);
  };
  if (!reg.meshed()) {
    finish(MeshFailure::none, {});
    parts[std::size_t(region)].report.meshed = false;
    return;
  }
  if (std::size_t(region) < unplaced.size() && unplaced[std::size_t(region)] > 0) {
    return finish(MeshFailure::over_budget,
                  over_budget_reason(region, plan.target_edge_mm, budget_left(region), true,
                                     unplaced[std::size_t(region)]) +
                      " (refused before its boundary was placed)");
  }

  // The initial front: every boundary cycle with the region on its left, and every internal segment in both
  // directions.
  std::vector<int> local_of;  // boundary node id -> local id
  local_of.assign(b_uv.size(), -1);
  auto local = [&](int g) {
    if (local_of[std::size_t(g)] < 0) {
      local_of[std::size_t(g)] = int(part.nodes.size());
      part.nodes.push_back({b_uv[std::size_t(g)], b_xyz[std::size_t(g)], b_size[std::size_t(g)], g});
    }
    return local_of[std::size_t(g)];
  };
  std::vector<std::array<int, 2>> initial;
  std::size_t cycle_edges = 0;  // initial[0, cycle_edges) are the boundary cycles', the rest both sides of
                                // internal segments
  auto add_chain = [&](int segment, bool forward) {
    const auto& chain = chains[std::size_t(segment)];
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      const int p = local(chain[i]), q = local(chain[i + 1]);
      if (forward) {
        initial.push_back({p, q});
      } else {
        initial.push_back({q, p});
      }
    }
  };
  for (const BoundaryCycle& cycle : reg.boundaries) {
    for (const SegmentUse& use : cycle.uses) {
      if (chains[std::size_t(use.segment)].empty()) {
        return finish(MeshFailure::boundary_without_nodes,
                      fmt::format("region '{}' (id {}): its boundary segment {} has no nodes", reg.name,
                                  region, use.segment));
      }
      add_chain(use.segment, use.forward);
    }
  }
  cycle_edges = initial.size();
  for (int s : reg.internal_segments) {
    if (chains[std::size_t(s)].empty()) {
      return finish(
          MeshFailure::boundary_without_nodes,
          fmt::format("region '{}' (id {}): its internal segment {} has no nodes", reg.name, region, s));
    }
    add_chain(s, true);
    add_chain(s, false);
  }
  if (initial.empty())
    return finish(MeshFailure::no_boundary,
                  fmt::format("region '{}' (id {}) has no boundary", reg.name, region));
  {
    // Boundary chords that cancel (two segments with the same end nodes and nothing between them) enclose
    // no area: the region collapses at this edge length.
    // An internal segment's two sides are on the front together, but neither may repeat a cycle's edge or
    // another internal segment's.
    Front probe(part.nodes.size());
    bool collapses = false;
    for (std::size_t k = 0; k < cycle_edges; ++k) probe.add(initial[k][0], initial[k][1], 0);
    collapses = probe.size() < cycle_edges;
    {
      Front sides(part.nodes.size());
      for (std::size_t k = cycle_edges; k < initial.size() && !collapses; ++k) {
        const auto [p, q] = initial[k];
        collapses = probe.has(p, q) || probe.has(q, p) || !sides.add_side(p, q, 0);
      }
    }
    if (collapses && !(reg.area_mm2 > kNoArea_mm2)) {
      return finish(
          MeshFailure::boundary_collapses,
          fmt::format("region '{}' (id {}) has no area: two of its segments lie on each other (lines "
                      "that overlap to within rounding); there is nothing to mesh",
                      reg.name, region));
    }
    if (collapses) {
      return finish(MeshFailure::boundary_collapses,
                    fmt::format("region '{}' (id {}): its boundary collapses at this edge length (two of its "
                                "segments get the same nodes); give it a smaller edge length",
                                reg.name, region));
    }
  }

  const double period = map->n_angle;
  const Chart chart = chart_for(*surface, *map, reg, part.nodes, initial,
                                options.metric_chart && plan.mode == ConstructionMode::rotative);
  Cdt cdt;
  std::vector<VertexHandle> vh;
  vh.reserve(part.nodes.size() * 4);
  try {
    FaceHandle hint;
    for (std::size_t i = 0; i < part.nodes.size(); ++i) {
      const std::size_t before = cdt.number_of_vertices();
      const VertexHandle v = cdt.insert(chart(part.nodes[i].uv), hint);
      if (cdt.number_of_vertices() == before) {
        const Vec2& p = part.nodes[i].uv;
        return finish(MeshFailure::nodes_coincide,
                      fmt::format("region '{}' (id {}): two boundary nodes coincide at ({:.2f}, {:.2f})",
                                  reg.name, region, p.x(), p.y()));
      }
      v->info() = int(i);
      vh.push_back(v);
      hint = v->face();
    }
    for (const auto& [p, q] : initial) cdt.insert_constraint(vh[std::size_t(p)], vh[std::size_t(q)]);
  } catch (const std::exception&) {
    return finish(MeshFailure::boundary_crosses_itself,
                  fmt::format("region '{}' (id {}): its boundary crosses itself (two boundary chords "
                              "intersect); move the lines apart or give the region a smaller edge",
                              reg.name, region));
  }
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().domain = false;

  // The unmeshed region: every face reached from the left of a front edge without crossing a constraint.
  Front front(part.nodes.size());
  {
    std::vector<FaceHandle> stack;
    for (const auto& [p, q] : initial) {
      FaceHandle f;
      int i = 0;
      if (!cdt.is_edge(vh[std::size_t(p)], vh[std::size_t(q)], f, i)) {
        return finish(
            MeshFailure::boundary_edge_lost,
            fmt::format("region '{}' (id {}): a boundary edge is lost in the triangulation (a boundary "
                        "node lies on another boundary edge)",
                        reg.name, region));
      }
      if (f->vertex(Cdt::ccw(i)) != vh[std::size_t(p)]) f = f->neighbor(i);
      stack.push_back(f);
      if (!front.add_side(p, q, 0)) {
        return finish(MeshFailure::boundary_edge_repeated,
                      fmt::format("region '{}' (id {}): its boundary uses one edge twice in one direction",
                                  reg.name, region));
      }
    }
    while (!stack.empty()) {
      const FaceHandle f = stack.back();
      stack.pop_back();
      if (f->info().domain) continue;
      if (cdt.is_infinite(f)) {
        return finish(MeshFailure::boundary_open,
                      fmt::format("region '{}' (id {}): its boundary does not close", reg.name, region));
      }
      f->info().domain = true;
      for (int i = 0; i < 3; ++i) {
        if (!f->is_constrained(i) && !f->neighbor(i)->info().domain) stack.push_back(f->neighbor(i));
      }
    }
  }
  // Faces beyond the region (outside it, inside its holes) keep domain = false; faces created later by
  // insertions inside the region are domain by default.

  const std::size_t budget = budget_left(region);
  {
    // The triangles the size field asks for over the region: one that would pass what the mesh's budget
    // has left is refused before its front starts, so a tiny edge or bound costs seconds, not minutes.
    constexpr int kDepth = 8;
    double wanted = 0;
    for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
      if (!f->info().domain) continue;
      std::array<Vec2, 3> uv;
      std::array<Vec3, 3> xyz;
      for (int k = 0; k < 3; ++k) {
        const LocalNode& n = part.nodes[std::size_t(f->vertex(k)->info())];
        uv[std::size_t(k)] = k == 0 ? n.uv : unwrapped_near(n.uv, uv[0], period);
        xyz[std::size_t(k)] = n.xyz;
      }
      wanted += wanted_triangles(*surface, size, uv, xyz, kDepth);
    }
    if (std::size_t(region) < demand.size()) {
      demand[std::size_t(region)].wanted = std::max(demand[std::size_t(region)].wanted, wanted);
    }
    if (wanted > double(budget)) {
      return finish(MeshFailure::over_budget,
                    over_budget_reason(region, size.smallest(), budget, true, wanted));
    }
  }

  std::mt19937_64 rng(attempt == 0 ? plan.seed : splitmix(plan.seed + attempt));
  // The rotative construction's centre tolerance is the region's own approximation bound.
  RotativeOptions rotative = options.rotative;
  rotative.centre_tolerance_mm = reg.max_error_mm;
  rotative.keep_nearest = true;
  // A generous bound that normal use never reaches: several times the triangles the area can hold at the
  // smallest size on the boundary or in the size field.
  double min_size = size.smallest();
  for (const LocalNode& n : part.nodes) min_size = std::min(min_size, n.size);
  const double expected = reg.area_mm2 / (0.433 * min_size * min_size);
  const std::size_t step_limit =
      std::size_t(std::min(1e9, 20.0 * expected + 20.0 * double(initial.size()) + 1000));
  const bool trace = options.trace_front;
  std::vector<FaceHandle> conflicts;
  std::vector<Cdt::Edge> link;
  if (trace) rep.max_front_parts = front.parts(part.nodes, period);

  // Whether the triangle a-b-x is acceptable: counter-clockwise in unwrapped index space and, measured in
  // the mode's own space (index space for 2d, 3D for rotative), not a sliver; in rotative mode it must
  // also face out of the surface.
  auto acceptable = [&](int ia, int ib, int ix, double min_gamma = kMinGamma) {
    const LocalNode& A = part.nodes[std::size_t(ia)];
    const Vec3 pa = in_space(A, A, ConstructionMode::planar, period);
    const Vec3 pb = in_space(part.nodes[std::size_t(ib)], A, ConstructionMode::planar, period);
    const Vec3 px = in_space(part.nodes[std::size_t(ix)], A, ConstructionMode::planar, period);
    const double cross = (pb - pa).x() * (px - pa).y() - (pb - pa).y() * (px - pa).x();
    const double longest2 =
        std::max({(pb - pa).squaredNorm(), (px - pa).squaredNorm(), (px - pb).squaredNorm()});
    if (!(cross > 1e-9 * longest2)) return false;
    if (plan.mode == ConstructionMode::planar) return triangle_gamma(pa, pb, px) >= min_gamma;
    const Vec3& qa = A.xyz;
    const Vec3& qb = part.nodes[std::size_t(ib)].xyz;
    const Vec3& qx = part.nodes[std::size_t(ix)].xyz;
    if (triangle_gamma(qa, qb, qx) < min_gamma) return false;
    const Vec2 c = (pa + pb + px).head<2>() / 3.0;
    const auto sp = surface->evaluate(c.x(), std::clamp(c.y(), surface->v_min(), surface->v_max()));
    return !sp || (qb - qa).cross(qx - qa).dot(sp->normal) > 0;
  };
  // Inserts R when it survives (module comment) and its triangle is acceptable; returns its node, or -1.
  auto place_r = [&](const LocalNode& rn, const FaceHandle& f, int ia, int ib, double side,
                     ConstructionMode test, double min_gamma) -> int {
    const VertexHandle va = vh[std::size_t(ia)], vb = vh[std::size_t(ib)];
    const LocalNode& na = part.nodes[std::size_t(ia)];
    const LocalNode& nb = part.nodes[std::size_t(ib)];
    const double base = (nb.xyz - na.xyz).norm();
    const Point pr = chart(rn.uv);
    Cdt::Locate_type lt;
    int li = 0;
    const FaceHandle lf = cdt.locate(pr, lt, li, f);
    bool survives = lt == Cdt::FACE || (lt == Cdt::EDGE && !lf->is_constrained(li));
    survives = survives && !cdt.is_infinite(lf) && lf->info().domain && !lf->info().meshed;
    if (!survives) {
      ++rep.r_died;
      return -1;
    }
    if (test == ConstructionMode::planar) {
      // 2d: R survives when the face A-B-S is in R's conflict zone: inserting R then makes A-B-R a face of
      // the chart's Delaunay triangulation, which is index space's up to second order.
      survives = lf == f || cdt.test_conflict(pr, f);
      if (survives) {
        conflicts.clear();
        link.clear();
        cdt.get_conflicts_and_boundary(pr, std::back_inserter(conflicts), std::back_inserter(link), lf);
        survives = std::find(conflicts.begin(), conflicts.end(), f) != conflicts.end();
        if (survives && crowds_front(pr, link, va, vb, side / base)) {
          ++rep.r_too_close;
          return -1;
        }
      }
    } else {
      // Rotative: the Delaunay test on the surface itself (docs/meshing.md): R survives when no node near it
      // lies inside the 3D circumsphere of A-B-R; the chart then only has to hold A-B-R as a face, which
      // constraining A-R and R-B gives when neither crosses the front.
      const SurfaceConflict c = surface_conflict(cdt, part.nodes, f, lf, ia, ib, rn.xyz, side);
      if (c == SurfaceConflict::crowded) {
        ++rep.r_too_close;
        return -1;
      }
      survives = c == SurfaceConflict::none && segment_clear(cdt, va, pr) && segment_clear(cdt, vb, pr);
    }
    if (!survives) {
      ++rep.r_died;
      return -1;
    }
    const int x = int(part.nodes.size());
    part.nodes.push_back(rn);
    if (!acceptable(ia, ib, x, min_gamma)) {
      part.nodes.pop_back();
      ++rep.r_died;
      return -1;
    }
    const VertexHandle v = cdt.insert(pr, lt, lf, li);
    v->info() = x;
    vh.push_back(v);
    front.grow(part.nodes.size());
    if (test == ConstructionMode::rotative) {
      cdt.insert_constraint(va, v);
      cdt.insert_constraint(v, vb);
      if (!cdt.is_face(va, vb, v)) {  // a whole front part inside A-B-R: not this R
        cdt.remove_incident_constraints(v);
        cdt.remove(v);
        vh.pop_back();
        part.nodes.pop_back();
        ++rep.r_died;
        return -1;
      }
    }
    if (rn.over_tolerance) ++rep.r_over_tolerance;
    return x;
  };

  while (!front.empty()) {
    if ((rep.steps & 511U) == 0) check_progress(progress);
    if (++rep.steps > step_limit) {
      const Vec2& p = part.nodes[std::size_t(front.edges().front()[0])].uv;
      return finish(
          MeshFailure::step_limit,
          fmt::format("region '{}' (id {}): the front did not close within {} steps ({} front edges "
                      "left, one at ({:.1f}, {:.1f}))",
                      reg.name, region, step_limit, front.size(), p.x(), p.y()));
    }
    if (part.triangles.size() >= budget) {
      // The estimate before the front is an integral; the front's own count is what the budget bounds.
      return finish(MeshFailure::over_budget,
                    over_budget_reason(region, size.smallest(), budget, false, double(budget)));
    }
    const int e = front.draw(rng);
    const auto [a, b] = front.edge(e);
    const int layer = front.layer(e);
    const VertexHandle va = vh[std::size_t(a)], vb = vh[std::size_t(b)];
    FaceHandle f;
    int i = 0;
    if (!cdt.is_edge(va, vb, f, i)) {
      return finish(
          MeshFailure::internal,
          fmt::format("region '{}' (id {}): internal error, front edge {}-{} left the triangulation",
                      reg.name, region, a, b));
    }
    if (f->vertex(Cdt::ccw(i)) != va) {
      const FaceHandle g = f->neighbor(i);
      i = g->index(f);
      f = g;
    }
    if (cdt.is_infinite(f) || !f->info().domain || f->info().meshed) {
      return finish(
          MeshFailure::internal,
          fmt::format("region '{}' (id {}): internal error, the front edge at ({:.1f}, {:.1f}) faces "
                      "no unmeshed area",
                      reg.name, region, part.nodes[std::size_t(a)].uv.x(),
                      part.nodes[std::size_t(a)].uv.y()));
    }
    const int s = f->vertex(i)->info();
    // Copies: placing R or S pushes onto part.nodes, which may move its elements.
    const LocalNode na = part.nodes[std::size_t(a)];
    const LocalNode nb = part.nodes[std::size_t(b)];
    const double base = (nb.xyz - na.xyz).norm();
    const double h = size.at(midpoint_uv(na.uv, nb.uv, period));
    const double side = std::clamp(h, 0.7 * base, 1.3 * base);

    // R when it is built, not captured by S (Figure 5), survives and makes an acceptable triangle; else S
    // when its triangle is acceptable; else R lower over the edge; else S as it is.
    int x = -1;
    LocalNode r;
    const bool built = ideal_node(*surface, plan.mode, rotative, na, nb, side, r);
    if (!built) {
      ++rep.r_not_built;
    } else if (figure5_prefers_s(in_space(na, na, plan.mode, period), in_space(nb, na, plan.mode, period),
                                 in_space(r, na, plan.mode, period),
                                 in_space(part.nodes[std::size_t(s)], na, plan.mode, period), options.l1,
                                 options.l2)) {
      ++rep.r_captured;
    } else {
      if (options.figure5_circumcentre) {
        const Vec3 sa = in_space(na, na, plan.mode, period);
        const Vec3 sb = in_space(nb, na, plan.mode, period);
        const auto c =
            figure5_circumcentre(sa, sb, in_space(r, na, plan.mode, period),
                                 in_space(part.nodes[std::size_t(s)], na, plan.mode, period), options.l1);
        LocalNode cn;
        if (c && node_at(*surface, plan.mode, *c, na, nb, cn)) {
          x = place_r(cn, f, a, b, cn.size, plan.mode, kMinGamma);
          if (x >= 0) ++rep.r_circumcentre;
        }
      }
      if (x < 0) x = place_r(r, f, a, b, side, plan.mode, kMinGamma);
    }
    if (x < 0 && acceptable(a, b, s)) x = s;
    if (x < 0) {
      const double height = std::sqrt(std::max(0.0, side * side - 0.25 * base * base));
      for (double share : {0.6, 0.35}) {
        const double low_side = std::sqrt(share * share * height * height + 0.25 * base * base);
        LocalNode low;
        if (!ideal_node(*surface, plan.mode, rotative, na, nb, low_side, low)) continue;
        x = place_r(low, f, a, b, low_side, plan.mode, kMinGamma);
        if (x >= 0) {
          ++rep.r_lowered;
          break;
        }
      }
    }
    if (x < 0 && plan.mode == ConstructionMode::rotative) {
      // Where the surface defeats the rotative construction (occluded steps behind an ear, the underside
      // of a chin), the planar R keeps the front going with a valid if poorer triangle.
      LocalNode flat;
      if (ideal_node(*surface, ConstructionMode::planar, rotative, na, nb, side, flat)) {
        x = place_r(flat, f, a, b, side, ConstructionMode::planar, 0.0);
        if (x >= 0) ++rep.r_planar;
      }
    }
    if (x < 0) {
      x = s;
      if (!acceptable(a, b, s, 0.0)) ++rep.s_forced;
    }
    const VertexHandle vx = vh[std::size_t(x)];
    FaceHandle tri;
    if (!cdt.is_face(va, vb, vx, tri)) {
      return finish(MeshFailure::internal,
                    fmt::format("region '{}' (id {}): internal error, triangle on the front edge at ({:.1f}, "
                                "{:.1f}) is not a face",
                                reg.name, region, na.uv.x(), na.uv.y()));
    }
    cdt.insert_constraint(va, vx);
    cdt.insert_constraint(vx, vb);
    tri->info().meshed = true;
    part.triangles.push_back({a, b, x});
    if (x == s) {
      ++rep.chose_s;
    } else {
      ++rep.chose_r;
    }
    const bool joins = x == s && !front.has(x, a) && !front.has(b, x);
    front.remove(e);
    front.add(a, x, layer + 1);
    front.add(x, b, layer + 1);
    if (joins) {
      ++rep.front_joins;
      if (trace) rep.max_front_parts = std::max(rep.max_front_parts, front.parts(part.nodes, period));
    }
  }
  const auto t_clean = std::chrono::steady_clock::now();
  improve(part, region, local_of);
  rep.cleanup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_clean).count();
  finish(MeshFailure::none, {});
}

// The optional clean-up of a closed front: edge flips, smoothing of the new nodes, flips again -- inside
// the region only (segment edges never flip, boundary nodes never move), so it changes nothing any other
// region sees and stays deterministic.
// Triangles of a part that are clockwise or flat in unwrapped index space.
std::size_t RegionMesher::State::inverted_triangles(const RegionPart& part) const {
  const double period = map->n_angle;
  std::size_t n = 0;
  for (const auto& t : part.triangles) {
    const LocalNode& a = part.nodes[std::size_t(t[0])];
    const Vec3 pa = in_space(a, a, ConstructionMode::planar, period);
    const Vec3 pb = in_space(part.nodes[std::size_t(t[1])], a, ConstructionMode::planar, period);
    const Vec3 pc = in_space(part.nodes[std::size_t(t[2])], a, ConstructionMode::planar, period);
    n += !((pb - pa).x() * (pc - pa).y() - (pb - pa).y() * (pc - pa).x() > 0);
  }
  return n;
}

// The front, run again from other seeds derived from the plan's when it had to close with a triangle that
// is inverted in index space (an S forced where nothing valid was left); the first valid run is kept, or
// the one with the fewest inverted triangles. Deterministic: the same plan gives the same attempts.
void RegionMesher::State::valid_front_mesh(int region, const SizeField& size) {
  constexpr std::uint64_t kAttempts = 4;
  std::optional<RegionPart> best;
  std::size_t best_inverted = 0;
  for (std::uint64_t attempt = 0; attempt < kAttempts; ++attempt) {
    front_mesh(region, size, attempt);
    RegionPart& part = parts[std::size_t(region)];
    if (!part.report.meshed) return;
    const std::size_t inverted = part.report.s_forced > 0 ? inverted_triangles(part) : 0;
    if (inverted == 0) return;
    if (!best || inverted < best_inverted) {
      best_inverted = inverted;
      best = std::move(part);
    }
  }
  parts[std::size_t(region)] = std::move(*best);
}

// One region's part as a mesh of its own (local node ids); with `local_of` (boundary node -> local id) also
// the chains of the segments whose nodes are all in the part.
TriangleMesh RegionMesher::State::part_mesh(const RegionPart& part, int region,
                                            const std::vector<int>* local_of) const {
  TriangleMesh m;
  m.n_angle = map->n_angle;
  m.n_height = map->n_height;
  for (const LocalNode& n : part.nodes) {
    m.uv.push_back(n.uv);
    m.xyz.push_back(n.xyz);
    m.node_size_mm.push_back(n.size);
    m.node_origin.push_back(n.global >= 0 ? NodeOrigin{NodeOrigin::Kind::endpoint, -1}
                                          : NodeOrigin{NodeOrigin::Kind::interior, region});
  }
  m.triangles = part.triangles;
  m.triangle_region.assign(m.triangles.size(), region);
  m.segment_nodes.resize(chains.size());
  m.segment_line.assign(chains.size(), -1);
  if (local_of == nullptr) return m;
  for (std::size_t s = 0; s < chains.size(); ++s) {
    for (int g : chains[s]) {
      const int l = (*local_of)[std::size_t(g)];
      if (l < 0) {
        m.segment_nodes[s].clear();
        break;
      }
      m.segment_nodes[s].push_back(l);
    }
  }
  return m;
}

// Refinement to the region's error bound (docs/meshing.md): while some triangle lies farther from the
// surface than max_error_mm, the size field is lowered at each such triangle -- by the factor the error
// asks for where it shrinks with the square of the size, at most to a quarter per round and never below
// the smallest edge -- and the region is meshed again from its unchanged boundary. Stops when the bound
// holds, or says why it does not: rounds used up, the smallest edge reached, or the worst triangle on the
// boundary, whose nodes refinement does not move.
void RegionMesher::State::refine_to_bound(int region, SizeField& size) {
  const Region& reg = map->regions[std::size_t(region)];
  const RegionPlan& plan = plans[std::size_t(region)];
  const double bound = reg.max_error_mm;
  const double floor_mm = std::max(options.min_refined_edge_mm, 0.05 * plan.target_edge_mm);
  const double spacing = std::max(0.5, plan.target_edge_mm / 4);
  const double period = map->n_angle;
  std::size_t rounds = 0;
  double last_worst = std::numeric_limits<double>::infinity();
  int stalled = 0;
  std::size_t first_triangles = 0;
  double best_worst = std::numeric_limits<double>::infinity();
  RegionPart best;
  for (;;) {
    check_progress(progress);
    RegionPart& part = parts[std::size_t(region)];
    const TriangleMesh m = part_mesh(part, region, nullptr);
    const std::vector<double> error = triangle_errors(m, *surface, -1, spacing);
    const auto worst_it = std::max_element(error.begin(), error.end());
    const double worst = worst_it == error.end() ? 0.0 : *worst_it;
    part.report.error_mm = worst;
    part.report.refinements = rounds;
    if (worst <= bound) return;
    if (rounds == 0) first_triangles = m.triangles.size();
    if (worst < best_worst) {
      best_worst = worst;
      best = part;
    }
    const auto& wt = m.triangles[std::size_t(worst_it - error.begin())];
    const Vec2 at = m.uv[std::size_t(wt[0])];
    const int on_boundary = int(part.nodes[std::size_t(wt[0])].global >= 0) +
                            int(part.nodes[std::size_t(wt[1])].global >= 0) +
                            int(part.nodes[std::size_t(wt[2])].global >= 0);
    // What lies across the boundary the worst triangle sits on: the region sharing the segment that holds
    // two of its nodes, so the note names the neighbour (or the void or hole) whose edge it is.
    auto boundary_blame = [&](int self) -> std::string {
      std::vector<int> ids;
      for (const int n : wt) {
        if (part.nodes[std::size_t(n)].global >= 0) ids.push_back(part.nodes[std::size_t(n)].global);
      }
      for (std::size_t sg = 0; sg < chains.size(); ++sg) {
        const Segment& seg = map->segments[sg];
        if (seg.left_region != self && seg.right_region != self) continue;
        const int held = int(std::count_if(ids.begin(), ids.end(), [&](int id) {
          return std::find(chains[sg].begin(), chains[sg].end(), id) != chains[sg].end();
        }));
        if (held < 2) continue;
        const int other = seg.left_region == self ? seg.right_region : seg.left_region;
        if (other < 0 || other == self) break;
        const Region& o = map->regions[std::size_t(other)];
        if (o.meshed()) {
          return fmt::format(
              ", on its boundary with region '{}', whose nodes both regions share and "
              "refinement does not move",
              o.name);
        }
        return fmt::format(", on the edge of the {} '{}', whose nodes refinement does not move",
                           o.role_name(), o.name);
      }
      return ", on the region's boundary, whose nodes refinement does not move";
    };
    auto stop = [&](const std::string& why) {
      // Named from this round's part, whose nodes the worst triangle indexes, before an earlier one
      // replaces it.
      const std::string blame = on_boundary >= 2 ? boundary_blame(region) : std::string();
      if (best_worst < worst) {
        // An earlier round came closer to the bound: that mesh is kept.
        parts[std::size_t(region)] = std::move(best);
      }
      RegionPart& kept = parts[std::size_t(region)];
      const std::size_t kept_rounds = kept.report.refinements;
      kept.report.error_note = fmt::format(
          "region '{}' (id {}): error {:.2f} mm still above its bound {:g} mm after {} refinement{} ({}; "
          "worst triangle at ({:.1f}, {:.1f}){}){}",
          reg.name, region, kept.report.error_mm, bound, rounds, rounds == 1 ? "" : "s", why, at.x(), at.y(),
          blame,
          kept_rounds == rounds ? std::string()
          : kept_rounds == 0
              ? std::string("; the unrefined mesh, whose error this is, came closest and is kept")
              : fmt::format("; the mesh after {} refinement{}, whose error this is, came closest and is kept",
                            kept_rounds, kept_rounds == 1 ? "" : "s"));
    };
    if (rounds >= std::size_t(std::max(0, options.max_refinements))) {
      stop("no refinement rounds left");
      return;
    }
    stalled = worst > 0.9 * last_worst ? stalled + 1 : 0;
    if (stalled >= 2) {
      // Two rounds of smaller triangles did not bring the worst error down: a step in the scan (an occluded
      // flank) that no size follows, so further rounds would only add triangles.
      stop(
          "the last two rounds did not lower the worst error: a step in the scan the triangles do not "
          "follow");
      return;
    }
    last_worst = std::min(last_worst, worst);
    std::size_t lowered = 0, steps = 0;
    for (std::size_t t = 0; t < error.size(); ++t) {
      if (!(error[t] > bound)) continue;
      const auto& tri = m.triangles[t];
      const Vec3 &a = m.xyz[std::size_t(tri[0])], &b = m.xyz[std::size_t(tri[1])],
                 &c = m.xyz[std::size_t(tri[2])];
      const Vec2 ua = m.uv[std::size_t(tri[0])];
      const Vec2 ub = unwrapped_near(m.uv[std::size_t(tri[1])], ua, period);
      const Vec2 uc = unwrapped_near(m.uv[std::size_t(tri[2])], ua, period);
      const Vec2 centre = (ua + ub + uc) / 3.0;
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      const double now = std::min(size.at(centre), longest);
      if (error[t] > longest) {
        // Farther from the surface than the triangle is long: not a curve a smaller triangle follows but a
        // step in the scan (an occluded flank), which refinement would only fill with triangles.
        ++steps;
        continue;
      }
      const double factor = std::clamp(0.7 * std::sqrt(bound / error[t]), 0.5, 0.6);
      const double want = std::max(floor_mm, now * factor);
      // At the centre and the corners, so the smaller size covers the whole triangle and not a point.
      for (const Vec2& p : {centre, ua, ub, uc}) {
        if (want < 0.95 * size.at(p)) {
          size.lower(p, want);
          ++lowered;
        }
      }
    }
    if (lowered == 0) {
      stop(steps > 0
               ? fmt::format("{} triangle{} over the bound lie across a step in the scan, farther from "
                             "it than they are long, which smaller triangles do not follow",
                             steps, steps == 1 ? "" : "s")
               : fmt::format("the triangles over the bound are at the smallest edge, {:.2f} mm", floor_mm));
      return;
    }
    if (double(m.triangles.size()) > options.max_refinement_growth * double(first_triangles)) {
      // One round can take a region far past the cap (the lowered sizes compound around a step), so the
      // note says how far it went.
      stop(
          fmt::format("the last round took it to {:.1f} times its unrefined triangle count, past the cap of "
                      "{:g}",
                      double(m.triangles.size()) / double(first_triangles), options.max_refinement_growth));
      return;
    }
    size.settle();
    RegionPart previous = std::move(part);
    valid_front_mesh(region, size);
    ++rounds;
    RegionPart& next = parts[std::size_t(region)];
    next.report.error_bound_mm = bound;
    if (!next.report.meshed) {
      // A denser mesh that cannot be built (the front no longer closes): keep the last one that was.
      const std::string why = next.report.failure;
      parts[std::size_t(region)] = std::move(previous);
      parts[std::size_t(region)].report.refinements = rounds - 1;
      parts[std::size_t(region)].report.error_note = fmt::format(
          "region '{}' (id {}): error {:.2f} mm above its bound {:g} mm; refining further "
          "failed ({}), so the mesh before that round is kept",
          reg.name, region, worst, bound, why);
      return;
    }
  }
}

void RegionMesher::State::improve(RegionPart& part, int region, const std::vector<int>& local_of) {
  if (!options.flip_edges && options.smoothing_iterations == 0) return;
  TriangleMesh m = part_mesh(part, region, &local_of);
  FlipOptions flips;
  flips.surface_tolerance_mm = map->regions[std::size_t(region)].max_error_mm;
  flips.rebuild_edges = false;
  SmoothOptions smooth;
  smooth.iterations = options.smoothing_iterations;
  smooth.regions = {region};
  RegionMeshReport& rep = part.report;
  if (options.flip_edges) rep.flips += flip_edges(m, *surface, flips);
  if (options.smoothing_iterations > 0) rep.smoothing_moves += smooth_mesh(m, *map, *surface, smooth);
  if (options.flip_edges) rep.flips += flip_edges(m, *surface, flips);
  for (std::size_t i = 0; i < part.nodes.size(); ++i) {
    part.nodes[i].uv = m.uv[i];
    part.nodes[i].xyz = m.xyz[i];
  }
  part.triangles = std::move(m.triangles);
}

void RegionMesher::State::assemble() {
  TriangleMesh m;
  m.n_angle = map->n_angle;
  m.n_height = map->n_height;
  m.uv = b_uv;
  m.xyz = b_xyz;
  m.node_size_mm = b_size;
  m.node_origin = b_origin;
  m.segment_nodes = chains;
  m.segment_line.assign(map->segments.size(), -1);
  for (std::size_t s = 0; s < map->segments.size(); ++s) {
    const Segment& seg = map->segments[s];
    if (seg.kind == SegmentKind::line && !seg.lines.empty()) m.segment_line[s] = seg.lines.front();
  }
  std::vector<int> global;
  node_home.assign(m.uv.size(), {-1, -1});
  for (std::size_t r = 0; r < parts.size(); ++r) {
    const RegionPart& part = parts[r];
    if (!part.report.meshed) continue;
    global.assign(part.nodes.size(), -1);
    for (std::size_t i = 0; i < part.nodes.size(); ++i) {
      const LocalNode& n = part.nodes[i];
      if (n.global >= 0) {
        global[i] = n.global;
        continue;
      }
      global[i] = int(m.uv.size());
      node_home.push_back({int(r), int(i)});
      m.uv.push_back(n.uv);
      m.xyz.push_back(n.xyz);
      m.node_size_mm.push_back(n.size);
      m.node_origin.push_back({NodeOrigin::Kind::interior, int(r)});
    }
    for (const auto& t : part.triangles) {
      m.triangles.push_back(
          {global[std::size_t(t[0])], global[std::size_t(t[1])], global[std::size_t(t[2])]});
      m.triangle_region.push_back(int(r));
    }
  }
  m.rebuild_edges();
  mesh = std::move(m);
  reports.clear();
  for (const RegionPart& part : parts) reports.push_back(part.report);
}

RegionPlan default_plan(const Region& region, const MesherOptions& options) {
  return {options.mode, splitmix(region.seed ^ splitmix(options.seed)), region.target_edge_mm};
}

// Every region, on the machine's cores: the regions share only their boundary nodes, which are fixed
// before any is meshed, so each is meshed alone. The one thing that couples them is the triangle budget,
// which the regions spend in id order. So each is first meshed seeing the whole budget, with what it asked
// of it recorded; then the budget is replayed in id order, and from the first region the order would
// have refused or held to less, the regions are meshed again one by one as the order has it. The mesh is
// therefore the one the regions meshed one by one in id order give, bit for bit, whatever the threads.
void RegionMesher::State::mesh_all_regions() {
  const std::size_t n = map->regions.size();
  parts.assign(n, {});
  demand.assign(n, {});
  if (!samples) samples = std::make_unique<SampleCache>(*surface, map->n_angle, map->n_height);
  if (options.threads == 1) {
    for (std::size_t r = 0; r < n; ++r) {
      if (progress != nullptr) {
        progress->advance(double(r) / double(n),
                          fmt::format("region '{}' ({} of {})", map->regions[r].name, r + 1, n));
      }
      mesh_region(int(r));
    }
    if (progress != nullptr) progress->advance(1.0);
    return;
  }
  // Largest first (by the triangles the target edge asks for), so one large region does not end the run
  // alone on one core.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  auto cost = [&](std::size_t r) {
    const Region& reg = map->regions[r];
    const double t = plans[r].target_edge_mm;
    return reg.meshed() ? reg.area_mm2 / (t * t) : 0.0;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost(a) > cost(b); });
  // Each thread reads the scan through its own cache of samples (the cache fills as it is read).
  const std::thread::id caller = std::this_thread::get_id();
  std::mutex caches_mutex;
  std::map<std::thread::id, std::unique_ptr<SampleCache>> caches;
  auto cache_here = [&]() -> const SampleCache* {
    if (std::this_thread::get_id() == caller) return samples.get();
    const std::lock_guard lock(caches_mutex);
    auto& c = caches[std::this_thread::get_id()];
    if (!c) c = std::make_unique<SampleCache>(*surface, map->n_angle, map->n_height);
    return c.get();
  };
  // Each region is reported as it is done, from the thread that meshed it, in the order they finish.
  std::mutex done_mutex;
  std::size_t done = 0;
  std::vector<std::function<void()>> tasks;
  tasks.reserve(n);
  for (const std::size_t r : order) {
    tasks.emplace_back([&, r] {
      if (progress != nullptr && progress->cancelled()) return;
      mesh_region(int(r), cache_here());
      const std::lock_guard lock(done_mutex);
      ++done;
      if (progress != nullptr) {
        progress->advance(double(done) / double(n),
                          fmt::format("region '{}' ({} of {})", map->regions[r].name, done, n));
      }
    });
  }
  whole_budget = true;
  try {
    run_tasks(tasks, options.threads);
  } catch (...) {
    whole_budget = false;
    throw;
  }
  whole_budget = false;
  check_progress(progress);
  // The budget replayed in id order.
  const std::size_t budget = triangle_budget();
  std::size_t used = 0;
  for (std::size_t r = 0; r < n; ++r) {
    const std::size_t left = budget > used ? budget - used : 0;
    const bool refused = parts[r].report.failure_code == MeshFailure::over_budget;
    if (refused || demand[r].wanted > double(left) || demand[r].built >= left) {
      for (std::size_t q = r; q < n; ++q) parts[q] = RegionPart{};
      for (std::size_t q = r; q < n; ++q) {
        if (progress != nullptr) {
          progress->advance(double(q) / double(n), fmt::format("region '{}' ({} of {}, within the budget)",
                                                               map->regions[q].name, q + 1, n));
        }
        mesh_region(int(q));
      }
      break;
    }
    if (parts[r].report.meshed) used += parts[r].triangles.size();
  }
  if (progress != nullptr) progress->advance(1.0);
}

RegionMesher::RegionMesher(std::unique_ptr<State> state) : state_(std::move(state)) {}

RegionMesher::RegionMesher(const RegionMap& map, const Surface& surface, const MesherOptions& options,
                           Progress* progress)
    : state_(std::make_unique<State>()) {
  State& st = *state_;
  st.map = &map;
  st.surface = &surface;
  st.options = options;
  if (!(options.l1 > 0 && options.l1 <= 1) || !(options.l2 > 0)) {
    throw ArgumentError(
        fmt::format("Figure 5 thresholds must satisfy 0 < L1 <= 1 and L2 > 0 (got L1 = {}, L2 = {})",
                    options.l1, options.l2));
  }
  st.plans.resize(map.regions.size());
  for (std::size_t r = 0; r < map.regions.size(); ++r) {
    const Region& reg = map.regions[r];
    st.plans[r] = default_plan(reg, options);
  }
  for (const auto& [r, plan] : options.plans) {
    if (r < 0 || std::size_t(r) >= map.regions.size())
      throw ArgumentError(
          fmt::format("a plan names region {}, but the map has {} regions", r, map.regions.size()));
    if (!(plan.target_edge_mm > 0) || !std::isfinite(plan.target_edge_mm))
      throw ArgumentError(fmt::format("region '{}': edge length must be positive (got {})",
                                      map.regions[std::size_t(r)].name, plan.target_edge_mm));
    st.plans[std::size_t(r)] = plan;
  }
  BoundaryOptions boundary = options.boundary;
  boundary.follow_surface_curvature = boundary.follow_surface_curvature || options.curvature_sizing;
  {
    // Regions past the budget at their target edge alone (area / (sqrt(3)/4 t^2)) are refused before any
    // boundary is placed, so a tiny edge costs neither a boundary nor a front.
    std::size_t left = st.triangle_budget();
    st.unplaced.assign(map.regions.size(), 0.0);
    for (const Region& reg : map.regions) {
      if (!reg.meshed()) continue;
      const double t = st.plans[std::size_t(reg.id)].target_edge_mm;
      const double wanted = reg.area_mm2 / (std::sqrt(3.0) / 4 * t * t);
      if (wanted > double(left)) {
        st.unplaced[std::size_t(reg.id)] = wanted;
        boundary.unplaced_regions.push_back(reg.id);
      } else {
        left -= std::size_t(wanted);
      }
    }
  }
  st.boundary = initialize_boundary(map, surface, boundary, progress);
  st.build_boundary_nodes();
  st.progress = progress;
  st.mesh_all_regions();
  st.progress = nullptr;
  st.assemble();
}

RegionMesher::~RegionMesher() = default;
RegionMesher::RegionMesher(RegionMesher&&) noexcept = default;
RegionMesher& RegionMesher::operator=(RegionMesher&&) noexcept = default;

const TriangleMesh& RegionMesher::mesh() const noexcept { return state_->mesh; }
const std::vector<RegionMeshReport>& RegionMesher::reports() const noexcept { return state_->reports; }
const RegionMap& RegionMesher::map() const noexcept { return *state_->map; }
const Surface& RegionMesher::surface() const noexcept { return *state_->surface; }
const BoundaryNodes& RegionMesher::boundary() const noexcept { return state_->boundary; }

const RegionPlan& RegionMesher::plan(int region) const {
  if (region < 0 || std::size_t(region) >= state_->plans.size())
    throw ArgumentError(fmt::format("no region {}", region));
  return state_->plans[std::size_t(region)];
}

const RegionMeshReport& RegionMesher::remesh_region(int region, const RegionPlan& plan, Progress* progress) {
  State& st = *state_;
  if (region < 0 || std::size_t(region) >= st.plans.size())
    throw ArgumentError(fmt::format("no region {} to remesh (the map has {})", region, st.plans.size()));
  const Region& reg = st.map->regions[std::size_t(region)];
  if (!reg.meshed()) {
    throw ArgumentError(fmt::format("region '{}' is {}: it is not meshed", reg.name,
                                    reg.is_void ? "a void of the scan" : "a hole"));
  }
  if (!(plan.target_edge_mm > 0) || !std::isfinite(plan.target_edge_mm)) {
    throw ArgumentError(
        fmt::format("region '{}': edge length must be positive (got {})", reg.name, plan.target_edge_mm));
  }
  if (std::size_t(region) < st.unplaced.size() && st.unplaced[std::size_t(region)] > 0) {
    throw ArgumentError(fmt::format(
        "region '{}' was refused for the triangle budget before its boundary was placed, so it cannot be "
        "remeshed alone; mesh the line set again with a larger target edge for it",
        reg.name));
  }
  // Kept until the region is meshed, so a cancelled remesh leaves the mesher as it was.
  const RegionPlan old_plan = st.plans[std::size_t(region)];
  RegionPart old_part = st.parts[std::size_t(region)];
  st.plans[std::size_t(region)] = plan;
  st.progress = progress;
  try {
    if (progress != nullptr) progress->advance(0.0, fmt::format("region '{}'", reg.name));
    st.mesh_region(region);
  } catch (...) {
    st.progress = nullptr;
    st.plans[std::size_t(region)] = old_plan;
    st.parts[std::size_t(region)] = std::move(old_part);
    throw;
  }
  st.progress = nullptr;
  if (!st.parts[std::size_t(region)].report.meshed && old_part.report.meshed) {
    // Nothing is lost to a plan that cannot be meshed: the region keeps the mesh it had.
    const std::string why = st.parts[std::size_t(region)].report.failure;
    st.plans[std::size_t(region)] = old_plan;
    st.parts[std::size_t(region)] = std::move(old_part);
    throw ArgumentError(fmt::format("{}; the region keeps the mesh it had", why));
  }
  st.assemble();
  if (progress != nullptr) progress->advance(1.0, fmt::format("region '{}'", reg.name));
  return st.reports[std::size_t(region)];
}

MoveResult RegionMesher::move_node(int node, const Vec2& target_uv) {
  State& st = *state_;
  MoveResult r = meshing::move_node(st.mesh, *st.map, *st.surface, node, target_uv);
  if (!r.moved) return r;
  const auto n = std::size_t(node);
  const auto [region, local] = st.node_home[n];
  if (region >= 0) {
    LocalNode& ln = st.parts[std::size_t(region)].nodes[std::size_t(local)];
    ln.uv = r.uv;
    ln.xyz = r.xyz;
    return r;
  }
  // A boundary node: every part that holds it, and the segment's node chain as initialized.
  st.b_uv[n] = r.uv;
  st.b_xyz[n] = r.xyz;
  for (RegionPart& part : st.parts) {
    for (LocalNode& ln : part.nodes) {
      if (ln.global == node) {
        ln.uv = r.uv;
        ln.xyz = r.xyz;
      }
    }
  }
  const NodeOrigin& origin = st.mesh.node_origin[n];
  if (origin.kind == NodeOrigin::Kind::segment && origin.id >= 0 &&
      std::size_t(origin.id) < st.chains.size()) {
    const auto& chain = st.chains[std::size_t(origin.id)];
    SegmentNodes& sn = st.boundary.segments[std::size_t(origin.id)];
    for (std::size_t i = 0; i < chain.size() && i < sn.uv.size(); ++i) {
      if (chain[i] != node) continue;
      // SegmentNodes keep u unwrapped along the segment: the new u by whole turns nearest the old one.
      const double period = st.map->n_angle;
      const double u = r.uv.x() + std::round((sn.uv[i].x() - r.uv.x()) / period) * period;
      sn.uv[i] = Vec2(u, r.uv.y());
      sn.xyz[i] = r.xyz;
    }
  }
  return r;
}

MesherSnapshot RegionMesher::snapshot() const {
  const State& st = *state_;
  return {st.boundary, st.mesh, st.plans, st.reports};
}

// Rebuilds each region's part from the assembled mesh: the boundary nodes its triangles use, then its new
// nodes (origin: this region), each in mesh order, so assemble() numbers the new nodes as they are.
void RegionMesher::State::restore_parts() {
  const std::size_t nb = b_uv.size();
  parts.assign(map->regions.size(), {});
  std::vector<std::vector<int>> used(map->regions.size());
  std::vector<int> seen(mesh.node_count(), -1);  // the last region that took a boundary node
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int r = mesh.triangle_region[t];
    for (const int g : mesh.triangles[t]) {
      if (std::size_t(g) < nb && seen[std::size_t(g)] != r) {
        seen[std::size_t(g)] = r;
        used[std::size_t(r)].push_back(g);
      }
    }
  }
  for (std::size_t g = nb; g < mesh.node_count(); ++g)
    used[std::size_t(mesh.node_origin[g].id)].push_back(int(g));
  std::vector<std::vector<std::size_t>> triangles_of(map->regions.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    triangles_of[std::size_t(mesh.triangle_region[t])].push_back(t);
  }
  std::vector<int> local(mesh.node_count(), -1);
  for (std::size_t r = 0; r < parts.size(); ++r) {
    RegionPart& part = parts[r];
    part.report = reports[r];
    std::vector<int>& nodes = used[r];
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    for (const int g : nodes) {
      const auto gi = std::size_t(g);
      local[gi] = int(part.nodes.size());
      part.nodes.push_back({mesh.uv[gi], mesh.xyz[gi], mesh.node_size_mm[gi], gi < nb ? g : -1});
    }
    for (const std::size_t t : triangles_of[r]) {
      const auto& tri = mesh.triangles[t];
      part.triangles.push_back(
          {local[std::size_t(tri[0])], local[std::size_t(tri[1])], local[std::size_t(tri[2])]});
    }
    for (const int g : nodes) local[std::size_t(g)] = -1;
  }
}

RegionMesher RegionMesher::restore(const RegionMap& map, const Surface& surface, const MesherOptions& options,
                                   MesherSnapshot snapshot) {
  auto st = std::make_unique<State>();
  st->map = &map;
  st->surface = &surface;
  st->options = options;
  const TriangleMesh& m = snapshot.mesh;
  m.validate("restoring a saved mesh");
  auto wrong = [](const std::string& what) {
    throw ArgumentError("the saved mesh does not fit the region map: " + what);
  };
  const std::size_t regions = map.regions.size(), segments = map.segments.size();
  if (m.n_angle != map.n_angle || m.n_height != map.n_height)
    wrong(fmt::format("it is {} x {}, the map {} x {}", m.n_angle, m.n_height, map.n_angle, map.n_height));
  if (snapshot.plans.size() != regions || snapshot.reports.size() != regions)
    wrong(fmt::format("{} plans and {} reports for {} regions", snapshot.plans.size(),
                      snapshot.reports.size(), regions));
  if (m.segment_nodes.size() != segments || snapshot.boundary.segments.size() != segments ||
      snapshot.boundary.endpoint_size_mm.size() != map.endpoints.size())
    wrong(fmt::format("{} node chains for {} segments", m.segment_nodes.size(), segments));
  std::size_t nb = 0;
  while (nb < m.node_count() && m.node_origin[nb].kind != NodeOrigin::Kind::interior) ++nb;
  for (std::size_t i = 0; i < m.node_count(); ++i) {
    const NodeOrigin& o = m.node_origin[i];
    const bool interior = o.kind == NodeOrigin::Kind::interior;
    if (interior != (i >= nb)) wrong(fmt::format("node {} is out of order (boundary nodes come first)", i));
    const std::size_t limit = interior                              ? regions
                              : o.kind == NodeOrigin::Kind::segment ? segments
                                                                    : map.endpoints.size();
    if (o.id < 0 || std::size_t(o.id) >= limit) wrong(fmt::format("node {} has origin id {}", i, o.id));
  }
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const int r = m.triangle_region[t];
    if (r < 0 || std::size_t(r) >= regions || !map.regions[std::size_t(r)].meshed())
      wrong(fmt::format("triangle {} is in region {}, which is not meshed", t, r));
    for (const int g : m.triangles[t]) {
      const NodeOrigin& o = m.node_origin[std::size_t(g)];
      if (o.kind == NodeOrigin::Kind::interior && o.id != r)
        wrong(fmt::format("triangle {} of region {} uses node {} of region {}", t, r, g, o.id));
    }
  }
  for (std::size_t r = 0; r < regions; ++r) {
    if (snapshot.reports[r].region != int(r))
      wrong(fmt::format("report {} is for region {}", r, snapshot.reports[r].region));
  }
  for (std::size_t s = 0; s < segments; ++s) {
    for (const int g : m.segment_nodes[s]) {
      if (std::size_t(g) >= nb) wrong(fmt::format("segment {} runs through interior node {}", s, g));
    }
  }
  st->boundary = std::move(snapshot.boundary);
  st->b_uv.assign(m.uv.begin(), m.uv.begin() + std::ptrdiff_t(nb));
  st->b_xyz.assign(m.xyz.begin(), m.xyz.begin() + std::ptrdiff_t(nb));
  st->b_size.assign(m.node_size_mm.begin(), m.node_size_mm.begin() + std::ptrdiff_t(nb));
  st->b_origin.assign(m.node_origin.begin(), m.node_origin.begin() + std::ptrdiff_t(nb));
  st->chains = m.segment_nodes;
  st->plans = std::move(snapshot.plans);
  st->reports = std::move(snapshot.reports);
  st->mesh = std::move(snapshot.mesh);
  st->restore_parts();
  // The node homes as assemble() numbers them: by region, then by local id.
  st->node_home.assign(st->mesh.node_count(), {-1, -1});
  std::size_t next = nb;
  for (std::size_t r = 0; r < st->parts.size(); ++r) {
    const RegionPart& part = st->parts[r];
    if (!part.report.meshed) continue;
    for (std::size_t i = 0; i < part.nodes.size(); ++i) {
      if (part.nodes[i].global >= 0) continue;
      if (next >= st->node_home.size()) wrong("more new nodes in the regions than in the mesh");
      st->node_home[next++] = {int(r), int(i)};
    }
  }
  if (next != st->node_home.size()) wrong("nodes that no meshed region's triangle uses");
  return RegionMesher(std::move(st));
}

std::vector<std::array<Vec2, 3>> RegionMesher::region_triangles(int region) const {
  const RegionPart& part = state_->parts.at(std::size_t(region));
  std::vector<std::array<Vec2, 3>> out;
  out.reserve(part.triangles.size());
  for (const auto& t : part.triangles) {
    out.push_back({part.nodes[std::size_t(t[0])].uv, part.nodes[std::size_t(t[1])].uv,
                   part.nodes[std::size_t(t[2])].uv});
  }
  return out;
}

}  // namespace scanmesh::meshing

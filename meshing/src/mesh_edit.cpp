#include "scanmesh/meshing/mesh_edit.hpp"

#include <fmt/format.h>

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/quality.hpp"

// Adjacency is built by hand (node -> triangles, edge -> triangles in a hash map): these edits touch one
// node's star or one edge's pair at a time, so no half-edge structure is needed here. CGAL's constrained
// Delaunay triangulation fills the cavities refill_folds opens.

namespace scanmesh::meshing {
namespace {

// A triangle whose doubled area is at most this share of its longest side squared is degenerate (a sliver
// thinner than 1e-9 of its length), in (u, v) and, against the surface normal, in 3D.
constexpr double kMinRelativeArea = 1e-9;

// Triangle quality gamma = 2 r_in / r_circ = (b + c - a)(c + a - b)(a + b - c) / (a b c) in 3D.
// Local until the shared quality module is merged; then this can use its gamma instead.
double gamma_3d(const Vec3& p, const Vec3& q, const Vec3& r) {
  const double a = (q - r).norm(), b = (r - p).norm(), c = (p - q).norm();
  const double abc = a * b * c;
  if (!(abc > 0.0)) return 0.0;
  return std::max(0.0, (b + c - a) * (c + a - b) * (a + b - c) / abc);
}

double wrap_u(double u, int period) {
  double w = std::fmod(u, double(period));
  if (w < 0.0) w += period;
  if (w >= period) w -= period;
  return w;
}

double unwrap_near(double u, double ref_u, int period) {
  return u + std::round((ref_u - u) / period) * period;
}

enum class Fault {
  none,
  flat_uv,    // not counter-clockwise in (u, v), or degenerate there
  flat_3d,    // its 3D normal does not point along the surface normal, or it is degenerate in 3D
  undefined,  // the surface is undefined at its centroid
};

const char* describe(Fault f) {
  switch (f) {
    case Fault::flat_uv:
      return "would invert or degenerate in (u, v)";
    case Fault::flat_3d:
      return "would turn against the surface normal or degenerate in 3D";
    case Fault::undefined:
      return "would have its centroid where the surface is undefined";
    case Fault::none:
      break;
  }
  return "is fine";
}

// uv: unwrapped together (continuous across the seam).
Fault triangle_fault(const Surface& surface, const std::array<Vec2, 3>& uv, const std::array<Vec3, 3>& xyz) {
  const Vec2 e1 = uv[1] - uv[0], e2 = uv[2] - uv[0], e3 = uv[2] - uv[1];
  const double l2 = std::max({e1.squaredNorm(), e2.squaredNorm(), e3.squaredNorm()});
  const double area2 = e1.x() * e2.y() - e1.y() * e2.x();
  if (!(area2 > kMinRelativeArea * l2)) return Fault::flat_uv;
  const Vec2 centre = (uv[0] + uv[1] + uv[2]) / 3.0;
  const auto at = surface.evaluate(centre.x(), centre.y());
  if (!at) return Fault::undefined;
  const Vec3 f1 = xyz[1] - xyz[0], f2 = xyz[2] - xyz[0], f3 = xyz[2] - xyz[1];
  const double m2 = std::max({f1.squaredNorm(), f2.squaredNorm(), f3.squaredNorm()});
  if (!(f1.cross(f2).dot(at->normal) > kMinRelativeArea * m2)) return Fault::flat_3d;
  return Fault::none;
}

std::vector<std::vector<int>> node_triangles(const TriangleMesh& mesh) {
  std::vector<std::vector<int>> out(mesh.node_count());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int n : mesh.triangles[t]) out[std::size_t(n)].push_back(int(t));
  }
  return out;
}

// The nodes next to each node, sorted, from each node's triangles (`incident`, as node_triangles gives).
std::vector<std::vector<int>> node_neighbours(const TriangleMesh& mesh,
                                              const std::vector<std::vector<int>>& incident) {
  std::vector<std::vector<int>> out(mesh.node_count());
  for (std::size_t n = 0; n < mesh.node_count(); ++n) {
    for (const int t : incident[n]) {
      for (const int m : mesh.triangles[std::size_t(t)]) {
        if (std::size_t(m) != n) out[n].push_back(m);
      }
    }
    std::sort(out[n].begin(), out[n].end());
    out[n].erase(std::unique(out[n].begin(), out[n].end()), out[n].end());
  }
  return out;
}

std::vector<int> triangles_of(const TriangleMesh& mesh, int node) {
  std::vector<int> out;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    if (std::find(tri.begin(), tri.end(), node) != tri.end()) out.push_back(int(t));
  }
  return out;
}

// The star of `node` (its incident triangles `tris`) with the node put at (uv, xyz), uv unwrapped.
struct Star {
  const TriangleMesh& mesh;
  const std::vector<int>& tris;
  int node;

  void corners(int t, const Vec2& uv, const Vec3& xyz, std::array<Vec2, 3>& c_uv,
               std::array<Vec3, 3>& c_xyz) const {
    const auto& tri = mesh.triangles[std::size_t(t)];
    for (std::size_t k = 0; k < 3; ++k) {
      if (tri[k] == node) {
        c_uv[k] = uv;
        c_xyz[k] = xyz;
      } else {
        c_uv[k] = mesh.uv_near(tri[k], uv.x());
        c_xyz[k] = mesh.xyz[std::size_t(tri[k])];
      }
    }
  }

  // The first incident triangle that would fail, or {-1, none}.
  std::pair<int, Fault> fault(const Surface& surface, const Vec2& uv, const Vec3& xyz) const {
    std::array<Vec2, 3> c_uv;
    std::array<Vec3, 3> c_xyz;
    for (int t : tris) {
      corners(t, uv, xyz, c_uv, c_xyz);
      if (const Fault f = triangle_fault(surface, c_uv, c_xyz); f != Fault::none) return {t, f};
    }
    return {-1, Fault::none};
  }

  double min_gamma(const Vec2& uv, const Vec3& xyz) const {
    std::array<Vec2, 3> c_uv;
    std::array<Vec3, 3> c_xyz;
    double g = 1.0;
    for (int t : tris) {
      corners(t, uv, xyz, c_uv, c_xyz);
      g = std::min(g, gamma_3d(c_xyz[0], c_xyz[1], c_xyz[2]));
    }
    return g;
  }
};

// A point of a polyline, with its arc length t from the first point (index units).
struct PolylinePoint {
  Vec2 uv = Vec2::Zero();  // in the polyline's own unwrapped u
  double t = 0.0;
  double distance = 0.0;
};

double polyline_length(const std::vector<Vec2>& points) {
  double length = 0.0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) length += (points[i + 1] - points[i]).norm();
  return length;
}

// The point of `points` (u unwrapped along it) nearest q, among arc lengths [t_lo, t_hi]; q is compared
// shifted by whole turns to lie nearest each piece. The first of equally near points wins.
PolylinePoint nearest_on_polyline(const std::vector<Vec2>& points, const Vec2& q, int period, double t_lo,
                                  double t_hi) {
  PolylinePoint best{points.front(), 0.0, HUGE_VAL};
  double t0 = 0.0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const Vec2& a = points[i];
    const Vec2& b = points[i + 1];
    const Vec2 ab = b - a;
    const double len = ab.norm();
    const double t1 = t0 + len;
    if (t1 >= t_lo && t0 <= t_hi) {
      const Vec2 qs(unwrap_near(q.x(), 0.5 * (a.x() + b.x()), period), q.y());
      double s = len > 0.0 ? (qs - a).dot(ab) / (len * len) : 0.0;
      if (len > 0.0) s = std::clamp(s, std::max(0.0, (t_lo - t0) / len), std::min(1.0, (t_hi - t0) / len));
      const Vec2 p = a + s * ab;
      const double d = (qs - p).norm();
      if (d < best.distance) best = {p, t0 + s * len, d};
    }
    t0 = t1;
  }
  return best;
}

struct Target {
  Vec2 uv;  // u as on the polyline (any whole turn)
  std::string refusal;
};

// Where a segment node goes for `target`: the nearest point of its segment, strictly between its chain
// neighbours.
Target segment_target(const TriangleMesh& mesh, const RegionMap& map, int node, const Vec2& target) {
  const int s = mesh.node_origin[std::size_t(node)].id;
  if (s < 0 || std::size_t(s) >= map.segments.size() || std::size_t(s) >= mesh.segment_nodes.size()) {
    throw ArgumentError(
        fmt::format("node {} lies on segment {}, which the region map or the mesh lacks", node, s));
  }
  const auto& chain = mesh.segment_nodes[std::size_t(s)];
  std::size_t k = 1;
  while (k + 1 < chain.size() && chain[k] != node) ++k;
  if (k + 1 >= chain.size()) {
    throw ArgumentError(fmt::format("node {} lies on segment {} but is not inside its chain", node, s));
  }
  const auto& points = map.segments[std::size_t(s)].points;
  if (points.size() < 2) {
    return {Vec2::Zero(),
            fmt::format("node {} lies on segment {}, which has no polyline to move along", node, s)};
  }
  const int period = mesh.n_angle;
  const double length = polyline_length(points);
  const int prev = chain[k - 1], next = chain[k + 1];
  const double t_node = nearest_on_polyline(points, mesh.uv[std::size_t(node)], period, 0.0, length).t;
  const double t_prev =
      k - 1 == 0 ? 0.0 : nearest_on_polyline(points, mesh.uv[std::size_t(prev)], period, 0.0, t_node).t;
  const double t_next =
      k + 1 == chain.size() - 1
          ? length
          : nearest_on_polyline(points, mesh.uv[std::size_t(next)], period, t_node, length).t;
  const PolylinePoint p = nearest_on_polyline(points, target, period, 0.0, length);
  if (!(p.t > t_prev)) {
    return {Vec2::Zero(), fmt::format("node {} lies on segment {}: the target's nearest point on it is past "
                                      "the previous chain node {}",
                                      node, s, prev)};
  }
  if (!(p.t < t_next)) {
    return {Vec2::Zero(), fmt::format("node {} lies on segment {}: the target's nearest point on it is past "
                                      "the next chain node {}",
                                      node, s, next)};
  }
  return {p.uv, {}};
}

}  // namespace

MoveResult move_node(TriangleMesh& mesh, const RegionMap& map, const Surface& surface, int node,
                     const Vec2& target_uv) {
  mesh.validate("mesh edit");
  if (node < 0 || std::size_t(node) >= mesh.node_count()) {
    throw ArgumentError(
        fmt::format("move_node: node {} is not in the mesh ({} nodes)", node, mesh.node_count()));
  }
  const std::size_t ni = std::size_t(node);
  MoveResult result;
  result.uv = mesh.uv[ni];
  result.xyz = mesh.xyz[ni];
  if (!target_uv.allFinite()) {
    result.reason = fmt::format("node {} cannot move to a non-finite target", node);
    return result;
  }
  Vec2 goal = target_uv;
  switch (mesh.node_origin[ni].kind) {
    case NodeOrigin::Kind::endpoint:
      result.reason = fmt::format("node {} is an endpoint, where segments meet; it does not move", node);
      return result;
    case NodeOrigin::Kind::segment: {
      Target t = segment_target(mesh, map, node, target_uv);
      if (!t.refusal.empty()) {
        result.reason = std::move(t.refusal);
        return result;
      }
      goal = t.uv;
      break;
    }
    case NodeOrigin::Kind::interior:
      break;
  }
  // Stored wrapped straight from the goal (so a target u in [0, n_angle) is kept exactly); checked unwrapped
  // next to the node's star.
  const Vec2 stored(wrap_u(goal.x(), mesh.n_angle), goal.y());
  const Vec2 to(unwrap_near(stored.x(), mesh.uv[ni].x(), mesh.n_angle), stored.y());
  const auto xyz = surface.position(stored.x(), stored.y());
  if (!xyz) {
    result.reason =
        fmt::format("node {} cannot move to (u, v) = ({:.3f}, {:.3f}): the surface is undefined there", node,
                    stored.x(), stored.y());
    return result;
  }
  const std::vector<int> tris = triangles_of(mesh, node);
  const Star star{mesh, tris, node};
  if (const auto [t, f] = star.fault(surface, to, *xyz); t >= 0) {
    const auto& tri = mesh.triangles[std::size_t(t)];
    result.reason =
        fmt::format("node {} cannot move to (u, v) = ({:.3f}, {:.3f}): triangle {} (nodes {}, {}, {}) {}",
                    node, stored.x(), stored.y(), t, tri[0], tri[1], tri[2], describe(f));
    return result;
  }
  mesh.uv[ni] = stored;
  mesh.xyz[ni] = *xyz;
  result.moved = true;
  result.uv = stored;
  result.xyz = *xyz;
  return result;
}

std::size_t smooth_mesh(TriangleMesh& mesh, const RegionMap& map, const Surface& surface,
                        const SmoothOptions& options) {
  mesh.validate("mesh edit");
  if (options.iterations < 0) throw ArgumentError("smooth_mesh: iterations must not be negative");
  std::vector<bool> in_filter(map.regions.size(), options.regions.empty());
  for (int r : options.regions) {
    if (r < 0 || std::size_t(r) >= map.regions.size()) {
      throw ArgumentError(fmt::format("smooth_mesh: region {} is not in the region map", r));
    }
    in_filter[std::size_t(r)] = true;
  }
  const auto incident = node_triangles(mesh);
  const auto neighbours = node_neighbours(mesh, incident);
  std::size_t moves = 0;
  for (int it = 0; it < options.iterations; ++it) {
    for (std::size_t n = 0; n < mesh.node_count(); ++n) {
      const NodeOrigin& origin = mesh.node_origin[n];
      if (origin.kind != NodeOrigin::Kind::interior || incident[n].empty()) continue;
      if (origin.id < 0 || std::size_t(origin.id) >= in_filter.size() || !in_filter[std::size_t(origin.id)]) {
        continue;
      }
      Vec3 mean = Vec3::Zero();
      for (int m : neighbours[n]) mean += mesh.xyz[std::size_t(m)];
      mean /= double(neighbours[n].size());
      const Vec2 here = mesh.uv[n];
      // The step towards the mean in the tangent plane, through the surface's Jacobian (least squares):
      // pulling the mean back along its radial ray instead would throw nodes on steep flanks far along the
      // flank, where the ray runs almost within the surface.
      const auto at = surface.evaluate(here.x(), here.y());
      if (!at) continue;
      const Vec3 d = mean - mesh.xyz[n];
      const double a11 = at->du.dot(at->du), a12 = at->du.dot(at->dv), a22 = at->dv.dot(at->dv);
      const double b1 = at->du.dot(d), b2 = at->dv.dot(d);
      const double det = a11 * a22 - a12 * a12;
      if (!(det > 1e-12 * a11 * a22)) continue;
      Vec2 pulled = here + Vec2(a22 * b1 - a12 * b2, a11 * b2 - a12 * b1) / det;
      if (pulled == here || !pulled.allFinite()) continue;
      // Two Gauss-Newton steps more towards the surface point nearest the mean: across an occluded step
      // the tangent plane at the node is far from the surface one cell away, and the first step alone
      // lands well short of the mean or beyond it. Each step is at most as long as the way gone so far (or
      // a cell); the move is still only kept where the star's tests below pass.
      for (int g = 0; g < 2; ++g) {
        const auto at2 = surface.evaluate(wrap_u(pulled.x(), mesh.n_angle), pulled.y());
        if (!at2) break;
        const Vec3 d2 = mean - at2->position;
        const double c11 = at2->du.dot(at2->du), c12 = at2->du.dot(at2->dv), c22 = at2->dv.dot(at2->dv);
        const double e1 = at2->du.dot(d2), e2 = at2->dv.dot(d2);
        const double dt = c11 * c22 - c12 * c12;
        if (!(dt > 1e-12 * c11 * c22)) break;
        Vec2 stepv = Vec2(c22 * e1 - c12 * e2, c11 * e2 - c12 * e1) / dt;
        const double lim = std::max(1.0, (pulled - here).norm());
        if (stepv.norm() > lim) stepv *= lim / stepv.norm();
        pulled += stepv;
        if (!pulled.allFinite()) break;
      }
      if (!pulled.allFinite()) continue;
      const Star star{mesh, incident[n], int(n)};
      const double before = star.min_gamma(here, mesh.xyz[n]);
      for (const double step : {1.0, 0.5, 0.25}) {
        const Vec2 to = here + step * (pulled - here);
        const Vec2 stored(wrap_u(to.x(), mesh.n_angle), to.y());
        const auto xyz = surface.position(stored.x(), stored.y());
        if (!xyz || star.min_gamma(to, *xyz) < before) continue;  // the cheap test first
        if (star.fault(surface, to, *xyz).first >= 0) continue;
        mesh.uv[n] = stored;
        mesh.xyz[n] = *xyz;
        ++moves;
        break;
      }
    }
  }
  return moves;
}

namespace {

using EdgeKey = std::pair<int, int>;
struct EdgeKeyHash {
  std::size_t operator()(const EdgeKey& k) const noexcept {
    return std::hash<std::uint64_t>()((std::uint64_t(std::uint32_t(k.first)) << 32U) |
                                      std::uint32_t(k.second));
  }
};
using EdgeSet = std::unordered_set<EdgeKey, EdgeKeyHash>;

// Each edge's triangles (the first two) and how many triangles use it.
struct EdgeUse {
  std::array<int, 2> tri{-1, -1};
  int uses = 0;
};
using EdgeUses = std::unordered_map<EdgeKey, EdgeUse, EdgeKeyHash>;

EdgeUses edge_uses(const TriangleMesh& mesh) {
  EdgeUses uses;
  uses.reserve(mesh.triangles.size() * 2);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (std::size_t k = 0; k < 3; ++k) {
      EdgeUse& e = uses[std::minmax(tri[k], tri[(k + 1) % 3])];
      if (e.uses < 2) e.tri[std::size_t(e.uses)] = int(t);
      ++e.uses;
    }
  }
  return uses;
}

// Whether `region` is one of `regions`, an empty list naming every region.
bool in_region_list(const std::vector<int>& regions, int region) {
  return regions.empty() || std::find(regions.begin(), regions.end(), region) != regions.end();
}

// triangle_fault of the mesh triangle `tri`, its (u, v) unwrapped next to its first node.
Fault mesh_triangle_fault(const TriangleMesh& mesh, const Surface& surface, const std::array<int, 3>& tri) {
  const double ref = mesh.uv[std::size_t(tri[0])].x();
  return triangle_fault(
      surface, {mesh.uv_near(tri[0], ref), mesh.uv_near(tri[1], ref), mesh.uv_near(tri[2], ref)},
      {mesh.xyz[std::size_t(tri[0])], mesh.xyz[std::size_t(tri[1])], mesh.xyz[std::size_t(tri[2])]});
}

EdgeSet segment_edges(const TriangleMesh& mesh) {
  EdgeSet out;
  for (const auto& chain : mesh.segment_nodes) {
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) out.insert(std::minmax(chain[i], chain[i + 1]));
  }
  return out;
}

}  // namespace

std::size_t flip_edges(TriangleMesh& mesh, const Surface& surface, const FlipOptions& options) {
  mesh.validate("mesh edit");
  if (options.max_passes < 0) throw ArgumentError("flip_edges: max_passes must not be negative");
  if (!(options.surface_tolerance_mm >= 0.0)) {
    throw ArgumentError("flip_edges: surface_tolerance_mm must not be negative");
  }
  using Key = EdgeKey;
  const EdgeSet on_segment = segment_edges(mesh);
  EdgeUses pairs = edge_uses(mesh);  // uses > 2: a non-manifold edge, never flipped
  const auto replace = [&](const Key& key, int from, int to) {
    auto& tri = pairs.at(key).tri;
    for (int& t : tri) {
      if (t == from) t = to;
    }
  };

  std::size_t flips = 0;
  for (int pass = 0; pass < options.max_passes; ++pass) {
    std::size_t this_pass = 0;
    std::vector<Key> keys;
    keys.reserve(pairs.size());
    for (const auto& [key, p] : pairs) {
      if (p.uses == 2 && !on_segment.contains(key)) keys.push_back(key);
    }
    std::sort(keys.begin(), keys.end());  // a fixed order, whatever the hash table's
    for (const Key& key : keys) {
      const auto found = pairs.find(key);
      if (found == pairs.end() || found->second.uses != 2) continue;
      const int t1 = found->second.tri[0], t2 = found->second.tri[1];
      if (mesh.triangle_region[std::size_t(t1)] != mesh.triangle_region[std::size_t(t2)]) continue;
      // t1 = (a, b, c) and t2 = (b, a, d), both counter-clockwise.
      const auto& tri1 = mesh.triangles[std::size_t(t1)];
      const auto& tri2 = mesh.triangles[std::size_t(t2)];
      std::size_t k1 = 0;
      while (k1 < 3 && Key(std::minmax(tri1[k1], tri1[(k1 + 1) % 3])) != key) ++k1;
      const int a = tri1[k1], b = tri1[(k1 + 1) % 3], c = tri1[(k1 + 2) % 3];
      std::size_t k2 = 0;
      while (k2 < 3 && !(tri2[k2] == b && tri2[(k2 + 1) % 3] == a)) ++k2;
      if (k2 == 3) continue;  // the pair is not consistently oriented: leave it
      const int d = tri2[(k2 + 2) % 3];
      if (c == d || pairs.contains(std::minmax(c, d))) continue;

      const double ref = mesh.uv[std::size_t(a)].x();
      const auto uv = [&](int n) { return mesh.uv_near(n, ref); };
      const auto xyz = [&](int n) { return mesh.xyz[std::size_t(n)]; };
      // The gain first: it is cheap, and most edges have none.
      const double old_min = std::min(gamma_3d(xyz(a), xyz(b), xyz(c)), gamma_3d(xyz(b), xyz(a), xyz(d)));
      const double new_min = std::min(gamma_3d(xyz(c), xyz(a), xyz(d)), gamma_3d(xyz(d), xyz(b), xyz(c)));
      if (!(new_min > old_min + options.min_gain)) continue;
      if (triangle_fault(surface, {uv(c), uv(a), uv(d)}, {xyz(c), xyz(a), xyz(d)}) != Fault::none ||
          triangle_fault(surface, {uv(d), uv(b), uv(c)}, {xyz(d), xyz(b), xyz(c)}) != Fault::none) {
        continue;
      }
      // Measured to the closest surface point: on a steep flank or an occluded wall the radial ray runs
      // nearly within the surface, and the radial offset overstates the distance many times.
      // Both ways, as the approximation error is measured: the new edge near the surface, and the surface
      // under the old edge near the new pair (where the old edge ran along a crest or a ledge's rim, the
      // new one may cut across it, its own points on the surface).
      bool near = true;
      for (const double t : {0.5, 0.25, 0.75}) {
        const auto offset = distance_to_surface(surface, (1 - t) * xyz(c) + t * xyz(d));
        near = near && offset && *offset <= options.surface_tolerance_mm;
        if (!near) break;
        const Vec2 q = (1 - t) * uv(a) + t * uv(b);
        const auto under = surface.position(wrap_u(q.x(), mesh.n_angle), q.y());
        if (!under) continue;
        const double old_distance = std::min(distance_to_triangle(*under, xyz(a), xyz(b), xyz(c)),
                                             distance_to_triangle(*under, xyz(b), xyz(a), xyz(d)));
        const double new_distance = std::min(distance_to_triangle(*under, xyz(c), xyz(a), xyz(d)),
                                             distance_to_triangle(*under, xyz(d), xyz(b), xyz(c)));
        near = new_distance <= std::max(options.surface_tolerance_mm, old_distance);
        if (!near) break;
      }
      if (!near) continue;

      mesh.triangles[std::size_t(t1)] = {c, a, d};
      mesh.triangles[std::size_t(t2)] = {d, b, c};
      pairs.erase(found);
      pairs[std::minmax(c, d)] = EdgeUse{{t1, t2}, 2};
      replace(std::minmax(b, c), t1, t2);
      replace(std::minmax(a, d), t2, t1);
      ++this_pass;
    }
    flips += this_pass;
    if (this_pass == 0) break;
  }
  if (options.rebuild_edges) mesh.rebuild_edges();
  return flips;
}

UntangleCount untangle(TriangleMesh& mesh, const Surface& surface, const std::vector<int>& regions) {
  mesh.validate("mesh edit");
  const auto in_regions = [&](int r) { return in_region_list(regions, r); };
  const auto fault_of = [&](const std::array<int, 3>& tri) {
    return mesh_triangle_fault(mesh, surface, tri);
  };
  const EdgeSet on_segment = segment_edges(mesh);
  constexpr int kPasses = 4;
  UntangleCount count;
  for (int pass = 0; pass < kPasses; ++pass) {
    std::size_t this_pass = 0;
    const auto incident = node_triangles(mesh);
    EdgeUses uses = edge_uses(mesh);  // kept up to date with every flip
    std::vector<bool> changed(mesh.triangles.size(), false);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (changed[t] || !in_regions(mesh.triangle_region[t]) || fault_of(mesh.triangles[t]) == Fault::none) {
        continue;
      }
      bool fixed = false;
      // A flip of one of its edges, where both new triangles have no fault.
      for (std::size_t k = 0; k < 3 && !fixed; ++k) {
        const auto tri = mesh.triangles[t];
        const int a = tri[k], b = tri[(k + 1) % 3], c = tri[(k + 2) % 3];
        const EdgeKey key = std::minmax(a, b);
        if (on_segment.contains(key)) continue;
        const auto found = uses.find(key);
        if (found == uses.end() || found->second.uses != 2) continue;
        const int t2 = found->second.tri[0] == int(t) ? found->second.tri[1] : found->second.tri[0];
        if (changed[std::size_t(t2)] || mesh.triangle_region[std::size_t(t2)] != mesh.triangle_region[t])
          continue;
        const auto& tri2 = mesh.triangles[std::size_t(t2)];
        std::size_t k2 = 0;
        while (k2 < 3 && !(tri2[k2] == b && tri2[(k2 + 1) % 3] == a)) ++k2;
        if (k2 == 3) continue;
        const int d = tri2[(k2 + 2) % 3];
        if (c == d || uses.contains(std::minmax(c, d))) continue;
        const std::array<int, 3> n1{c, a, d}, n2{d, b, c};
        if (fault_of(n1) != Fault::none || fault_of(n2) != Fault::none) continue;
        mesh.triangles[t] = n1;
        mesh.triangles[std::size_t(t2)] = n2;
        // The edge map follows the flip: a-b becomes c-d, b-c moves to t2 and a-d to t.
        uses.erase(found);
        uses[std::minmax(c, d)] = EdgeUse{{int(t), t2}, 2};
        const auto move_edge = [&](const EdgeKey& e, int from, int to) {
          for (int& u : uses.at(e).tri) {
            if (u == from) u = to;
          }
        };
        move_edge(std::minmax(b, c), int(t), t2);
        move_edge(std::minmax(a, d), t2, int(t));
        changed[t] = changed[std::size_t(t2)] = true;
        fixed = true;
        ++count.flips;
      }
      // Else an interior node moved towards the (u, v) centroid of its neighbours.
      for (std::size_t k = 0; k < 3 && !fixed; ++k) {
        const int n = mesh.triangles[t][k];
        const NodeOrigin& o = mesh.node_origin[std::size_t(n)];
        if (o.kind != NodeOrigin::Kind::interior || !in_regions(o.id)) continue;
        if (std::any_of(incident[std::size_t(n)].begin(), incident[std::size_t(n)].end(),
                        [&](int s) { return changed[std::size_t(s)]; })) {
          continue;
        }
        const Vec2 here = mesh.uv[std::size_t(n)];
        Vec2 centroid = Vec2::Zero();
        std::size_t neighbours = 0;
        for (const int s : incident[std::size_t(n)]) {
          for (const int q : mesh.triangles[std::size_t(s)]) {
            if (q == n) continue;
            centroid += mesh.uv_near(q, here.x());
            ++neighbours;
          }
        }
        if (neighbours == 0) continue;
        centroid /= double(neighbours);
        const Star star{mesh, incident[std::size_t(n)], n};
        for (const double step : {1.0, 0.5, 0.25, 0.75}) {
          const Vec2 to = here + step * (centroid - here);
          const Vec2 stored(wrap_u(to.x(), mesh.n_angle), to.y());
          const auto xyz = surface.position(stored.x(), stored.y());
          if (!xyz || star.fault(surface, to, *xyz).first >= 0) continue;
          mesh.uv[std::size_t(n)] = stored;
          mesh.xyz[std::size_t(n)] = *xyz;
          for (const int s : incident[std::size_t(n)]) changed[std::size_t(s)] = true;
          fixed = true;
          ++count.moves;
          break;
        }
      }
      this_pass += fixed ? 1 : 0;
    }
    if (this_pass == 0) break;
  }
  return count;
}

namespace {

using RefillKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using RefillCdt = CGAL::Constrained_Delaunay_triangulation_2<
    RefillKernel,
    CGAL::Triangulation_data_structure_2<CGAL::Triangulation_vertex_base_with_info_2<int, RefillKernel>,
                                         CGAL::Constrained_triangulation_face_base_2<RefillKernel>>,
    CGAL::No_constraint_intersection_tag>;

// Even-odd test of p against the closed polygon `loop`.
bool inside_loop(const std::vector<Vec2>& loop, const Vec2& p) {
  bool in = false;
  for (std::size_t i = 0, j = loop.size() - 1; i < loop.size(); j = i++) {
    const Vec2 &a = loop[i], &b = loop[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      in = !in;
    }
  }
  return in;
}

// The triangles of `cavity` (a disk of one region) replaced by the constrained Delaunay triangulation of
// their nodes in unwrapped (u, v), every boundary and segment edge kept; nullopt where the cavity is no
// disk, its boundary crosses itself in (u, v), or the result would not use the same nodes and edges.
std::optional<std::vector<std::array<int, 3>>> refill(const TriangleMesh& mesh,
                                                      const std::vector<int>& cavity,
                                                      const std::set<int>& in_cavity,
                                                      const std::vector<std::vector<int>>& incident,
                                                      const EdgeSet& on_segment, double ref_u) {
  std::map<EdgeKey, int> uses;  // directed edge -> count
  std::set<int> nodes;
  for (const int t : cavity) {
    const auto& tri = mesh.triangles[std::size_t(t)];
    for (std::size_t k = 0; k < 3; ++k) {
      ++uses[{tri[k], tri[(k + 1) % 3]}];
      nodes.insert(tri[k]);
    }
  }
  std::map<int, int> next;  // boundary: a directed edge whose reverse is not in the cavity
  std::vector<EdgeKey> kept;
  for (const auto& [e, n] : uses) {
    if (uses.contains({e.second, e.first})) {
      if (e.first < e.second && on_segment.contains(e)) kept.push_back(e);
      continue;
    }
    if (next.contains(e.first)) return std::nullopt;  // the boundary touches itself: no disk
    next[e.first] = e.second;
  }
  if (next.size() < 3) return std::nullopt;
  std::vector<int> loop_nodes;
  for (int n = next.begin()->first;;) {
    loop_nodes.push_back(n);
    n = next.at(n);
    if (n == loop_nodes.front()) break;
    if (loop_nodes.size() > next.size()) return std::nullopt;
  }
  if (loop_nodes.size() != next.size()) return std::nullopt;  // more than one boundary loop
  std::vector<Vec2> loop;
  loop.reserve(loop_nodes.size());
  for (const int n : loop_nodes) loop.push_back(mesh.uv_near(n, ref_u));
  RefillCdt cdt;
  std::map<int, RefillCdt::Vertex_handle> vh;
  try {
    for (const int n : nodes) {
      const Vec2 p = mesh.uv_near(n, ref_u);
      const std::size_t before = cdt.number_of_vertices();
      const auto v = cdt.insert(RefillCdt::Point(p.x(), p.y()));
      if (cdt.number_of_vertices() == before) return std::nullopt;  // two nodes at one (u, v)
      v->info() = n;
      vh[n] = v;
    }
    for (std::size_t i = 0; i < loop_nodes.size(); ++i) {
      cdt.insert_constraint(vh.at(loop_nodes[i]), vh.at(loop_nodes[(i + 1) % loop_nodes.size()]));
    }
    for (const auto& e : kept) cdt.insert_constraint(vh.at(e.first), vh.at(e.second));
  } catch (const RefillCdt::Intersection_of_constraints_exception&) {
    return std::nullopt;  // the boundary crosses itself in (u, v)
  }
  std::vector<std::array<int, 3>> out;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    const auto p0 = f->vertex(0)->point(), p1 = f->vertex(1)->point(), p2 = f->vertex(2)->point();
    const Vec2 c((p0.x() + p1.x() + p2.x()) / 3, (p0.y() + p1.y() + p2.y()) / 3);
    if (!inside_loop(loop, c)) continue;
    out.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  }
  if (out.size() != cavity.size()) return std::nullopt;
  // Every boundary edge again, in its direction, and every segment edge: the rest of the mesh is untouched.
  std::set<EdgeKey> made;
  for (const auto& tri : out) {
    for (std::size_t k = 0; k < 3; ++k) made.insert({tri[k], tri[(k + 1) % 3]});
  }
  for (const auto& [a, b] : next) {
    if (!made.contains({a, b})) return std::nullopt;
  }
  for (const auto& e : kept) {
    if (!made.contains(e) || !made.contains({e.second, e.first})) return std::nullopt;
  }
  // No new edge inside the cavity may already be an edge outside it: a diagonal between two loop nodes that
  // an outside triangle also joins (its ear turned over) would be used three times.
  for (const auto& [a, b] : made) {
    if (next.contains(a) && next.at(a) == b) continue;  // a boundary edge, outside on its other side
    for (const int t : incident[std::size_t(a)]) {
      if (in_cavity.contains(t)) continue;
      const auto& tri = mesh.triangles[std::size_t(t)];
      if (std::find(tri.begin(), tri.end(), b) != tri.end()) return std::nullopt;
    }
  }
  return out;
}

}  // namespace

std::size_t refill_folds(TriangleMesh& mesh, const Surface& surface, const std::vector<int>& regions) {
  mesh.validate("mesh edit");
  const auto in_regions = [&](int r) { return in_region_list(regions, r); };
  const auto fault_of = [&](const std::array<int, 3>& tri) {
    return mesh_triangle_fault(mesh, surface, tri);
  };
  const auto severity = [&](const std::vector<std::array<int, 3>>& tris) {
    std::pair<int, int> n{0, 0};
    for (const auto& tri : tris) {
      const Fault x = fault_of(tri);
      if (x == Fault::flat_3d)
        ++n.second;
      else if (x != Fault::none)
        ++n.first;
    }
    return n;
  };
  const EdgeSet on_segment = segment_edges(mesh);
  constexpr int kRings = 3;
  std::size_t refilled = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int region = mesh.triangle_region[t];
    if (!in_regions(region)) continue;
    const Fault f = fault_of(mesh.triangles[t]);
    if (f == Fault::none || f == Fault::flat_3d) continue;
    const auto incident = node_triangles(mesh);
    std::vector<int> cavity{int(t)};
    std::set<int> in_cavity{int(t)};
    for (int ring = 0; ring < kRings; ++ring) {
      const std::vector<int> grown = cavity;
      for (const int c : grown) {
        for (const int n : mesh.triangles[std::size_t(c)]) {
          for (const int s : incident[std::size_t(n)]) {
            if (mesh.triangle_region[std::size_t(s)] == region && in_cavity.insert(s).second)
              cavity.push_back(s);
          }
        }
      }
      std::vector<std::array<int, 3>> old;
      old.reserve(cavity.size());
      for (const int c : cavity) old.push_back(mesh.triangles[std::size_t(c)]);
      const auto made = refill(mesh, cavity, in_cavity, incident, on_segment,
                               mesh.uv[std::size_t(mesh.triangles[t][0])].x());
      if (!made || !(severity(*made) < severity(old))) continue;
      for (std::size_t i = 0; i < cavity.size(); ++i) mesh.triangles[std::size_t(cavity[i])] = (*made)[i];
      ++refilled;
      break;
    }
  }
  return refilled;
}

}  // namespace scanmesh::meshing

namespace scanmesh::meshing {

CollapseCount collapse_short_edges(TriangleMesh& mesh, const Surface& surface,
                                   const CollapseOptions& options) {
  mesh.validate("mesh edit");
  if (options.max_passes < 0) throw ArgumentError("collapse_short_edges: max_passes must not be negative");
  if (!(options.surface_tolerance_mm >= 0.0)) {
    throw ArgumentError("collapse_short_edges: surface_tolerance_mm must not be negative");
  }
  if (!(options.collapse_below > 0.0) || !(options.longest_after > options.collapse_below)) {
    throw ArgumentError(
        "collapse_short_edges: collapse_below must be > 0 and longest_after larger than collapse_below");
  }
  const EdgeSet on_segment = segment_edges(mesh);
  const auto size_of = [&](int a, int b) {
    return 0.5 * (mesh.node_size_mm[std::size_t(a)] + mesh.node_size_mm[std::size_t(b)]);
  };
  const auto length = [&](int a, int b) {
    return (mesh.xyz[std::size_t(a)] - mesh.xyz[std::size_t(b)]).norm();
  };
  const auto distance = [](const Vec3& x, const std::vector<std::array<Vec3, 3>>& star) {
    double d = std::numeric_limits<double>::infinity();
    for (const auto& q : star) d = std::min(d, distance_to_triangle(x, q[0], q[1], q[2]));
    return d;
  };
  CollapseCount count;
  std::vector<bool> dead(mesh.node_count(), false);
  for (int pass = 0; pass < options.max_passes; ++pass) {
    const auto incident = node_triangles(mesh);
    const auto neighbours = node_neighbours(mesh, incident);
    // Shortest (against its size) first, in a fixed order whatever the hash table's.
    std::vector<std::pair<double, EdgeKey>> short_edges;
    for (const auto& [key, use] : edge_uses(mesh)) {
      if (use.uses != 2 || on_segment.contains(key)) continue;
      const int r = mesh.triangle_region[std::size_t(use.tri[0])];
      if (r != mesh.triangle_region[std::size_t(use.tri[1])] || !in_region_list(options.regions, r)) continue;
      const double ratio = length(key.first, key.second) / size_of(key.first, key.second);
      if (ratio < options.collapse_below) short_edges.emplace_back(ratio, key);
    }
    std::sort(short_edges.begin(), short_edges.end());
    // A collapse changes only the star of the removed node; an edge touching it waits for the next pass.
    std::vector<bool> touched(mesh.node_count(), false);
    std::vector<bool> gone(mesh.triangles.size(), false);
    std::size_t this_pass = 0;
    std::vector<std::array<Vec3, 3>> new_star;
    std::vector<int> common;
    for (const auto& [ratio, key] : short_edges) {
      for (const auto& [from, to] : {std::pair{key.first, key.second}, std::pair{key.second, key.first}}) {
        if (touched[std::size_t(from)] || touched[std::size_t(to)]) break;
        if (mesh.node_origin[std::size_t(from)].kind != NodeOrigin::Kind::interior) continue;
        // The link condition: otherwise the collapse would leave a doubled edge or a flat fin.
        const auto& nf = neighbours[std::size_t(from)];
        const auto& nt = neighbours[std::size_t(to)];
        common.clear();
        std::set_intersection(nf.begin(), nf.end(), nt.begin(), nt.end(), std::back_inserter(common));
        if (common.size() != 2) break;
        const double ref = mesh.uv[std::size_t(to)].x();
        double old_min = 1.0, new_min = 1.0;
        bool fine = true;
        new_star.clear();
        for (const int t : incident[std::size_t(from)]) {
          const auto& tri = mesh.triangles[std::size_t(t)];
          old_min = std::min(old_min, gamma_3d(mesh.xyz[std::size_t(tri[0])], mesh.xyz[std::size_t(tri[1])],
                                               mesh.xyz[std::size_t(tri[2])]));
          if (std::find(tri.begin(), tri.end(), to) != tri.end()) continue;  // removed by the collapse
          std::array<int, 3> moved = tri;
          for (int& n : moved) {
            if (n == from) n = to;
          }
          const std::array<Vec3, 3> p{mesh.xyz[std::size_t(moved[0])], mesh.xyz[std::size_t(moved[1])],
                                      mesh.xyz[std::size_t(moved[2])]};
          for (const int n : moved) {
            if (n != to && length(n, to) > options.longest_after * size_of(n, to)) fine = false;
          }
          fine = fine && triangle_fault(surface,
                                        {mesh.uv_near(moved[0], ref), mesh.uv_near(moved[1], ref),
                                         mesh.uv_near(moved[2], ref)},
                                        p) == Fault::none;
          if (!fine) break;
          new_min = std::min(new_min, gamma_3d(p[0], p[1], p[2]));
          new_star.push_back(p);
        }
        if (!fine || new_min < old_min ||
            !(distance(mesh.xyz[std::size_t(from)], new_star) <= options.surface_tolerance_mm)) {
          continue;
        }
        for (const int t : incident[std::size_t(from)]) {
          auto& tri = mesh.triangles[std::size_t(t)];
          if (std::find(tri.begin(), tri.end(), to) != tri.end()) {
            gone[std::size_t(t)] = true;
            continue;
          }
          for (int& n : tri) {
            if (n == from) n = to;
          }
        }
        dead[std::size_t(from)] = true;
        touched[std::size_t(from)] = touched[std::size_t(to)] = true;
        for (const int n : nf) touched[std::size_t(n)] = true;
        ++this_pass;
        break;
      }
    }
    std::size_t kept = 0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (gone[t]) continue;
      mesh.triangles[kept] = mesh.triangles[t];
      mesh.triangle_region[kept] = mesh.triangle_region[t];
      ++kept;
    }
    mesh.triangles.resize(kept);
    mesh.triangle_region.resize(kept);
    count.collapses += this_pass;
    if (this_pass == 0) break;
  }
  // The removed nodes leave the mesh; the others keep their order.
  count.renumbered.assign(mesh.node_count(), -1);
  std::size_t kept = 0;
  for (std::size_t n = 0; n < mesh.node_count(); ++n) {
    if (dead[n]) continue;
    count.renumbered[n] = int(kept);
    mesh.uv[kept] = mesh.uv[n];
    mesh.xyz[kept] = mesh.xyz[n];
    mesh.node_size_mm[kept] = mesh.node_size_mm[n];
    mesh.node_origin[kept] = mesh.node_origin[n];
    ++kept;
  }
  mesh.uv.resize(kept);
  mesh.xyz.resize(kept);
  mesh.node_size_mm.resize(kept);
  mesh.node_origin.resize(kept);
  for (auto& tri : mesh.triangles) {
    for (int& n : tri) n = count.renumbered[std::size_t(n)];
  }
  for (auto& chain : mesh.segment_nodes) {
    for (int& n : chain) n = count.renumbered[std::size_t(n)];
  }
  if (options.rebuild_edges) mesh.rebuild_edges();
  return count;
}

}  // namespace scanmesh::meshing

#include "mesher_state.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "scanmesh/meshing/mesh_edit.hpp"

// The boundary nodes every region shares, the clean-up of a closed front and the one conforming mesh
// (docs/meshing.md, "One conforming mesh").
namespace scanmesh::meshing {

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

// The clean-up of a closed front: folded triangles repaired (always), then, as the options ask, edge flips,
// smoothing of the new nodes, flips again -- inside
// the region only (segment edges never flip, boundary nodes never move), so it changes nothing any other
// region sees and stays deterministic.
void RegionMesher::State::improve(RegionPart& part, int region, const std::vector<int>& local_of) {
  if (!options.flip_edges && !options.collapse_short_edges && options.smoothing_iterations == 0) {
    // Without the clean-up only a fold inverted in (u, v) is repaired; finding none is a cheap test in
    // (u, v) alone, where the repair's own search evaluates the surface at every triangle (a quarter of
    // 2d mode's triangles per second).
    const double period = map->n_angle;
    const bool folded = std::any_of(part.triangles.begin(), part.triangles.end(), [&](const auto& t) {
      const Vec2& a = part.nodes[std::size_t(t[0])].uv;
      const Vec2 ab = unwrapped_near(part.nodes[std::size_t(t[1])].uv, a, period) - a;
      const Vec2 ac = unwrapped_near(part.nodes[std::size_t(t[2])].uv, a, period) - a;
      return !(ab.x() * ac.y() - ab.y() * ac.x() > 0);
    });
    if (!folded) return;
  }
  TriangleMesh m = part_mesh(part, region, &local_of);
  FlipOptions flips;
  // Half the region's bound: a flip is tested at three points of its new edge, while refinement measures
  // the bound over the whole triangle (over seeds 0-7 of the head, the whole bound kept gamma mean a little
  // higher, 0.932 against 0.928, but took the throat from within twice its bound to 3.5 times it).
  flips.surface_tolerance_mm = 0.5 * map->regions[std::size_t(region)].max_error_mm;
  flips.rebuild_edges = false;
  SmoothOptions smooth;
  smooth.iterations = options.smoothing_iterations;
  smooth.regions = {region};
  RegionMeshReport& rep = part.report;
  // First the triangles that fold: the arc chart's front can leave some inverted in (u, v), the surface
  // modes' fallbacks some facing into the surface. What a flip or a move does not repair, a refill of its
  // neighbourhood in (u, v) does where it can (it counts as one flip). This runs without the clean-up too
  // (--no-cleanup): a folded triangle is a broken mesh, not an unpolished one.
  const UntangleCount untangled = untangle(m, *surface, {region});
  rep.flips += untangled.flips + refill_folds(m, *surface, {region});
  rep.smoothing_moves += untangled.moves;
  // Then flips, and two rounds of smoothing each followed by flips: a smoothed node often makes a flip
  // worth it that was not, and the flip frees the next round's moves (over eight seeds of the head, two
  // rounds raised gamma mean by about 0.003 and a third added nothing).
  constexpr int kRounds = 2;
  // Short edges first: the front leaves them where it closes and where two grades of the size field
  // meet, and each is a pair of triangles that no flip or move makes well shaped. Removing their nodes
  // raised gamma in every region of the head (table in docs/meshing.md, Clean-up).
  std::vector<int> origin(m.node_count());  // per node of m: its node in the part
  for (std::size_t i = 0; i < origin.size(); ++i) origin[i] = int(i);
  if (options.collapse_short_edges) {
    CollapseOptions collapse;
    collapse.surface_tolerance_mm = flips.surface_tolerance_mm;
    collapse.regions = {region};
    collapse.rebuild_edges = false;
    const CollapseCount c = collapse_short_edges(m, *surface, collapse);
    rep.collapses += c.collapses;
    std::vector<int> kept(m.node_count(), -1);
    for (std::size_t i = 0; i < c.renumbered.size(); ++i) {
      if (c.renumbered[i] >= 0) kept[std::size_t(c.renumbered[i])] = origin[i];
    }
    origin = std::move(kept);
  }
  if (options.flip_edges) rep.flips += flip_edges(m, *surface, flips);
  for (int round = 0; round < kRounds && options.smoothing_iterations > 0; ++round) {
    rep.smoothing_moves += smooth_mesh(m, *map, *surface, smooth);
    if (options.flip_edges) rep.flips += flip_edges(m, *surface, flips);
  }
  std::vector<LocalNode> nodes(m.node_count());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    nodes[i] = part.nodes[std::size_t(origin[i])];
    nodes[i].uv = m.uv[i];
    nodes[i].xyz = m.xyz[i];
  }
  part.nodes = std::move(nodes);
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

}  // namespace scanmesh::meshing

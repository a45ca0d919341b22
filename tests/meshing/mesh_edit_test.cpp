#include "scanmesh/meshing/mesh_edit.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <queue>
#include <random>
#include <set>

#include "meshing/mesh_checks.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {
namespace {

// Tiny meshes built in code: a band of lattice nodes all around an analytic cylinder (or sphere), rows
// v = 0 .. rows-1, one node per column, each lattice quad split by one diagonal, with animation lines running
// from the bottom row to the top row along lattice edges. The bottom and top rows are border segments split
// at the lines' ends, so every node off a line or border is interior.

enum class Diagonals { rising, longer };

struct BandSpec {
  int n_angle = 64;
  int rows = 9;
  double radius_mm = 50.0;
  bool sphere = false;
  bool stagger = false;   ///< odd rows shifted by half a column (with rows sqrt(3)/2 apart: equilateral)
  double u_offset = 0.0;  ///< column i sits at u = i + u_offset
  Diagonals diagonals = Diagonals::rising;
  /// Per line: its column in every row, bottom to top; each step is -1, 0 or +1 (a lattice edge).
  std::vector<std::vector<int>> lines;
  double jitter = 0.0;  ///< interior nodes moved by up to this in u and in v (index units), fixed seed
};

struct Band {
  AnalyticSurface surface;
  TriangleMesh mesh;
  RegionMap map;
};

double chord_mm(const BandSpec& s) { return 2.0 * s.radius_mm * std::sin(std::numbers::pi / s.n_angle); }

Band make_band(const BandSpec& spec) {
  const int N = spec.n_angle, rows = spec.rows;
  GridMetadata meta;
  meta.height_step_mm = chord_mm(spec) * (spec.stagger ? std::sqrt(3.0) / 2.0 : 1.0);
  Band band{spec.sphere ? AnalyticSurface::sphere(spec.radius_mm, N, rows, meta)
                        : AnalyticSurface::cylinder(spec.radius_mm, N, rows, meta),
            {},
            {}};
  TriangleMesh& m = band.mesh;
  RegionMap& map = band.map;
  m.n_angle = map.n_angle = N;
  m.n_height = map.n_height = rows;

  const auto id = [&](int i, int j) { return j * N + ((i % N) + N) % N; };
  const auto u_of = [&](int i, int j) {
    return i + spec.u_offset + (spec.stagger && j % 2 == 1 ? 0.5 : 0.0);
  };
  const auto unwrapped = [&](int i, int j) { return Vec2(u_of(i, j), double(j)); };
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < N; ++i) {
      Vec2 uv = unwrapped(i, j);
      uv.x() = std::fmod(uv.x(), double(N));
      m.uv.push_back(uv);
      m.xyz.push_back(*band.surface.position(uv.x(), uv.y()));
      m.node_size_mm.push_back(chord_mm(spec));
      m.node_origin.push_back({NodeOrigin::Kind::interior, -1});
    }
  }

  // Quads: rising diagonal (i, j)-(i+1, j+1), or falling (i+1, j)-(i, j+1); a line's step forces its own.
  std::map<std::pair<int, int>, bool> forced_rising;
  for (const auto& cols : spec.lines) {
    for (int j = 0; j + 1 < rows; ++j) {
      const int c = cols[std::size_t(j)], step = cols[std::size_t(j) + 1] - c;
      if (step == 1) forced_rising[{((c % N) + N) % N, j}] = true;
      if (step == -1) forced_rising[{((c - 1) % N + N) % N, j}] = false;
    }
  }
  for (int j = 0; j + 1 < rows; ++j) {
    for (int i = 0; i < N; ++i) {
      bool rising = true;
      if (auto f = forced_rising.find({i, j}); f != forced_rising.end()) {
        rising = f->second;
      } else if (spec.diagonals == Diagonals::longer) {
        const double du_rising = std::abs(u_of(i + 1, j + 1) - u_of(i, j));
        const double du_falling = std::abs(u_of(i, j + 1) - u_of(i + 1, j));
        rising = du_rising > du_falling;
      }
      const int l0 = id(i, j), l1 = id(i + 1, j), u1 = id(i + 1, j + 1), u0 = id(i, j + 1);
      if (rising) {
        m.triangles.push_back({l0, l1, u1});
        m.triangles.push_back({l0, u1, u0});
      } else {
        m.triangles.push_back({l0, l1, u0});
        m.triangles.push_back({l1, u1, u0});
      }
    }
  }

  // Segments: the lines, then the bottom and the top row split at the lines' ends.
  const auto add_segment = [&](SegmentKind kind, int line, int start, int end, std::vector<int> nodes,
                               std::vector<Vec2> points) {
    Segment s;
    s.kind = kind;
    if (line >= 0) s.lines = {line};
    s.start = start;
    s.end = end;
    s.points = std::move(points);
    map.segments.push_back(std::move(s));
    m.segment_nodes.push_back(std::move(nodes));
    m.segment_line.push_back(line);
  };
  std::vector<std::pair<int, int>> bottoms, tops;  // (column mod N, endpoint id)
  for (std::size_t k = 0; k < spec.lines.size(); ++k) {
    const auto& cols = spec.lines[k];
    std::vector<int> nodes;
    std::vector<Vec2> points;
    for (int j = 0; j < rows; ++j) {
      nodes.push_back(id(cols[std::size_t(j)], j));
      points.push_back(unwrapped(cols[std::size_t(j)], j));
    }
    const int e0 = int(map.endpoints.size());
    map.endpoints.push_back({m.uv[std::size_t(nodes.front())], {int(k)}});
    map.endpoints.push_back({m.uv[std::size_t(nodes.back())], {int(k)}});
    bottoms.push_back({((cols.front() % N) + N) % N, e0});
    tops.push_back({((cols.back() % N) + N) % N, e0 + 1});
    add_segment(SegmentKind::line, int(k), e0, e0 + 1, std::move(nodes), std::move(points));
  }
  for (auto* ends : {&bottoms, &tops}) {
    const int j = ends == &bottoms ? 0 : rows - 1;
    std::sort(ends->begin(), ends->end());
    for (std::size_t k = 0; k < ends->size(); ++k) {
      const auto [c0, e0] = (*ends)[k];
      const auto [c1_raw, e1] = (*ends)[(k + 1) % ends->size()];
      const int c1 = k + 1 < ends->size() ? c1_raw : c1_raw + N;
      std::vector<int> nodes;
      std::vector<Vec2> points;
      for (int i = c0; i <= c1; ++i) {
        nodes.push_back(id(i, j));
        points.push_back(unwrapped(i, j));
      }
      map.endpoints[std::size_t(e0)].segments.push_back(int(map.segments.size()));
      map.endpoints[std::size_t(e1)].segments.push_back(int(map.segments.size()));
      add_segment(SegmentKind::border, -1, e0, e1, std::move(nodes), std::move(points));
    }
  }

  // Regions: triangles connected across edges on no segment.
  std::set<std::pair<int, int>> on_segment;
  for (const auto& chain : m.segment_nodes) {
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) on_segment.insert(std::minmax(chain[i], chain[i + 1]));
  }
  std::map<std::pair<int, int>, std::vector<int>> edge_tris;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    for (std::size_t k = 0; k < 3; ++k) {
      edge_tris[std::minmax(m.triangles[t][k], m.triangles[t][(k + 1) % 3])].push_back(int(t));
    }
  }
  m.triangle_region.assign(m.triangles.size(), -1);
  int regions = 0;
  for (std::size_t seed = 0; seed < m.triangles.size(); ++seed) {
    if (m.triangle_region[seed] >= 0) continue;
    std::queue<int> todo;
    todo.push(int(seed));
    m.triangle_region[seed] = regions;
    while (!todo.empty()) {
      const auto& tri = m.triangles[std::size_t(todo.front())];
      todo.pop();
      for (std::size_t k = 0; k < 3; ++k) {
        const std::pair<int, int> e = std::minmax(tri[k], tri[(k + 1) % 3]);
        if (on_segment.contains(e)) continue;
        for (int t : edge_tris[e]) {
          if (m.triangle_region[std::size_t(t)] < 0) {
            m.triangle_region[std::size_t(t)] = regions;
            todo.push(t);
          }
        }
      }
    }
    Region r;
    r.id = regions;
    r.name = fmt::format("region-{}", regions);
    map.regions.push_back(std::move(r));
    ++regions;
  }
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    for (int n : m.triangles[t]) m.node_origin[std::size_t(n)].id = m.triangle_region[t];
  }
  for (std::size_t s = 0; s < m.segment_nodes.size(); ++s) {
    for (int n : m.segment_nodes[s]) m.node_origin[std::size_t(n)] = {NodeOrigin::Kind::segment, int(s)};
  }
  for (std::size_t s = 0; s < m.segment_nodes.size(); ++s) {
    const Segment& seg = map.segments[s];
    m.node_origin[std::size_t(m.segment_nodes[s].front())] = {NodeOrigin::Kind::endpoint, seg.start};
    m.node_origin[std::size_t(m.segment_nodes[s].back())] = {NodeOrigin::Kind::endpoint, seg.end};
  }

  if (spec.jitter > 0.0) {
    std::mt19937 rng(20261214);
    std::uniform_real_distribution<double> d(-spec.jitter, spec.jitter);
    for (std::size_t n = 0; n < m.node_count(); ++n) {
      if (m.node_origin[n].kind != NodeOrigin::Kind::interior) continue;
      Vec2& uv = m.uv[n];
      uv += Vec2(d(rng), d(rng));
      uv.x() = std::fmod(uv.x() + N, double(N));
      m.xyz[n] = *band.surface.position(uv.x(), uv.y());
    }
  }
  m.rebuild_edges();
  return band;
}

int node_at(const BandSpec& s, int i, int j) {
  return j * s.n_angle + ((i % s.n_angle) + s.n_angle) % s.n_angle;
}

double gamma_of(const TriangleMesh& m, const std::array<int, 3>& t) {
  const Vec3 &p = m.xyz[std::size_t(t[0])], &q = m.xyz[std::size_t(t[1])], &r = m.xyz[std::size_t(t[2])];
  const double a = (q - r).norm(), b = (r - p).norm(), c = (p - q).norm();
  return (b + c - a) * (c + a - b) * (a + b - c) / (a * b * c);
}

double min_gamma(const TriangleMesh& m, const std::set<int>& skip = {}) {
  double g = 1.0;
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    if (!skip.contains(int(t))) g = std::min(g, gamma_of(m, m.triangles[t]));
  }
  return g;
}

double mean_gamma(const TriangleMesh& m) {
  double sum = 0.0;
  for (const auto& t : m.triangles) sum += gamma_of(m, t);
  return sum / double(m.triangle_count());
}

// Triangles not counter-clockwise in (u, v) (unwrapped) or turned against the surface normal in 3D.
int inverted_triangles(const TriangleMesh& m, const Surface& s) {
  int bad = 0;
  for (const auto& t : m.triangles) {
    const double ref = m.uv[std::size_t(t[0])].x();
    const Vec2 a = m.uv_near(t[0], ref), b = m.uv_near(t[1], ref), c = m.uv_near(t[2], ref);
    const Vec2 e1 = b - a, e2 = c - a;
    const Vec3 n = (m.xyz[std::size_t(t[1])] - m.xyz[std::size_t(t[0])])
                       .cross(m.xyz[std::size_t(t[2])] - m.xyz[std::size_t(t[0])]);
    const Vec2 centre = (a + b + c) / 3.0;
    if (!(e1.x() * e2.y() - e1.y() * e2.x() > 0.0) ||
        !(n.dot(s.evaluate(centre.x(), centre.y())->normal) > 0.0)) {
      ++bad;
    }
  }
  return bad;
}

double max_radial_offset(const TriangleMesh& m, const Surface& s) {
  double worst = 0.0;
  for (const Vec3& p : m.xyz) worst = std::max(worst, std::abs(*s.radial_offset(p)));
  return worst;
}

double distance_to_polyline(const std::vector<Vec2>& pts, const Vec2& q, int period) {
  double best = HUGE_VAL;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const Vec2 a = pts[i], ab = pts[i + 1] - pts[i];
    const double mid = a.x() + 0.5 * ab.x();
    const Vec2 qs(q.x() + std::round((mid - q.x()) / period) * period, q.y());
    const double s = std::clamp((qs - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (qs - (a + s * ab)).norm());
  }
  return best;
}

const MeshEdge* find_edge(const TriangleMesh& m, int a, int b) {
  const auto [lo, hi] = std::minmax(a, b);
  const auto it = std::lower_bound(m.edges.begin(), m.edges.end(), std::pair{lo, hi},
                                   [](const MeshEdge& e, const std::pair<int, int>& k) {
                                     return std::pair{e.a, e.b} < k;
                                   });
  return it != m.edges.end() && it->a == lo && it->b == hi ? &*it : nullptr;
}

// Every edge between two triangles is used once in each direction, and no directed edge twice.
bool orientation_consistent(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : m.triangles) {
    for (std::size_t k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  }
  for (const auto& [e, count] : directed) {
    if (count != 1) return false;
  }
  std::map<std::pair<int, int>, int> undirected;
  for (const auto& [e, count] : directed) ++undirected[std::minmax(e.first, e.second)];
  for (const auto& [e, uses] : undirected) {
    if (uses == 2 && !(directed.contains(e) && directed.contains({e.second, e.first}))) return false;
  }
  return true;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// ---------------------------------------------------------------------------------------------------------
// move_node

TEST(MeshEdit, InteriorNodeMovesOntoTheSurfaceAtTheTarget) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const int n = node_at(spec, 30, 4);
  ASSERT_EQ(b.mesh.node_origin[std::size_t(n)].kind, NodeOrigin::Kind::interior);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(30.3, 3.8));
  ASSERT_TRUE(r.moved) << r.reason;
  EXPECT_TRUE(r.reason.empty());
  EXPECT_EQ(r.uv, Vec2(30.3, 3.8));
  EXPECT_EQ(b.mesh.uv[std::size_t(n)], Vec2(30.3, 3.8));
  EXPECT_EQ(b.mesh.xyz[std::size_t(n)], r.xyz);
  EXPECT_LT(std::abs(*b.surface.radial_offset(r.xyz)), 1e-9);
  EXPECT_LT((b.surface.parameter_of(r.xyz) - Vec2(30.3, 3.8)).norm(), 1e-9);
}

TEST(MeshEdit, InteriorNodeOnASphereStaysOnTheSphere) {
  BandSpec spec;
  spec.sphere = true;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const int n = node_at(spec, 30, 6);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(29.6, 6.35));
  ASSERT_TRUE(r.moved) << r.reason;
  EXPECT_EQ(r.uv, Vec2(29.6, 6.35));
  EXPECT_LT(std::abs(*b.surface.radial_offset(r.xyz)), 1e-9);
  EXPECT_NEAR((r.xyz - Vec3(0, 0, 4 * chord_mm(spec))).norm(), 50.0, 1e-9);  // centred on the middle row
}

TEST(MeshEdit, SegmentNodeMovedOffItsLineLandsOnTheLine) {
  // A line climbing one column per row: every point of it has u - v = 20.
  BandSpec spec;
  spec.lines = {{20, 21, 22, 23, 24, 25, 26, 27, 28}};
  Band b = make_band(spec);
  const int n = node_at(spec, 24, 4);
  ASSERT_EQ(b.mesh.node_origin[std::size_t(n)].kind, NodeOrigin::Kind::segment);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(24.5, 3.9));
  ASSERT_TRUE(r.moved) << r.reason;
  EXPECT_LT((r.uv - Vec2(24.2, 4.2)).norm(), 1e-12);
  EXPECT_LT(distance_to_polyline(b.map.segments[0].points, r.uv, spec.n_angle), 1e-9);
  EXPECT_LT(std::abs(*b.surface.radial_offset(r.xyz)), 1e-9);
  // The line is still an edge chain through the node.
  ASSERT_NE(find_edge(b.mesh, n, node_at(spec, 25, 5)), nullptr);
  EXPECT_EQ(find_edge(b.mesh, n, node_at(spec, 25, 5))->segment, 0);
}

TEST(MeshEdit, SegmentNodeMayNotPassItsChainNeighbours) {
  BandSpec spec;
  spec.lines = {{20, 21, 22, 23, 24, 25, 26, 27, 28}};
  Band b = make_band(spec);
  const TriangleMesh before = b.mesh;
  const int n = node_at(spec, 24, 4), next = node_at(spec, 25, 5), prev = node_at(spec, 23, 3);
  const MoveResult past_next = move_node(b.mesh, b.map, b.surface, n, Vec2(25.3, 5.3));
  EXPECT_FALSE(past_next.moved);
  EXPECT_TRUE(contains(past_next.reason, fmt::format("node {}", n))) << past_next.reason;
  EXPECT_TRUE(contains(past_next.reason, fmt::format("next chain node {}", next))) << past_next.reason;
  const MoveResult past_prev = move_node(b.mesh, b.map, b.surface, n, Vec2(22.8, 2.8));
  EXPECT_FALSE(past_prev.moved);
  EXPECT_TRUE(contains(past_prev.reason, fmt::format("previous chain node {}", prev))) << past_prev.reason;
  EXPECT_EQ(past_prev.uv, before.uv[std::size_t(n)]);
  EXPECT_EQ(b.mesh.uv, before.uv);
  EXPECT_EQ(b.mesh.xyz, before.xyz);
}

TEST(MeshEdit, EndpointIsRefused) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const TriangleMesh before = b.mesh;
  const int n = node_at(spec, 10, 0);
  ASSERT_EQ(b.mesh.node_origin[std::size_t(n)].kind, NodeOrigin::Kind::endpoint);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(10.2, 0.0));
  EXPECT_FALSE(r.moved);
  EXPECT_TRUE(contains(r.reason, fmt::format("node {} is an endpoint", n))) << r.reason;
  EXPECT_EQ(b.mesh.uv, before.uv);
  EXPECT_EQ(b.mesh.xyz, before.xyz);
}

TEST(MeshEdit, MoveThatInvertsATriangleIsRefusedWithTheMeshBitIdentical) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const TriangleMesh before = b.mesh;
  const int n = node_at(spec, 40, 4);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(41.5, 4.0));  // past its right neighbour
  EXPECT_FALSE(r.moved);
  EXPECT_TRUE(contains(r.reason, fmt::format("node {} cannot move", n))) << r.reason;
  EXPECT_TRUE(contains(r.reason, "would invert")) << r.reason;
  EXPECT_EQ(r.uv, before.uv[std::size_t(n)]);
  EXPECT_EQ(r.xyz, before.xyz[std::size_t(n)]);
  EXPECT_EQ(b.mesh.uv, before.uv);
  EXPECT_EQ(b.mesh.xyz, before.xyz);
  EXPECT_EQ(b.mesh.triangles, before.triangles);
}

TEST(MeshEdit, MoveBeyondTheSurfaceIsRefused) {
  // The bottom border node slides along v = 0; a target below the grid projects onto the border, but an
  // interior node sent below the grid has no surface there.
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const TriangleMesh before = b.mesh;
  const int n = node_at(spec, 30, 1);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(30.0, -0.5));
  EXPECT_FALSE(r.moved);
  EXPECT_TRUE(contains(r.reason, "surface is undefined")) << r.reason;
  EXPECT_EQ(b.mesh.uv, before.uv);
}

TEST(MeshEdit, MoveAcrossTheSeam) {
  BandSpec spec;
  spec.u_offset = 0.5;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const int last = node_at(spec, spec.n_angle - 1, 4);
  ASSERT_EQ(b.mesh.uv[std::size_t(last)].x(), spec.n_angle - 0.5);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, last, Vec2(0.1, 4.2));
  ASSERT_TRUE(r.moved) << r.reason;
  EXPECT_EQ(r.uv, Vec2(0.1, 4.2));
  EXPECT_LT(std::abs(*b.surface.radial_offset(r.xyz)), 1e-9);
  // And back the other way, from u = 0.5 to just below n_angle.
  const int first = node_at(spec, 0, 6);
  const MoveResult back = move_node(b.mesh, b.map, b.surface, first, Vec2(-0.2, 5.9));
  ASSERT_TRUE(back.moved) << back.reason;
  EXPECT_NEAR(back.uv.x(), spec.n_angle - 0.2, 1e-12);
  EXPECT_EQ(back.uv.y(), 5.9);
  EXPECT_LT(std::abs(*b.surface.radial_offset(back.xyz)), 1e-9);
  EXPECT_EQ(inverted_triangles(b.mesh, b.surface), 0);
}

TEST(MeshEdit, BorderNodeSlidesAlongItsBorderAcrossTheSeam) {
  // The bottom border runs from the line's foot at u = 10.5 once around to u = 74.5 (unwrapped).
  BandSpec spec;
  spec.u_offset = 0.5;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const int n = node_at(spec, spec.n_angle - 1, 0);
  ASSERT_EQ(b.mesh.node_origin[std::size_t(n)].kind, NodeOrigin::Kind::segment);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, n, Vec2(0.2, -0.4));
  ASSERT_TRUE(r.moved) << r.reason;
  EXPECT_NEAR(r.uv.x(), 0.2, 1e-12);
  EXPECT_EQ(r.uv.y(), 0.0);
  const int border = b.mesh.node_origin[std::size_t(n)].id;
  EXPECT_LT(distance_to_polyline(b.map.segments[std::size_t(border)].points, r.uv, spec.n_angle), 1e-9);
  // Its next chain node sits at u = 0.5: going past it is refused.
  const MoveResult past = move_node(b.mesh, b.map, b.surface, n, Vec2(0.7, 0.0));
  EXPECT_FALSE(past.moved);
  EXPECT_TRUE(contains(past.reason, fmt::format("next chain node {}", node_at(spec, 0, 0)))) << past.reason;
}

TEST(MeshEdit, NodeOutsideTheMeshThrowsAndANonFiniteTargetIsRefused) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  EXPECT_THROW(move_node(b.mesh, b.map, b.surface, -1, Vec2(1, 1)), ArgumentError);
  EXPECT_THROW(move_node(b.mesh, b.map, b.surface, int(b.mesh.node_count()), Vec2(1, 1)), ArgumentError);
  const MoveResult r = move_node(b.mesh, b.map, b.surface, node_at(spec, 30, 4), Vec2(NAN, 4.0));
  EXPECT_FALSE(r.moved);
  EXPECT_TRUE(contains(r.reason, "non-finite")) << r.reason;
}

// ---------------------------------------------------------------------------------------------------------
// smooth_mesh

void expect_smoothing_improves(const BandSpec& spec) {
  Band b = make_band(spec);
  ASSERT_EQ(inverted_triangles(b.mesh, b.surface), 0);
  const TriangleMesh before = b.mesh;
  const double min0 = min_gamma(b.mesh), mean0 = mean_gamma(b.mesh);
  const std::size_t moves = smooth_mesh(b.mesh, b.map, b.surface);
  EXPECT_GT(moves, 0u);
  EXPECT_GT(min_gamma(b.mesh), min0);
  EXPECT_GT(mean_gamma(b.mesh), mean0);
  EXPECT_EQ(inverted_triangles(b.mesh, b.surface), 0);
  EXPECT_LT(max_radial_offset(b.mesh, b.surface), 1e-9);
  EXPECT_EQ(b.mesh.triangles, before.triangles);
  for (std::size_t n = 0; n < b.mesh.node_count(); ++n) {
    if (b.mesh.node_origin[n].kind != NodeOrigin::Kind::interior) {
      EXPECT_EQ(b.mesh.uv[n], before.uv[n]) << n;
      EXPECT_EQ(b.mesh.xyz[n], before.xyz[n]) << n;
    }
  }
}

TEST(MeshEdit, SmoothingAJitteredLatticeOnACylinderRaisesQuality) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 20)};
  spec.jitter = 0.2;
  expect_smoothing_improves(spec);
}

TEST(MeshEdit, SmoothingAJitteredLatticeOnASphereRaisesQuality) {
  BandSpec spec;
  spec.sphere = true;
  spec.lines = {{20, 21, 22, 23, 24, 25, 26, 27, 28}};
  spec.jitter = 0.2;
  expect_smoothing_improves(spec);
}

TEST(MeshEdit, SmoothingOnlyTheChosenRegion) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10), std::vector<int>(9, 40)};
  spec.jitter = 0.2;
  Band b = make_band(spec);
  ASSERT_EQ(b.map.regions.size(), 2u);
  const TriangleMesh before = b.mesh;
  const int region = b.mesh.node_origin[std::size_t(node_at(spec, 25, 4))].id;
  SmoothOptions only;
  only.regions = {region};
  EXPECT_GT(smooth_mesh(b.mesh, b.map, b.surface, only), 0u);
  std::size_t moved = 0;
  for (std::size_t n = 0; n < b.mesh.node_count(); ++n) {
    const NodeOrigin& o = b.mesh.node_origin[n];
    if (o.kind == NodeOrigin::Kind::interior && o.id == region) {
      moved += b.mesh.uv[n] != before.uv[n];
    } else {
      EXPECT_EQ(b.mesh.uv[n], before.uv[n]) << n;
    }
  }
  EXPECT_GT(moved, 0u);
  SmoothOptions none;
  none.iterations = 0;
  EXPECT_EQ(smooth_mesh(b.mesh, b.map, b.surface, none), 0u);
}

// ---------------------------------------------------------------------------------------------------------
// flip_edges

void expect_chains_are_edges(const TriangleMesh& m) {
  for (std::size_t s = 0; s < m.segment_nodes.size(); ++s) {
    const auto& chain = m.segment_nodes[s];
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      const MeshEdge* e = find_edge(m, chain[i], chain[i + 1]);
      ASSERT_NE(e, nullptr) << "segment " << s << " at " << i;
      EXPECT_EQ(e->segment, int(s));
    }
  }
}

TEST(MeshEdit, FlipsTurnBadDiagonalsIntoGoodOnes) {
  // Staggered rows split along the long diagonals: 30-30-120 triangles (gamma 0.46) that flips make nearly
  // equilateral. The line runs up one column, along lattice edges that are already good.
  BandSpec spec;
  spec.stagger = true;
  spec.diagonals = Diagonals::longer;
  spec.lines = {std::vector<int>(9, 20)};
  Band b = make_band(spec);
  const TriangleMesh before = b.mesh;
  const double min0 = min_gamma(b.mesh);
  EXPECT_LT(min0, 0.5);
  const std::size_t flips = flip_edges(b.mesh, b.surface);
  EXPECT_EQ(flips, std::size_t(spec.n_angle * (spec.rows - 1)));  // every quad's diagonal
  EXPECT_GT(min_gamma(b.mesh), 0.99);
  EXPECT_EQ(b.mesh.triangle_count(), before.triangle_count());
  EXPECT_EQ(b.mesh.triangle_region, before.triangle_region);
  EXPECT_EQ(b.mesh.uv, before.uv);
  EXPECT_EQ(b.mesh.xyz, before.xyz);
  EXPECT_TRUE(orientation_consistent(b.mesh));
  EXPECT_EQ(inverted_triangles(b.mesh, b.surface), 0);
  expect_chains_are_edges(b.mesh);
  EXPECT_EQ(b.mesh.edges.size(), before.edges.size());
  EXPECT_EQ(flip_edges(b.mesh, b.surface), 0u);  // converged
}

// An interior node put past its right neighbour (as a front's forced triangle can leave one) folds its
// star in (u, v); the repair moves it back among its neighbours, and changes nothing else.
TEST(MeshEdit, UntangleRepairsAFoldedStarAndLeavesTheRest) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 10)};
  Band b = make_band(spec);
  const int n = node_at(spec, 40, 4);
  const int right = node_at(spec, 41, 4);
  b.mesh.uv[std::size_t(n)] = Vec2(41.4, 4.0);
  b.mesh.xyz[std::size_t(n)] = *b.surface.position(41.4, 4.0);
  ASSERT_GT(inverted_triangles(b.mesh, b.surface), 0);
  const TriangleMesh folded = b.mesh;
  const UntangleCount count = untangle(b.mesh, b.surface);
  EXPECT_EQ(inverted_triangles(b.mesh, b.surface), 0);
  EXPECT_GE(count.flips + count.moves, 1U);
  EXPECT_TRUE(orientation_consistent(b.mesh));
  expect_chains_are_edges(b.mesh);
  // Only nodes of the folded star moved, and no segment node did.
  for (std::size_t k = 0; k < b.mesh.node_count(); ++k) {
    if (b.mesh.uv[k] == folded.uv[k]) continue;
    EXPECT_EQ(b.mesh.node_origin[k].kind, NodeOrigin::Kind::interior) << k;
    EXPECT_LT((b.mesh.uv[k] - folded.uv[std::size_t(n)]).norm(), 2.5) << k;
  }
  EXPECT_LT(b.mesh.uv[std::size_t(n)].x(), b.mesh.uv[std::size_t(right)].x());
  EXPECT_EQ(b.mesh.triangle_count(), folded.triangle_count());
  // A mesh with nothing folded is left as it is.
  const TriangleMesh repaired = b.mesh;
  const UntangleCount again = untangle(b.mesh, b.surface);
  EXPECT_EQ(again.flips + again.moves, 0U);
  EXPECT_EQ(b.mesh.uv, repaired.uv);
  EXPECT_EQ(b.mesh.triangles, repaired.triangles);
}

// The same fold refilled instead of untangled, with a line one column beyond the node's old place: no node
// moves, the neighbourhood's triangles are redrawn in (u, v) around the node where it now is, the line's
// edges stay edges, and nothing outside the neighbourhood changes.
TEST(MeshEdit, RefillRedrawsAFoldAroundTheNodesAsTheyAre) {
  BandSpec spec;
  spec.lines = {std::vector<int>(9, 42)};
  Band b = make_band(spec);
  const int n = node_at(spec, 40, 4);
  b.mesh.uv[std::size_t(n)] = Vec2(41.4, 4.0);
  b.mesh.xyz[std::size_t(n)] = *b.surface.position(41.4, 4.0);
  const int folded_count = inverted_triangles(b.mesh, b.surface);
  ASSERT_GT(folded_count, 0);
  const TriangleMesh folded = b.mesh;
  EXPECT_EQ(refill_folds(b.mesh, b.surface), 1U);
  EXPECT_EQ(inverted_triangles(b.mesh, b.surface), 0);
  EXPECT_EQ(b.mesh.uv, folded.uv);
  EXPECT_EQ(b.mesh.xyz, folded.xyz);
  EXPECT_EQ(b.mesh.triangle_count(), folded.triangle_count());
  EXPECT_EQ(b.mesh.triangle_region, folded.triangle_region);
  EXPECT_TRUE(orientation_consistent(b.mesh));
  b.mesh.rebuild_edges();  // refill_folds leaves mesh.edges to its caller
  expect_chains_are_edges(b.mesh);
  for (const std::string& p : testing::mesh_problems(b.mesh, b.map, b.surface)) ADD_FAILURE() << p;
  // Only triangles within three node rings of the fold were redrawn.
  std::size_t changed = 0;
  for (std::size_t t = 0; t < b.mesh.triangle_count(); ++t) {
    if (b.mesh.triangles[t] == folded.triangles[t]) continue;
    ++changed;
    for (const int k : folded.triangles[t]) {
      EXPECT_LT((folded.uv[std::size_t(k)] - Vec2(40.0, 4.0)).norm(), 4.5) << t;
    }
  }
  EXPECT_GE(changed, std::size_t(folded_count));
  // Every node still has triangles: the redrawn neighbourhood uses the nodes it had.
  std::vector<int> uses(b.mesh.node_count(), 0);
  for (const auto& tri : b.mesh.triangles) {
    for (const int k : tri) ++uses[std::size_t(k)];
  }
  EXPECT_EQ(std::count(uses.begin(), uses.end(), 0), 0);
  // A mesh with nothing folded is left as it is.
  const TriangleMesh repaired = b.mesh;
  EXPECT_EQ(refill_folds(b.mesh, b.surface), 0U);
  EXPECT_EQ(b.mesh.triangles, repaired.triangles);
}

TEST(MeshEdit, FlipsNeverTakeALineEdgeEvenWhereItWouldHelp) {
  // The line zigzags along the long diagonals themselves: the triangles on it stay bad, all others improve.
  BandSpec spec;
  spec.stagger = true;
  spec.diagonals = Diagonals::longer;
  spec.lines = {{20, 21, 20, 21, 20, 21, 20, 21, 20}};
  Band b = make_band(spec);
  std::set<int> on_line;
  const auto& chain = b.mesh.segment_nodes[0];
  for (std::size_t t = 0; t < b.mesh.triangle_count(); ++t) {
    const auto& tri = b.mesh.triangles[t];
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      const int hits = int(std::count(tri.begin(), tri.end(), chain[i])) +
                       int(std::count(tri.begin(), tri.end(), chain[i + 1]));
      if (hits == 2) on_line.insert(int(t));
    }
  }
  ASSERT_EQ(on_line.size(), 2 * chain.size() - 2);
  std::map<int, std::array<int, 3>> line_triangles;
  for (int t : on_line) line_triangles[t] = b.mesh.triangles[std::size_t(t)];
  const double min0 = min_gamma(b.mesh);
  EXPECT_GT(flip_edges(b.mesh, b.surface), 0u);
  expect_chains_are_edges(b.mesh);
  for (const auto& [t, tri] : line_triangles) {
    EXPECT_EQ(b.mesh.triangles[std::size_t(t)], tri) << t;
  }
  EXPECT_NEAR(min_gamma(b.mesh), min0, 1e-12);  // the line's own triangles
  EXPECT_GT(min_gamma(b.mesh, on_line), 0.99);
  EXPECT_TRUE(orientation_consistent(b.mesh));
  EXPECT_EQ(inverted_triangles(b.mesh, b.surface), 0);
}

TEST(MeshEdit, FlipsKeepNewEdgesNearTheSurface) {
  // Every chord's midpoint lies inside the cylinder, so a zero tolerance allows no flip at all.
  BandSpec spec;
  spec.stagger = true;
  spec.diagonals = Diagonals::longer;
  spec.lines = {std::vector<int>(9, 20)};
  Band b = make_band(spec);
  const auto triangles = b.mesh.triangles;
  FlipOptions strict;
  strict.surface_tolerance_mm = 0.0;
  EXPECT_EQ(flip_edges(b.mesh, b.surface, strict), 0u);
  EXPECT_EQ(b.mesh.triangles, triangles);
}

// ---------------------------------------------------------------------------------------------------------
// collapse_short_edges

// The staggered, nearly equilateral band, with interior node (30, 4) pulled 0.85 of the way to (31, 4):
// one edge of 0.15 of its size, the pair of triangles beside it slivers.
struct ShortEdgeBand {
  BandSpec spec;
  Band band;
  int moved = -1, onto = -1;
};

BandSpec staggered_with_a_line() {
  BandSpec spec;
  spec.stagger = true;
  spec.lines = {std::vector<int>(9, 20)};
  return spec;
}

ShortEdgeBand short_edge_band() {
  ShortEdgeBand s{staggered_with_a_line(), make_band(staggered_with_a_line())};
  s.moved = node_at(s.spec, 30, 4);
  s.onto = node_at(s.spec, 31, 4);
  TriangleMesh& m = s.band.mesh;
  const Vec2 uv =
      m.uv[std::size_t(s.moved)] + 0.85 * (m.uv[std::size_t(s.onto)] - m.uv[std::size_t(s.moved)]);
  m.uv[std::size_t(s.moved)] = uv;
  m.xyz[std::size_t(s.moved)] = *s.band.surface.position(uv.x(), uv.y());
  return s;
}

TEST(MeshEdit, CollapseRemovesTheShortEdgesNodeAndItsTwoSlivers) {
  ShortEdgeBand s = short_edge_band();
  TriangleMesh& m = s.band.mesh;
  const TriangleMesh before = m;
  EXPECT_LT(min_gamma(m), 0.3);
  CollapseOptions o;
  o.surface_tolerance_mm = 1.0;  // a chord of the 50 mm cylinder sags 0.06 mm
  const CollapseCount c = collapse_short_edges(m, s.band.surface, o);
  EXPECT_EQ(c.collapses, 1u);
  ASSERT_EQ(c.renumbered.size(), before.node_count());
  EXPECT_EQ(c.renumbered[std::size_t(s.moved)], -1);
  EXPECT_EQ(std::count(c.renumbered.begin(), c.renumbered.end(), -1), 1);
  EXPECT_EQ(m.node_count(), before.node_count() - 1);
  EXPECT_EQ(m.triangle_count(), before.triangle_count() - 2);
  // Every other node where it was, under its new id, in its old order.
  for (std::size_t n = 0; n < before.node_count(); ++n) {
    const int to = c.renumbered[n];
    if (to < 0) continue;
    EXPECT_EQ(to, int(n) - (int(n) > s.moved ? 1 : 0));
    EXPECT_EQ(m.xyz[std::size_t(to)], before.xyz[n]);
    EXPECT_EQ(m.node_origin[std::size_t(to)].kind, before.node_origin[n].kind);
  }
  // The node it went onto now has the removed node's other four neighbours: 6 + 4 - 2 triangles.
  const int onto = c.renumbered[std::size_t(s.onto)];
  EXPECT_EQ(std::count_if(m.triangles.begin(), m.triangles.end(),
                          [&](const auto& t) { return std::find(t.begin(), t.end(), onto) != t.end(); }),
            8);
  EXPECT_GT(min_gamma(m), 0.45);
  EXPECT_TRUE(orientation_consistent(m));
  EXPECT_EQ(inverted_triangles(m, s.band.surface), 0);
  expect_chains_are_edges(m);
  EXPECT_EQ(collapse_short_edges(m, s.band.surface, o).collapses, 0u);  // nothing short is left
}

TEST(MeshEdit, CollapseKeepsTheRemovedNodeNearTheSurface) {
  // Every chord lies inside the cylinder: with no tolerance the removed node is never on the new star.
  ShortEdgeBand s = short_edge_band();
  const auto triangles = s.band.mesh.triangles;
  CollapseOptions o;
  o.surface_tolerance_mm = 0.0;
  EXPECT_EQ(collapse_short_edges(s.band.mesh, s.band.surface, o).collapses, 0u);
  EXPECT_EQ(s.band.mesh.triangles, triangles);
}

TEST(MeshEdit, CollapseNeverTakesALinesNodes) {
  // Two line nodes 0.1 of a row apart: their edge is the shortest, but a segment's, and both its nodes
  // stay; only the interior short edge collapses.
  ShortEdgeBand s = short_edge_band();
  TriangleMesh& m = s.band.mesh;
  const Band& b = s.band;
  const int lower = node_at(s.spec, 20, 4), upper = node_at(s.spec, 20, 5);
  const Vec2 uv = m.uv[std::size_t(lower)] + 0.9 * (m.uv[std::size_t(upper)] - m.uv[std::size_t(lower)]);
  m.uv[std::size_t(lower)] = uv;
  m.xyz[std::size_t(lower)] = *b.surface.position(uv.x(), uv.y());
  const std::vector<std::vector<int>> chains = m.segment_nodes;
  std::vector<Vec3> line_xyz;
  for (const auto& chain : chains) {
    for (const int n : chain) line_xyz.push_back(m.xyz[std::size_t(n)]);
  }
  CollapseOptions o;
  o.surface_tolerance_mm = 1.0;
  const CollapseCount c = collapse_short_edges(m, b.surface, o);
  EXPECT_EQ(c.collapses, 1u);
  EXPECT_EQ(c.renumbered[std::size_t(s.moved)], -1);
  std::size_t k = 0;
  for (std::size_t seg = 0; seg < chains.size(); ++seg) {
    ASSERT_EQ(m.segment_nodes[seg].size(), chains[seg].size());
    for (std::size_t i = 0; i < chains[seg].size(); ++i) {
      EXPECT_EQ(m.segment_nodes[seg][i], c.renumbered[std::size_t(chains[seg][i])]);
      EXPECT_EQ(m.xyz[std::size_t(m.segment_nodes[seg][i])], line_xyz[k++]);
    }
  }
  EXPECT_TRUE(orientation_consistent(m));
  EXPECT_EQ(inverted_triangles(m, b.surface), 0);
  expect_chains_are_edges(m);
}

TEST(MeshEdit, CollapseRefusesOptionsOutOfRange) {
  ShortEdgeBand s = short_edge_band();
  CollapseOptions o;
  o.collapse_below = 0.0;
  EXPECT_THROW(collapse_short_edges(s.band.mesh, s.band.surface, o), ArgumentError);
  o = {};
  o.longest_after = o.collapse_below;
  EXPECT_THROW(collapse_short_edges(s.band.mesh, s.band.surface, o), ArgumentError);
  o = {};
  o.max_passes = -1;
  EXPECT_THROW(collapse_short_edges(s.band.mesh, s.band.surface, o), ArgumentError);
  o = {};
  o.surface_tolerance_mm = -1.0;
  EXPECT_THROW(collapse_short_edges(s.band.mesh, s.band.surface, o), ArgumentError);
}

}  // namespace
}  // namespace scanmesh::meshing

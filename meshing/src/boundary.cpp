#include "scanmesh/meshing/boundary.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <unordered_map>
#include <utility>

#include "crossings.hpp"
#include "scanmesh/base/error.hpp"
#include "size_field.hpp"

namespace scanmesh::meshing {
namespace {

bool meshed(const RegionMap& map, int region, const BoundaryOptions& opt) {
  return region >= 0 && map.regions[std::size_t(region)].meshed() &&
         std::find(opt.unplaced_regions.begin(), opt.unplaced_regions.end(), region) ==
             opt.unplaced_regions.end();
}

// Dense samples of the segment with their 3D positions and cumulative 3D arc length.
struct ArcTable {
  std::vector<Vec2> uv;
  std::vector<Vec3> xyz;
  std::vector<double> s;
  std::vector<std::size_t> vertex;  // the sample of each of the polyline's inner vertices, in order
};

ArcTable arc_table(const Segment& seg, const std::string& what, const Surface& surface, double step,
                   double v_max) {
  ArcTable t;
  for (std::size_t i = 0; i + 1 < seg.points.size(); ++i) {
    const Vec2 a = seg.points[i], b = seg.points[i + 1];
    const int n = std::max(1, int(std::ceil((b - a).norm() / step)));
    if (i > 0) t.vertex.push_back(t.uv.size());
    for (int k = 0; k < n; ++k) t.uv.push_back(a + (b - a) * (double(k) / n));
  }
  t.uv.push_back(seg.points.back());
  for (Vec2& p : t.uv) p.y() = std::clamp(p.y(), 0.0, v_max);
  for (Vec2& p : t.uv) {
    auto x = surface.position(p.x(), p.y());
    if (!x) {
      // A line drawn across a void's edge: take the nearest defined point, searched around the point as
      // given (moving it while searching would let it drift across a thin void).
      double best = std::numeric_limits<double>::infinity();
      const Vec2 at = p;
      for (double du = -2.0; du <= 2.0; du += 0.25) {
        for (double dv = -2.0; dv <= 2.0; dv += 0.25) {
          const double d = du * du + dv * dv;
          if (d >= best || at.y() + dv < 0.0 || at.y() + dv > v_max) continue;
          if (auto y = surface.position(at.x() + du, at.y() + dv)) {
            best = d;
            x = y;
            p = Vec2(at.x() + du, at.y() + dv);
          }
        }
      }
    }
    if (!x) {
      throw ArgumentError(
          fmt::format("{} runs through a void of the scan at ({:.2f}, {:.2f}); "
                      "the surface is undefined there",
                      what, p.x(), p.y()));
    }
    t.xyz.push_back(*x);
    t.s.push_back(t.s.empty() ? 0.0 : t.s.back() + (*x - t.xyz[t.xyz.size() - 2]).norm());
  }
  return t;
}

// Grades a size along the arc: |dh/ds| <= gradation, by one pass each way.
void grade(std::vector<double>& cap, const ArcTable& t, double gradation) {
  for (std::size_t i = 1; i < cap.size(); ++i)
    cap[i] = std::min(cap[i], cap[i - 1] + gradation * (t.s[i] - t.s[i - 1]));
  for (std::size_t i = cap.size() - 1; i-- > 0;)
    cap[i] = std::min(cap[i], cap[i + 1] + gradation * (t.s[i + 1] - t.s[i]));
}

// The angle one column spans (rad).
double angle_step(const Surface& surface, const RegionMap& map) {
  const double step = surface.layout().angle_step_rad;
  return std::abs(step != 0 ? step : 2 * std::numbers::pi / map.n_angle);
}

// The largest chord length at each sample of `t` that keeps the chord within the error bound of the
// regions beside the segment (module comment in initialize_boundary), graded; infinity where the bound
// asks for nothing. Curvature comes from the circle through the points half a target edge behind and ahead
// along the arc, so grid-scale noise does not count as bending.
std::vector<double> sag_cap(const RegionMap& map, const Surface& surface, const Segment& seg,
                            const ArcTable& t, double target, const BoundaryOptions& opt) {
  constexpr double kNone = std::numeric_limits<double>::infinity();
  std::vector<double> cap(t.s.size(), kNone);
  double bound = kNone;
  for (int r : {seg.left_region, seg.right_region}) {
    if (meshed(map, r, opt) && map.regions[std::size_t(r)].max_error_mm > 0)
      bound = std::min(bound, map.regions[std::size_t(r)].max_error_mm);
  }
  if (!std::isfinite(bound) || t.s.size() < 3) return cap;
  const double reach = 0.5 * target;
  const double floor_mm = std::max(opt.min_sag_edge_mm, 0.1 * target);
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < t.s.size() && opt.follow_error_bound; ++i) {
    while (lo + 1 < i && t.s[lo + 1] <= t.s[i] - reach) ++lo;
    while (hi + 1 < t.s.size() && t.s[hi] < t.s[i] + reach) ++hi;
    if (lo >= i || hi <= i) continue;
    const Vec3 a = t.xyz[i] - t.xyz[lo], b = t.xyz[hi] - t.xyz[i], c = t.xyz[hi] - t.xyz[lo];
    const double denom = a.norm() * b.norm() * c.norm();
    if (!(denom > 0)) continue;
    const double kappa = 2.0 * a.cross(b).norm() / denom;
    if (kappa > 0) cap[i] = std::max(floor_mm, std::sqrt(8.0 * bound / kappa));
  }
  if (opt.follow_surface_curvature) {
    // The size field's own rule (meshing/src/size_field.hpp), so the boundary's chords and the triangles
    // inside agree.
    const GridMetadata& m = surface.layout();
    const double dtheta = angle_step(surface, map);
    const double surface_floor = std::max(opt.min_sag_edge_mm, kCurvatureFloorShare * target);
    for (std::size_t i = 0; i < t.s.size(); ++i) {
      const auto p = surface.evaluate(t.uv[i].x(), t.uv[i].y());
      if (!p) continue;
      const double k = std::max(std::abs(p->k1), std::abs(p->k2));
      const double cell = std::max(std::hypot(t.xyz[i].x(), t.xyz[i].y()) * dtheta, m.height_step_mm);
      const double h = curvature_edge(k, cell, bound);
      if (std::isfinite(h)) cap[i] = std::min(cap[i], std::max(surface_floor, h));
    }
  }
  grade(cap, t, opt.gradation);
  return cap;
}

// Whether some vertex of one polyline lies farther than tol (grid units) from the other polyline, u
// periodic with n_angle.
bool polylines_apart(const std::vector<Vec2>& a, const std::vector<Vec2>& b, int n_angle, double tol) {
  auto distance_to = [&](const Vec2& p, const std::vector<Vec2>& line) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < line.size(); ++i) {
      const Vec2& x = line[i];
      const Vec2 d = line[i + 1] - line[i];
      const Vec2 q(p.x() + std::round((x.x() - p.x()) / n_angle) * n_angle, p.y());
      const double t = std::clamp((q - x).dot(d) / std::max(d.squaredNorm(), 1e-300), 0.0, 1.0);
      best = std::min(best, (x + t * d - q).norm());
    }
    return best;
  };
  for (const Vec2& p : a) {
    if (distance_to(p, b) > tol) return true;
  }
  for (const Vec2& p : b) {
    if (distance_to(p, a) > tol) return true;
  }
  return false;
}

}  // namespace

BoundaryNodes initialize_boundary(const RegionMap& map, const Surface& surface, const BoundaryOptions& opt,
                                  const Progress* progress) {
  if (!(opt.gradation > 0.0) || !(opt.sample_step > 0.0))
    throw ArgumentError("boundary gradation and sample step must be positive");
  BoundaryNodes out;
  out.segments.resize(map.segments.size());
  constexpr double kNone = std::numeric_limits<double>::infinity();
  for (std::size_t s = 0; s < map.segments.size(); ++s) {
    const Segment& seg = map.segments[s];
    double h = kNone;
    for (int r : {seg.left_region, seg.right_region}) {
      if (meshed(map, r, opt)) h = std::min(h, map.regions[std::size_t(r)].target_edge_mm);
    }
    out.segments[s].target_mm = h;
  }
  out.endpoint_size_mm.assign(map.endpoints.size(), kNone);
  for (std::size_t s = 0; s < map.segments.size(); ++s) {
    const Segment& seg = map.segments[s];
    for (int e : {seg.start, seg.end}) {
      out.endpoint_size_mm[std::size_t(e)] =
          std::min(out.endpoint_size_mm[std::size_t(e)], out.segments[s].target_mm);
    }
  }
  // The fewest edges a segment may get: a loop (one endpoint at both ends) needs three to enclose
  // anything, and two segments between the same two endpoints that lie apart need two each, or both would
  // be the same edge and the region between them would vanish, however short they are against the target.
  // (Two that lie on each other to rounding, a sliver no one drew, keep one edge each: their regions then
  // share it, and the sliver is refused as collapsing.)
  std::vector<int> min_edges(map.segments.size(), 1);
  std::vector<char> sliver_side(map.segments.size(), 0);  // lies on another segment to within rounding
  {
    std::map<std::pair<int, int>, std::vector<std::size_t>> between;
    for (std::size_t s = 0; s < map.segments.size(); ++s)
      between[std::minmax(map.segments[s].start, map.segments[s].end)].push_back(s);
    for (std::size_t s = 0; s < map.segments.size(); ++s) {
      const Segment& seg = map.segments[s];
      if (seg.start == seg.end) {
        min_edges[s] = 3;
        continue;
      }
      for (std::size_t o : between[std::minmax(seg.start, seg.end)]) {
        if (o == s) continue;
        if (polylines_apart(seg.points, map.segments[o].points, map.n_angle, 1e-6)) {
          min_edges[s] = 2;
        } else {
          sliver_side[s] = 1;
        }
      }
    }
  }
  std::vector<std::optional<Vec3>> endpoint_cache(map.endpoints.size());
  auto endpoint_xyz = [&](int e) {
    auto& c = endpoint_cache[std::size_t(e)];
    if (!c) {
      const Vec2 uv = map.endpoints[std::size_t(e)].uv;
      const ArcTable one = arc_table(Segment{SegmentKind::line, {}, e, e, {uv, uv}, -1, -1, 0.0},
                                     fmt::format("endpoint {}", e), surface, 1.0, surface.v_max());
      c = one.xyz.front();
    }
    return *c;
  };
  // Each segment's dense arc table, its size caps, and where along it (arc length) each node sits.
  std::vector<ArcTable> tables(map.segments.size());
  std::vector<std::vector<double>> caps(map.segments.size());
  std::vector<std::vector<double>> node_s(map.segments.size());
  std::vector<std::vector<double>> node_allow(map.segments.size());  // longest chord at each node, mm
  std::vector<double> min_piece_mm(map.segments.size(), 0.0);        // arc length of one sample step
  // The polyline vertices (ordinals into ArcTable::vertex, sorted) that must be nodes.
  std::vector<std::vector<std::size_t>> forced(map.segments.size());
  // Sizes asked for where chords crossed: arc length from, to (mm), and the size there.
  struct Limit {
    double from, to, size;
  };
  std::vector<std::vector<Limit>> limits(map.segments.size());
  std::vector<double> step(map.segments.size(), opt.sample_step);  // finer where halving needs it
  auto place = [&](std::size_t s) {
    const Segment& seg = map.segments[s];
    SegmentNodes& nodes = out.segments[s];
    const ArcTable& t = tables[s];
    const std::vector<double>& cap = caps[s];
    const double L = t.s.back();
    const double h0 = out.endpoint_size_mm[std::size_t(seg.start)],
                 h1 = out.endpoint_size_mm[std::size_t(seg.end)];
    auto size_at = [&](double s_mm) {
      const auto it = std::lower_bound(t.s.begin(), t.s.end(), s_mm);
      const std::size_t i = std::min(std::size_t(it - t.s.begin()), t.s.size() - 1);
      double c = cap[i];
      if (i > 0 && t.s[i] > t.s[i - 1]) {
        const double f = std::clamp((s_mm - t.s[i - 1]) / (t.s[i] - t.s[i - 1]), 0.0, 1.0);
        c = std::isfinite(cap[i - 1]) && std::isfinite(cap[i]) ? cap[i - 1] + f * (cap[i] - cap[i - 1])
                                                               : std::min(cap[i - 1], cap[i]);
      }
      return std::min({nodes.target_mm, c, h0 + opt.gradation * s_mm, h1 + opt.gradation * (L - s_mm)});
    };
    // phi(s) = integral of ds / h(s) over the samples (trapezoid rule).
    std::vector<double> phi(t.s.size(), 0.0);
    for (std::size_t i = 1; i < t.s.size(); ++i) {
      const double ds = t.s[i] - t.s[i - 1];
      phi[i] = phi[i - 1] + 0.5 * ds * (1.0 / size_at(t.s[i - 1]) + 1.0 / size_at(t.s[i]));
    }
    // Nodes go span by span between the samples that must be nodes (the segment's ends, and the polyline
    // vertices a crossing chord cut across, `forced`). In each span: the smallest count n with phi / n <= 1;
    // one more while a 3D chord still exceeds the local size (the sampled arc length runs a little short of
    // the true one on steep, curved stretches).
    std::vector<std::size_t> breaks{0};
    for (std::size_t v : forced[s]) breaks.push_back(t.vertex[v]);
    breaks.push_back(t.s.size() - 1);
    std::vector<double>& at_s = node_s[s];
    std::vector<double>& allow = node_allow[s];
    nodes.uv.assign(1, t.uv.front());
    nodes.xyz.assign(1, t.xyz.front());
    at_s.assign(1, 0.0);
    for (std::size_t b = 0; b + 1 < breaks.size(); ++b) {
      const std::size_t i0 = breaks[b], i1 = breaks[b + 1];
      const double span = phi[i1] - phi[i0];
      int n_min = std::max(1, int(std::ceil(span - 1e-9)));
      if (breaks.size() == 2) n_min = std::max(n_min, min_edges[s]);
      const std::size_t keep = nodes.uv.size();
      for (int n = n_min; n < n_min + 16; ++n) {
        nodes.uv.resize(keep);
        nodes.xyz.resize(keep);
        at_s.resize(keep);
        std::size_t i = i0 + 1;
        for (int k = 1; k < n; ++k) {
          const double want = phi[i0] + span * k / n;
          while (i < i1 && phi[i] < want) ++i;
          const double f = phi[i] > phi[i - 1] ? (want - phi[i - 1]) / (phi[i] - phi[i - 1]) : 0.0;
          const Vec2 uv = t.uv[i - 1] + f * (t.uv[i] - t.uv[i - 1]);
          const auto x = surface.position(uv.x(), uv.y());
          nodes.uv.push_back(uv);
          nodes.xyz.push_back(x ? *x : Vec3(t.xyz[i - 1] + f * (t.xyz[i] - t.xyz[i - 1])));
          at_s.push_back(t.s[i - 1] + f * (t.s[i] - t.s[i - 1]));
        }
        nodes.uv.push_back(t.uv[i1]);
        nodes.xyz.push_back(t.xyz[i1]);
        at_s.push_back(t.s[i1]);
        bool fits = true;
        for (std::size_t k = keep; k < nodes.xyz.size() && fits; ++k) {
          const double limit = std::max(size_at(at_s[k - 1]), size_at(at_s[k]));
          fits = (nodes.xyz[k] - nodes.xyz[k - 1]).norm() <= limit * (1.0 + 1e-9);
        }
        if (fits) break;
      }
    }
    // How long a chord at each node may grow when neighbouring segments relax (relax_neighbours): a quarter
    // past the local size where the target or the grading sets it, no more where a cap does (the sag within
    // the error bound, or a crossing's repair).
    allow.resize(at_s.size());
    for (std::size_t k = 0; k < at_s.size(); ++k) {
      const double h = size_at(at_s[k]);
      const double free =
          std::min({nodes.target_mm, h0 + opt.gradation * at_s[k], h1 + opt.gradation * (L - at_s[k])});
      allow[k] = h < free * (1.0 - 1e-9) ? h : 1.25 * h;
    }
    // End nodes are the endpoints themselves, computed once for every segment that shares them.
    nodes.xyz.front() = endpoint_xyz(seg.start);
    nodes.xyz.back() = endpoint_xyz(seg.end);
  };
  // The segment's arc table at its sample step, and its caps: the sag cap (where the segment bends, a chord
  // of length h strays about h^2 kappa / 8 from it, so the size at each sample is at most sqrt(8 E / kappa)
  // for the smaller error bound E of the regions beside it), the sizes crossing chords asked for, graded
  // like the ends (|dh/ds| <= gradation).
  auto build = [&](std::size_t s) {
    const Segment& seg = map.segments[s];
    SegmentNodes& nodes = out.segments[s];
    const ArcTable& t = tables[s] =
        arc_table(seg, fmt::format("segment {}", s), surface, step[s], surface.v_max());
    nodes.length_mm = t.s.back();
    min_piece_mm[s] = nodes.length_mm / double(std::max<std::size_t>(1, t.s.size() - 1));
    std::vector<double>& cap = caps[s] = opt.follow_error_bound || opt.follow_surface_curvature
                                             ? sag_cap(map, surface, seg, t, nodes.target_mm, opt)
                                             : std::vector<double>(t.s.size(), kNone);
    if (seg.kind == SegmentKind::void_edge) {
      // A region is triangulated in index space, so where a void edge runs along cells much narrower
      // than high (near the poles, where the surface turns towards the axis) its nodes stay no farther
      // apart in index units than half a target edge spans in rows; sparser, the region's triangles there
      // span a wide arc of the turn, and leave the surface by far more than the error bound.
      const GridMetadata& m = surface.layout();
      const double dtheta = angle_step(surface, map);
      for (std::size_t i = 0; i < t.s.size(); ++i) {
        const double across = std::hypot(t.xyz[i].x(), t.xyz[i].y()) * dtheta;
        if (across < m.height_step_mm)
          cap[i] = std::min(cap[i],
                            std::max(opt.min_sag_edge_mm, 0.5 * nodes.target_mm * across / m.height_step_mm));
      }
      grade(cap, t, opt.gradation);
    }
    if (limits[s].empty()) return;
    for (const Limit& l : limits[s]) {
      for (std::size_t i = 0; i < t.s.size(); ++i) {
        if (t.s[i] >= l.from - 1e-9 && t.s[i] <= l.to + 1e-9) cap[i] = std::min(cap[i], l.size);
      }
    }
    grade(cap, t, opt.gradation);
  };
  std::vector<std::size_t> placed;
  std::vector<std::size_t> first_count(map.segments.size(), 0);  // nodes before any repair
  for (std::size_t s = 0; s < map.segments.size(); ++s) {
    if (!std::isfinite(out.segments[s].target_mm)) continue;  // touches no meshed region
    check_progress(progress);
    build(s);
    place(s);
    placed.push_back(s);
    first_count[s] = out.segments[s].uv.size();
  }
  // Repairs may add nodes where chords crossed, but not without end: a segment that has grown to this many
  // times its first count keeps its crossing chords, and its region is refused as crossing itself.
  constexpr std::size_t kMaxGrowth = 8, kMaxExtraNodes = 64;
  auto may_grow = [&](std::size_t s) {
    return out.segments[s].uv.size() < kMaxGrowth * first_count[s] + kMaxExtraNodes;
  };

  std::vector<std::size_t> annulus_segments;

  for (std::size_t s : placed) {
    for (int r : {map.segments[s].left_region, map.segments[s].right_region}) {
      if (r < 0) continue;
      const auto& cycles = map.regions[std::size_t(r)].boundaries;
      if (std::any_of(cycles.begin(), cycles.end(),
                      [](const BoundaryCycle& c) { return c.kind == BoundaryCycle::Kind::wrap; })) {
        annulus_segments.push_back(s);
        break;
      }
    }
  }
  // Chords that cross or touch another segment's (lines close together, a void's contour winding near
  // itself or near a line) would make the region's boundary cross itself. The polylines beneath them do
  // not cross, so the chords that do are halved where they run, and placed again, until none does.
  // The chords that cross or touch another (segment, first node of the chord), sorted, each once.
  auto crossing_chords = [&]() {
    std::vector<std::vector<Vec2>> chains;
    chains.reserve(placed.size());
    for (std::size_t s : placed) chains.push_back(out.segments[s].uv);
    std::vector<std::pair<std::size_t, std::size_t>> bad = detail::crossing_pieces(chains, map.n_angle);
    for (auto& [s, k] : bad) s = placed[s];
    // A region around the whole cylinder is triangulated in the annulus (u as the angle, v as the log of
    // the radius: mesher.cpp's Chart), where a chord is straight from end to end, not in index space: its
    // segments' chords are checked there as well, and so is the order of two chords around a node they
    // share (a spike between nearly parallel lines, which the annulus can turn inside out).
    {
      const double k = 2.0 * std::numbers::pi / map.n_angle, v0 = 0.5 * (map.n_height - 1);
      std::vector<std::vector<Vec2>> ring, flat;
      std::vector<std::size_t> ring_of;
      for (std::size_t s : annulus_segments) {
        flat.push_back(out.segments[s].uv);
        std::vector<Vec2> pts;
        for (const Vec2& p : out.segments[s].uv) {
          const double rho = std::exp(k * (p.y() - v0)) / k;
          pts.emplace_back(rho * std::cos(k * p.x()), -rho * std::sin(k * p.x()));
        }
        ring.push_back(std::move(pts));
        ring_of.push_back(s);
      }
      for (auto [s, c] : detail::crossing_pieces(ring, 0, &flat, map.n_angle))
        bad.emplace_back(ring_of[s], c);
      std::sort(bad.begin(), bad.end());
      bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
    }
    return bad;
  };
  // Interdependent initialization (the paper's future work (1); docs/meshing.md, "Boundary
  // initialization"): where two segments run close and nearly parallel across a meshed region, each inner
  // node slides along its own curve towards the point across from the middle of the other segment's
  // nearest chord, so the nodes of the two sides alternate and the strip between them fills with
  // near-equilateral triangles instead of right-angled ones, at the same edge length. Of two sides, one
  // holds and the other moves (so they cannot chase each other), in a few Gauss-Seidel sweeps of this
  // constrained Laplace step: a node stays between the middles of its own chords, a chord grows at most to
  // its `node_allow`, and a segment whose moved chords cross another chord is put back as it was placed.
  auto relax_neighbours = [&](const std::vector<std::size_t>& segments) {
    constexpr int kSweeps = 8;
    // Across, in local chord lengths: a strip up to a little over one edge wide, which the front fills
    // with no node inside; a wider one gets nodes inside, which the front places well by itself.
    constexpr double kReach = 1.1;
    constexpr double kParallel = 0.866;  // |cos| of the angle between the two chords: within 30 degrees
    auto shares_region = [&](std::size_t a, std::size_t b) {
      for (const int r : {map.segments[a].left_region, map.segments[a].right_region}) {
        if (meshed(map, r, opt) && (r == map.segments[b].left_region || r == map.segments[b].right_region))
          return true;
      }
      return false;
    };
    // Nodes that stay: the ends, and the nodes on a corner of the drawn line (placed there by a crossing's
    // repair, or by the spacing). A corner is a polyline vertex where the line turns by more than 15
    // degrees; the points of a finely drawn smooth line are not corners.
    std::vector<std::vector<char>> fixed(map.segments.size());
    std::vector<std::vector<double>> corners(map.segments.size());  // arc positions
    std::vector<double> targets;
    for (const std::size_t s : segments) {
      const ArcTable& t = tables[s];
      for (const std::size_t v : t.vertex) {
        if (v == 0 || v + 1 >= t.xyz.size()) continue;
        const Vec3 in = t.xyz[v] - t.xyz[v - 1], out_dir = t.xyz[v + 1] - t.xyz[v];
        if (!(in.norm() > 0) || !(out_dir.norm() > 0) || in.normalized().dot(out_dir.normalized()) < 0.966)
          corners[s].push_back(t.s[v]);
      }
      const std::size_t n = out.segments[s].uv.size();
      fixed[s].assign(n, 0);
      fixed[s].front() = fixed[s].back() = 1;
      for (const double at : corners[s]) {
        for (std::size_t k = 0; k < n; ++k) {
          if (std::abs(node_s[s][k] - at) < 1e-6) fixed[s][k] = 1;
        }
      }
      targets.push_back(out.segments[s].target_mm);
    }
    if (targets.empty()) return;
    // Buckets sized for the median target (a chord may have grown by a quarter); a coarser node looks a
    // few buckets further, at most kSpan, so a few very coarse segments cannot make every lookup scan
    // every node.
    std::nth_element(targets.begin(), targets.begin() + std::ptrdiff_t(targets.size() / 2), targets.end());
    const double cell = 1.25 * kReach * targets[targets.size() / 2];
    if (!(cell > 0) || !std::isfinite(cell)) return;
    constexpr int kSpan = 3;
    struct Ref {
      std::size_t segment, node;
    };
    std::unordered_map<std::uint64_t, std::vector<Ref>> buckets;
    auto key = [&](const Vec3& x, int dx, int dy, int dz) {
      const auto c = [&](double v, int d) {
        return std::uint64_t(std::int64_t(std::clamp(std::floor(v / cell), -1e15, 1e15)) + d + (1 << 20)) &
               0x1FFFFF;
      };
      return (c(x.x(), dx) << 42) | (c(x.y(), dy) << 21) | c(x.z(), dz);
    };
    // The arc position along `s` between `lo` and `hi` closest to x, on the segment's arc table.
    auto nearest_on = [&](std::size_t s, double lo, double hi, const Vec3& x) {
      const ArcTable& t = tables[s];
      double best = std::numeric_limits<double>::infinity(), at = 0.5 * (lo + hi);
      auto i = std::size_t(std::lower_bound(t.s.begin(), t.s.end(), lo) - t.s.begin());
      for (i = i > 0 ? i - 1 : 0; i + 1 < t.s.size() && t.s[i] <= hi; ++i) {
        const Vec3 d = t.xyz[i + 1] - t.xyz[i];
        const double len2 = d.squaredNorm();
        const double f = len2 > 0 ? std::clamp((x - t.xyz[i]).dot(d) / len2, 0.0, 1.0) : 0.0;
        const double dist = (x - (t.xyz[i] + f * d)).squaredNorm();
        if (dist < best) {
          best = dist;
          at = t.s[i] + f * (t.s[i + 1] - t.s[i]);
        }
      }
      return std::clamp(at, lo, hi);
    };
    // The node at arc position `a` along s: its (u, v) on the arc table, on the surface.
    auto node_at = [&](std::size_t s, double a) {
      const ArcTable& t = tables[s];
      const auto it = std::lower_bound(t.s.begin(), t.s.end(), a);
      const std::size_t i = std::clamp(std::size_t(it - t.s.begin()), std::size_t(1), t.s.size() - 1);
      const double f =
          t.s[i] > t.s[i - 1] ? std::clamp((a - t.s[i - 1]) / (t.s[i] - t.s[i - 1]), 0.0, 1.0) : 0.0;
      const Vec2 uv = t.uv[i - 1] + f * (t.uv[i] - t.uv[i - 1]);
      const auto x = surface.position(uv.x(), uv.y());
      return std::pair{uv, x ? *x : Vec3(t.xyz[i - 1] + f * (t.xyz[i] - t.xyz[i - 1]))};
    };
    const BoundaryNodes placed_nodes = out;
    const std::vector<std::vector<double>> placed_s = node_s;
    std::vector<char> moved(map.segments.size(), 0);
    for (int sweep = 0; sweep < kSweeps; ++sweep) {
      check_progress(progress);
      buckets.clear();
      for (const std::size_t s : segments) {
        for (std::size_t k = 0; k < out.segments[s].xyz.size(); ++k)
          buckets[key(out.segments[s].xyz[k], 0, 0, 0)].push_back({s, k});
      }
      for (const std::size_t s : segments) {
        SegmentNodes& nodes = out.segments[s];
        std::vector<double>& at = node_s[s];
        // The nodes next to a node that holds (an end, a corner) hold too: a short side's end triangles
        // need its nodes where they are.
        // Sweeps go forwards and backwards in turn: a node may slide at most to the middle of its chords, so
        // a run of nodes that must all move one way gets there only when the sweep runs the same way.
        const std::size_t count = nodes.xyz.size();
        for (std::size_t i = 1; i + 1 < count; ++i) {
          const std::size_t k = sweep % 2 == 0 ? i : count - 1 - i;
          if (fixed[s][k] || fixed[s][k - 1] || fixed[s][k + 1]) continue;
          const Vec3 p = nodes.xyz[k];
          const Vec3 along = nodes.xyz[k + 1] - nodes.xyz[k - 1];
          const double reach = kReach * 0.5 * along.norm();
          if (!(reach > 0)) continue;
          // The nearest node across: on another segment that borders a meshed region with this one, running
          // nearly parallel to it here.
          double nearest = reach;
          Ref across{0, 0};
          bool found = false;
          Vec3 other_mid = Vec3::Zero();
          const int span = int(std::clamp(std::ceil(reach / cell), 1.0, double(kSpan)));
          for (int dx = -span; dx <= span; ++dx) {
            for (int dy = -span; dy <= span; ++dy) {
              for (int dz = -span; dz <= span; ++dz) {
                const auto b = buckets.find(key(p, dx, dy, dz));
                if (b == buckets.end()) continue;
                for (const Ref& r : b->second) {
                  // Each pair of sides staggers one against the other: the side with the higher segment id
                  // (or, on one segment such as a thin loop, the later nodes) moves, the other holds.
                  if (r.segment > s) continue;
                  const std::vector<Vec3>& q = out.segments[r.segment].xyz;
                  if (r.segment == s) {
                    // On one segment, only nodes well along the chain (around a loop, either way).
                    const std::size_t apart = k - std::min(k, r.node), n = q.size() - 1;
                    if (r.node >= k || std::min(apart, n - apart) < 3) continue;
                  }
                  const double d = (q[r.node] - p).norm();
                  if (!(d < nearest) || q.size() < 2 || !shares_region(s, r.segment)) continue;
                  // Across, not ahead: a node further along the same line (the next segment after a
                  // crossing) is a neighbour on the chain, not a side of a strip.
                  if (std::abs((q[r.node] - p).dot(along.normalized())) > 0.7 * d) continue;
                  // Its chord on this node's side: the neighbour whose chord middle is nearer p.
                  Vec3 mid = q[r.node];
                  double mid_d = std::numeric_limits<double>::infinity();
                  Vec3 dir = Vec3::Zero();
                  for (const std::size_t c : {r.node - 1, r.node + 1}) {
                    if (c >= q.size()) continue;  // r.node - 1 wraps to a huge index at 0
                    const Vec3 m = 0.5 * (q[r.node] + q[c]);
                    // A tie (p right across the node) goes the way this segment runs, so that a run of
                    // nodes all right across theirs moves as one.
                    const double md = (m - p).norm();
                    const bool tie = std::abs(md - mid_d) < 1e-3 * reach;
                    if (tie ? (q[c] - q[r.node]).dot(along) > 0 : md < mid_d) {
                      mid_d = std::min(md, mid_d);
                      mid = m;
                      dir = q[c] - q[r.node];
                    }
                  }
                  const double cosine = std::abs(dir.normalized().dot(along.normalized()));
                  if (!(cosine >= kParallel)) continue;
                  nearest = d;
                  across = r;
                  other_mid = mid;
                  found = true;
                }
              }
            }
          }
          if (!found) continue;
          // To the point across from the other chord's middle, kept between the middles of its own chords
          // and short of the corners of the drawn line (which it would cut), and backed off while a chord
          // would pass what its nodes allow.
          double lo = 0.5 * (at[k - 1] + at[k]), hi = 0.5 * (at[k] + at[k + 1]);
          for (const double corner : corners[s]) {
            if (corner <= at[k]) lo = std::max(lo, corner);
            if (corner >= at[k]) hi = std::min(hi, corner);
          }
          if (!(hi > lo)) continue;
          double slide = nearest_on(s, lo, hi, other_mid) - at[k];
          for (int tries = 0; tries < 4 && std::abs(slide) > 1e-6; ++tries, slide *= 0.5) {
            const auto [uv, x] = node_at(s, at[k] + slide);
            if ((x - nodes.xyz[k - 1]).norm() > std::max(node_allow[s][k - 1], node_allow[s][k]) ||
                (nodes.xyz[k + 1] - x).norm() > std::max(node_allow[s][k], node_allow[s][k + 1]))
              continue;
            at[k] += slide;
            nodes.uv[k] = uv;
            nodes.xyz[k] = x;
            moved[s] = 1;
            break;
          }
        }
      }
    }
    // Moved chords that cross or touch another chord: the segment goes back to its placed nodes.
    for (int round = 0; round < 4; ++round) {
      bool reverted = false;
      for (const auto& [s, k] : crossing_chords()) {
        if (!moved[s]) continue;
        out.segments[s] = placed_nodes.segments[s];
        node_s[s] = placed_s[s];
        moved[s] = 0;
        reverted = true;
      }
      if (!reverted) break;
    }
  };
  for (int round = 0; round < opt.max_crossing_rounds; ++round) {
    check_progress(progress);
    std::vector<std::pair<std::size_t, std::size_t>> bad = crossing_chords();
    // Pieces already shorter than the arc samples cannot be halved usefully: the lines beneath them meet.
    // The sides of a sliver touch all along; halving them would only make their nodes coincide.
    std::erase_if(bad, [&](const auto& b) { return sliver_side[b.first] != 0 || !may_grow(b.first); });
    // A chord that cuts across polyline vertices (a hairpin's tip, a corner beside another line) takes them
    // as nodes: its chain then runs on the polyline, which crosses nothing. A chord on one straight piece
    // can only meet another chain's corner-cutting chord, or (in the annulus) a curved one: it is halved.
    std::vector<char> again(map.segments.size(), 0);
    std::erase_if(bad, [&](const auto& b) {
      const auto [s, k] = b;
      const ArcTable& t = tables[s];
      const double a = node_s[s][k], c = node_s[s][k + 1];
      bool added = false;
      for (std::size_t v = 0; v < t.vertex.size(); ++v) {
        const double at = t.s[t.vertex[v]];
        if (at > a + 1e-9 && at < c - 1e-9) {
          forced[s].insert(std::upper_bound(forced[s].begin(), forced[s].end(), v), v);
          added = true;
        }
      }
      if (added) again[s] = 1;
      return added;
    });
    // A chord already shorter than two arc samples is halved on a finer table, down to 1/64 of the sample
    // step (a hairpin's tip in the annulus, where chords bow away from their straight pieces); below that
    // the lines beneath meet.
    std::vector<char> finer(map.segments.size(), 0);
    std::erase_if(bad, [&](const auto& b) {
      const auto [s, k] = b;
      if (node_s[s][k + 1] - node_s[s][k] >= 2.0 * min_piece_mm[s]) return false;
      if (finer[s]) return false;
      if (step[s] <= opt.sample_step / 64.0) return true;
      step[s] /= 8.0;
      finer[s] = 1;
      return false;
    });
    if (bad.empty() && std::none_of(again.begin(), again.end(), [](char c) { return c != 0; })) break;
    for (const auto& [s, k] : bad) {
      const double chord = (out.segments[s].xyz[k + 1] - out.segments[s].xyz[k]).norm();
      limits[s].push_back({node_s[s][k], node_s[s][k + 1], std::max(0.5 * chord, 1e-4)});
      again[s] = 1;
    }
    for (std::size_t s = 0; s < again.size(); ++s) {
      if (!again[s]) continue;
      build(s);
      place(s);
    }
  }
  if (opt.relax_neighbours) relax_neighbours(placed);
  return out;
}

}  // namespace scanmesh::meshing

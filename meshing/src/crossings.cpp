#include "crossings.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace scanmesh::meshing::detail {
namespace {

bool same(const Vec2& a, const Vec2& b) { return (a - b).squaredNorm() < 1e-18; }

double orient(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Whether pieces p0-p1 and q0-q1 (q already moved next to p) cross, touch away from a shared end, or
// overlap from a shared end.
bool pieces_meet(const Vec2& p0, const Vec2& p1, const Vec2& q0, const Vec2& q1) {
  const double scale = std::max((p1 - p0).squaredNorm(), (q1 - q0).squaredNorm());
  if (!(scale > 0)) return same(p0, q0);
  if (same(p0, q0) || same(p0, q1) || same(p1, q0) || same(p1, q1)) {
    const Vec2 o = same(p0, q0) || same(p0, q1) ? p0 : p1;
    const Vec2 a = (same(p0, o) ? p1 : p0) - o, b = (same(q0, o) ? q1 : q0) - o;
    if (same(a, Vec2::Zero()) || same(b, Vec2::Zero())) return false;
    return std::abs(a.x() * b.y() - a.y() * b.x()) <= 1e-9 * a.norm() * b.norm() && a.dot(b) > 0;
  }
  const double eps = 1e-12 * scale;
  const double d1 = orient(p0, p1, q0), d2 = orient(p0, p1, q1);
  const double d3 = orient(q0, q1, p0), d4 = orient(q0, q1, p1);
  if (((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) &&
      ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps)))
    return true;
  // An end point on (or within a hair of) the other piece.
  auto near = [&](const Vec2& x, const Vec2& a, const Vec2& b) {
    const Vec2 d = b - a;
    const double t = std::clamp((x - a).dot(d) / std::max(d.squaredNorm(), 1e-300), 0.0, 1.0);
    return (a + t * d - x).squaredNorm() <= 1e-12 * scale;
  };
  return near(q0, p0, p1) || near(q1, p0, p1) || near(p0, q0, q1) || near(p1, q0, q1);
}

}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> crossing_pieces(
    const std::vector<std::vector<Vec2>>& polylines, int n_angle,
    const std::vector<std::vector<Vec2>>* reference, int reference_period) {
  struct Piece {
    std::size_t line, index;
    Vec2 a, b;  // a.x in [0, n_angle)
  };
  // The turn from piece q to piece p around their shared end `o` (an end of both, in this chart) in the
  // reference chart, with u differences taken the short way round when it is periodic: its sign.
  auto ref_point = [&](const Piece& x, bool end) {
    return (*reference)[x.line][end ? x.index + 1 : x.index];
  };
  auto ref_delta = [&](const Vec2& from, const Vec2& to) {
    Vec2 d = to - from;
    if (reference_period > 0) d.x() -= std::round(d.x() / reference_period) * reference_period;
    return d;
  };
  auto turns_apart = [&](const Piece& p, const Piece& q, const Vec2& qa, const Vec2& qb) {
    if (reference == nullptr) return false;
    const bool p_at_a = same(p.a, qa) || same(p.a, qb);
    const bool q_at_a = same(qa, p_at_a ? p.a : p.b);
    const Vec2 o = p_at_a ? p.a : p.b;
    const Vec2 u = (p_at_a ? p.b : p.a) - o, v = (q_at_a ? qb : qa) - o;
    const Vec2 ro = ref_point(p, !p_at_a);
    const Vec2 ru = ref_delta(ro, ref_point(p, p_at_a)), rv = ref_delta(ro, ref_point(q, q_at_a));
    const double here = u.x() * v.y() - u.y() * v.x(), there = ru.x() * rv.y() - ru.y() * rv.x();
    // Only a spike (the two leave the node to the same side) can hold a triangle that turns over; pieces
    // that continue each other straight through the node only bend.
    return ru.dot(rv) > 0 && here * there < 0 && std::abs(there) > 1e-12 * ru.norm() * rv.norm();
  };
  const bool periodic = n_angle > 0;
  const double period = n_angle;
  std::vector<Piece> pieces;
  for (std::size_t l = 0; l < polylines.size(); ++l) {
    const auto& pts = polylines[l];
    for (std::size_t k = 0; k + 1 < pts.size(); ++k) {
      const Vec2 shift(periodic ? std::floor(pts[k].x() / period) * period : 0.0, 0.0);
      pieces.push_back({l, k, pts[k] - shift, pts[k + 1] - shift});
    }
  }
  // Pieces are bucketed by the cells their bounding boxes cover, widened by a margin beyond the tolerance
  // of pieces_meet (1e-6 of the longer piece's length), so that pieces which only touch within it still
  // share a cell. (A margin of a whole cell made every pair be tested in up to nine cells.)
  constexpr double kCell = 8.0;
  double longest = 0;
  for (const Piece& p : pieces) longest = std::max(longest, (p.b - p.a).norm());
  const double margin = 1e-9 + 2e-6 * longest;
  const long cols = periodic ? std::max(1L, long(std::ceil(period / kCell))) : 0;
  std::unordered_map<long long, std::vector<std::size_t>> buckets;
  std::vector<std::size_t> unbucketed;  // pieces longer than the whole circumference, compared with all
  for (std::size_t c = 0; c < pieces.size(); ++c) {
    const Piece& p = pieces[c];
    const long u0 = long(std::floor((std::min(p.a.x(), p.b.x()) - margin) / kCell));
    const long u1 = long(std::floor((std::max(p.a.x(), p.b.x()) + margin) / kCell));
    const long v0 = long(std::floor((std::min(p.a.y(), p.b.y()) - margin) / kCell));
    const long v1 = long(std::floor((std::max(p.a.y(), p.b.y()) + margin) / kCell));
    if ((periodic && u1 - u0 > cols + 2) || u1 - u0 > 64 || v1 - v0 > 64) {
      unbucketed.push_back(c);
      continue;
    }
    for (long u = u0; u <= u1; ++u) {
      const long bu = periodic ? ((u % cols) + cols) % cols : u;
      for (long v = v0; v <= v1; ++v) buckets[bu * 1'000'000'007LL + v].push_back(c);
    }
  }
  std::vector<char> bad(pieces.size(), 0);
  auto test = [&](std::size_t x, std::size_t y) {
    const Piece& p = pieces[x];
    const Piece& q = pieces[y];
    const double shift = periodic ? std::round((p.a.x() - q.a.x()) / period) * period : 0.0;
    for (double extra : {0.0, period, -period}) {
      if (!periodic && extra != 0.0) continue;
      const Vec2 d(shift + extra, 0.0);
      const Vec2 qa = q.a + d, qb = q.b + d;
      const bool shared = same(p.a, qa) || same(p.a, qb) || same(p.b, qa) || same(p.b, qb);
      if (pieces_meet(p.a, p.b, qa, qb) || (shared && turns_apart(p, q, qa, qb))) {
        bad[x] = bad[y] = 1;
        return;
      }
    }
  };
  for (const auto& [key, list] : buckets) {
    for (std::size_t i = 0; i < list.size(); ++i) {
      for (std::size_t j = i + 1; j < list.size(); ++j) {
        if (!bad[list[i]] || !bad[list[j]]) test(list[i], list[j]);
      }
    }
  }
  for (std::size_t x : unbucketed) {
    for (std::size_t y = 0; y < pieces.size(); ++y) {
      if (y != x) test(x, y);
    }
  }
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t c = 0; c < pieces.size(); ++c) {
    if (bad[c]) out.emplace_back(pieces[c].line, pieces[c].index);
  }
  return out;
}

}  // namespace scanmesh::meshing::detail

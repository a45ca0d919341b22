#include "crossings.hpp"

#include <CGAL/box_intersection_d.h>

#include <algorithm>
#include <cmath>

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
  // Candidate pairs from CGAL's box intersection (a sweep over the pieces' bounding boxes, widened by a
  // margin beyond the tolerance of pieces_meet, 1e-6 of the longer piece's length, so that pieces which
  // only touch within it still overlap). Around the cylinder each box is also offered one period to either
  // side. Fixed cells of index space served where pieces are about a cell long, but in the annulus chart
  // pieces near the top rows are thousands of units long and near the bottom rows a fraction of one, and
  // there every long piece was compared with all the others.
  double longest = 0;
  for (const Piece& p : pieces) longest = std::max(longest, (p.b - p.a).norm());
  const double margin = 1e-9 + 2e-6 * longest;
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 2, std::size_t>;
  auto box_of = [&](const Piece& p, double shift, std::size_t id) {
    double lo[2] = {std::min(p.a.x(), p.b.x()) - margin + shift, std::min(p.a.y(), p.b.y()) - margin};
    double hi[2] = {std::max(p.a.x(), p.b.x()) + margin + shift, std::max(p.a.y(), p.b.y()) + margin};
    return Box(lo, hi, id);
  };
  std::vector<Box> boxes, offered;
  boxes.reserve(pieces.size());
  offered.reserve(pieces.size() * (periodic ? 3 : 1));
  for (std::size_t c = 0; c < pieces.size(); ++c) {
    if (!pieces[c].a.allFinite() || !pieces[c].b.allFinite()) continue;
    boxes.push_back(box_of(pieces[c], 0.0, c));
    for (const double shift : {0.0, period, -period}) {
      if (shift == 0.0 || periodic) offered.push_back(box_of(pieces[c], shift, c));
    }
  }
  CGAL::box_intersection_d(boxes.begin(), boxes.end(), offered.begin(), offered.end(),
                           [&](const Box& x, const Box& y) {
                             if (x.info() != y.info() && (!bad[x.info()] || !bad[y.info()]))
                               test(x.info(), y.info());
                           });
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t c = 0; c < pieces.size(); ++c) {
    if (bad[c]) out.emplace_back(pieces[c].line, pieces[c].index);
  }
  return out;
}

}  // namespace scanmesh::meshing::detail

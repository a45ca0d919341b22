// Line clean-up and snapping, and void contours, for the region decomposition.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "region_internal.hpp"

namespace scanmesh::meshing::detail {
namespace {

// Closest point to p on the piece a-b.
Vec2 closest_on_piece(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return a + t * d;
}

// p shifted by whole turns so that it lies nearest to `near` in u.
Vec2 nearest_copy(const Vec2& p, double near_u, double n) {
  return {p.x() + std::round((near_u - p.x()) / n) * n, p.y()};
}

std::string line_name(const LineSet& set, int i) {
  return fmt::format("line \"{}\"", set.lines[std::size_t(i)].id);
}

// Douglas-Peucker on an open polyline, keeping both ends, where a piece is kept only if `fits` accepts
// it (the void contours' chords must stay on the surface).
template <class Fits>
void simplify(const std::vector<Vec2>& in, std::size_t lo, std::size_t hi, double tol, const Fits& fits,
              std::vector<char>& keep) {
  if (hi <= lo + 1) return;
  double worst = -1.0;
  std::size_t at = lo;
  for (std::size_t i = lo + 1; i < hi; ++i) {
    const double d = (in[i] - closest_on_piece(in[i], in[lo], in[hi])).norm();
    if (d > worst) {
      worst = d;
      at = i;
    }
  }
  if (worst <= tol && fits(in[lo], in[hi])) return;
  if (worst <= tol) at = (lo + hi) / 2;  // close, but across the void: halve it
  keep[at] = 1;
  simplify(in, lo, at, tol, fits, keep);
  simplify(in, at, hi, tol, fits, keep);
}

}  // namespace

std::vector<Polyline> prepare_lines(const LineSet& set, const DecomposeOptions& opt,
                                    std::vector<Diagnostic>& out) {
  const double n = set.n_angle, top = set.n_height - 1;
  std::vector<Polyline> lines;
  for (int i = 0; i < int(set.lines.size()); ++i) {
    const AnimationLine& src = set.lines[std::size_t(i)];
    Polyline pl{i, src.closed, false, {}, 0.0};
    bool outside = false;
    std::size_t dropped = 0;
    for (const Vec2& p : src.points) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || p.y() < 0.0 || p.y() > top) outside = true;
      if (!pl.points.empty() && pl.points.back() == p) {
        ++dropped;
        continue;
      }
      pl.points.push_back(p);
    }
    while (pl.closed && pl.points.size() > 1 && pl.points.back() == pl.points.front()) {
      pl.points.pop_back();
      ++dropped;
    }
    if (outside) {
      out.push_back(
          {Diagnostic::Severity::error,
           Diagnostic::Code::line_outside,
           fmt::format("{} leaves the grid's height range [0, {}] or has a non-finite point; it is ignored",
                       line_name(set, i), top),
           {},
           {},
           {i}});
      continue;
    }
    if (dropped > 0) {
      out.push_back(
          {Diagnostic::Severity::warning,
           Diagnostic::Code::zero_length_piece,
           fmt::format("{} repeats a point {} time{}; the zero-length piece{} dropped", line_name(set, i),
                       dropped, dropped == 1 ? "" : "s", dropped == 1 ? " is" : "s are"),
           {},
           {},
           {i}});
    }
    // A piece more than half a turn long in u from near one side of the seam to near the other: drawn as
    // the short way across it (511 -> 5), it runs the long way round instead, since a line crosses the seam
    // by going on past n_angle (docs/formats.md). Kept as drawn, but said, with the u that crosses. A long
    // piece drawn on purpose (0 -> 300) does not end next to the seam on both sides.
    for (std::size_t k = 0; k + 1 < pl.points.size() || (pl.closed && k + 1 == pl.points.size()); ++k) {
      const Vec2& a = pl.points[k];
      const Vec2& b = pl.points[(k + 1) % pl.points.size()];
      // Both ends within [0, n_angle): a piece that already runs past it is written to cross (a ring's
      // last point is its first plus n_angle).
      const double lo = std::min(a.x(), b.x()), hi = std::max(a.x(), b.x());
      if (lo < 0 || hi >= n || !(hi - lo > 0.5 * n) || lo > 0.125 * n || hi < 0.875 * n) continue;
      const double crossing = b.x() + (b.x() < a.x() ? n : -n);
      out.push_back(
          {Diagnostic::Severity::warning,
           Diagnostic::Code::long_way_round,
           fmt::format("{}: its piece from u = {:g} to u = {:g} (v = {:g}) runs {:g} columns, the long way "
                       "round the scan; to cross the seam there instead, write the second point as "
                       "u = {:g}",
                       line_name(set, i), a.x(), b.x(), b.y(), std::abs(b.x() - a.x()), crossing),
           {},
           {},
           {i}});
      break;
    }
    if (pl.points.size() < (pl.closed ? 3u : 2u)) {
      out.push_back({Diagnostic::Severity::error,
                     Diagnostic::Code::zero_length_piece,
                     fmt::format("{} has no length left once repeated points are dropped; it is ignored",
                                 line_name(set, i)),
                     {},
                     {},
                     {i}});
      continue;
    }
    lines.push_back(std::move(pl));
  }

  // Open line ends: first onto each other, then onto lines, then onto the top and bottom rows.
  struct End {
    std::size_t line;
    bool last;
    Vec2& point(std::vector<Polyline>& ls) const {
      return last ? ls[line].points.back() : ls[line].points.front();
    }
  };
  std::vector<End> ends;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    if (lines[k].closed) continue;
    ends.push_back({k, false});
    ends.push_back({k, true});
  }
  std::vector<char> settled(ends.size(), 0);
  // A ring: an open line whose ends already meet a whole number of turns apart (0 to n_angle along a row).
  // Its ends are joined as drawn, and are neither moved onto another line's end nor a target for one: a
  // ring half a row above another would otherwise be pinched onto it at the seam.
  std::vector<char> ring(ends.size(), 0);
  for (std::size_t e = 0; e + 1 < ends.size(); e += 2) {
    const Vec2& first = ends[e].point(lines);
    const Vec2& last = ends[e + 1].point(lines);
    constexpr double kMeet = 1e-9;  // grid units: a ring written 10.3 to 522.3 meets to rounding
    if (first != last && (nearest_copy(first, last.x(), n) - last).norm() < kMeet) {
      ring[e] = ring[e + 1] = settled[e] = settled[e + 1] = 1;
    }
  }
  auto report = [&](const End& e, const std::string& onto, double dist) {
    out.push_back({Diagnostic::Severity::warning,
                   Diagnostic::Code::snapped_endpoint,
                   fmt::format("{}: its {} end was moved {:.2f} grid units onto {}",
                               line_name(set, lines[e.line].line), e.last ? "last" : "first", dist, onto),
                   {},
                   {},
                   {lines[e.line].line}});
  };
  for (std::size_t a = 0; a < ends.size(); ++a) {
    if (ring[a]) continue;
    for (std::size_t b = a + 1; b < ends.size(); ++b) {
      if (settled[b]) continue;
      // A stroke is closed onto itself only with four points or more: a two-point one would have no length
      // left, and a three-point one (a V) would fold into two coinciding pieces.
      if (ends[a].line == ends[b].line && lines[ends[a].line].points.size() < 4) continue;
      const Vec2 pa = ends[a].point(lines);
      Vec2& pb = ends[b].point(lines);
      const Vec2 target = nearest_copy(pa, pb.x(), n);
      const double d = (target - pb).norm();
      if (d <= opt.snap_tolerance) {
        settled[a] = settled[b] = 1;
        if (d > 0.0) {
          report(ends[b], fmt::format("the end of {}", line_name(set, lines[ends[a].line].line)), d);
          pb = target;
        }
      }
    }
  }
  for (std::size_t e = 0; e < ends.size(); ++e) {
    if (settled[e]) continue;
    Vec2& p = ends[e].point(lines);
    double best = opt.snap_tolerance;
    std::size_t best_line = 0, best_piece = 0;
    Vec2 best_point;
    bool found = false;
    for (std::size_t k = 0; k < lines.size(); ++k) {
      const auto& pts = lines[k].points;
      const std::size_t pieces = lines[k].closed ? pts.size() : pts.size() - 1;
      for (std::size_t q = 0; q < pieces; ++q) {
        // Onto another line only: a stroke's own wiggles near its end (a zig-zag, a spiral, a V) are not a
        // junction, and moving the end onto them folded the stroke onto itself.
        if (k == ends[e].line) continue;
        const Vec2 a = pts[q];
        const Vec2 b = q + 1 < pts.size() ? pts[q + 1] : pts[0] + Vec2(lines[k].closing_shift, 0.0);
        const Vec2 pp = nearest_copy(p, 0.5 * (a.x() + b.x()), n);
        const Vec2 c = closest_on_piece(pp, a, b);
        const double d = (c - pp).norm();
        if (d < best || (d == 0.0 && !found)) {
          best = d;
          best_line = k;
          best_piece = q;
          best_point = nearest_copy(c, p.x(), n);
          found = true;
        }
      }
    }
    if (found) {
      if (best > 0.0) {
        report(ends[e], line_name(set, lines[best_line].line), best);
        // The junction point goes into the other line too, so both hold it exactly.
        // The end is set first: inserting may move the line's points (the end can be on the same line).
        p = best_point;
        auto& pts = lines[best_line].points;
        const Vec2 on = nearest_copy(best_point, pts[best_piece].x(), n);
        if (on != pts[best_piece] && (best_piece + 1 >= pts.size() || on != pts[best_piece + 1])) {
          pts.insert(pts.begin() + long(best_piece) + 1, on);
        }
      }
      continue;
    }
    // To the nearer border, and not at all from one: on a grid of two or three rows both are in reach,
    // and an end on the top row was moved to the bottom one.
    if (p.y() <= 0.0 || p.y() >= top) continue;
    if (p.y() <= opt.snap_tolerance && p.y() <= top - p.y()) {
      report(ends[e], "the bottom row", p.y());
      p.y() = 0.0;
    } else if (p.y() >= top - opt.snap_tolerance) {
      report(ends[e], "the top row", top - p.y());
      p.y() = top;
    }
  }
  // Snapping may have made pieces vanish.
  std::vector<Polyline> kept;
  for (auto& pl : lines) {
    auto last = std::unique(pl.points.begin(), pl.points.end());
    const auto dropped = std::size_t(pl.points.end() - last);
    pl.points.erase(last, pl.points.end());
    if (pl.points.size() < (pl.closed ? 3u : 2u)) {
      out.push_back({Diagnostic::Severity::error,
                     Diagnostic::Code::zero_length_piece,
                     fmt::format("{} has no length left once its ends are snapped; it is ignored",
                                 line_name(set, pl.line)),
                     {},
                     {},
                     {pl.line}});
      continue;
    }
    if (dropped > 0) {
      out.push_back({Diagnostic::Severity::warning,
                     Diagnostic::Code::zero_length_piece,
                     fmt::format("{} lost {} zero-length piece{} when its ends were snapped",
                                 line_name(set, pl.line), dropped, dropped == 1 ? "" : "s"),
                     {},
                     {},
                     {pl.line}});
    }
    kept.push_back(std::move(pl));
  }
  return kept;
}

bool covered_cell(const ScanGrid& grid, int qu, int qv) {
  if (qv < 0 || qv + 1 >= grid.n_height()) return false;
  const double axis = std::min(kAxisRadiusMm, grid.metadata().height_step_mm);
  for (const auto& [du, dv] : {std::pair{0, 0}, std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}}) {
    if (!grid.valid(qu + du, qv + dv) || !(grid.radius(qu + du, qv + dv) >= axis)) return false;
  }
  return true;
}

std::vector<Polyline> void_contours(const ScanGrid& grid, std::size_t min_cells) {
  // The surface is defined on the cells between four valid samples (GridSurface), so the void is traced
  // on those cells (covered_cell) ("quads": quad (qu, qv) spans samples qu..qu+1, qv..qv+1), and its contour
  // runs along samples, where the surface is still defined. A valid sample on no valid quad (a ribbon one
  // sample wide) is void.
  const int na = grid.n_angle(), nq = grid.n_height() - 1;  // quad rows
  if (nq < 1) return {};
  auto qindex = [&](int qu, int qv) {
    return std::size_t(qv) * std::size_t(na) + std::size_t(grid.wrap_u(qu));
  };
  std::vector<char> defined(std::size_t(na) * std::size_t(nq), 0);
  for (int qv = 0; qv < nq; ++qv) {
    for (int qu = 0; qu < na; ++qu) {
      defined[qindex(qu, qv)] = covered_cell(grid, qu, qv);
    }
  }
  // Traced as void: the undefined quads, plus one quad at each sample where defined quads meet only at a
  // corner, so that no contour passes a sample twice (its nodes would coincide).
  std::vector<char> open(defined);
  for (bool again = true; again;) {
    again = false;
    for (int v = 1; v < nq; ++v) {
      for (int u = 0; u < na; ++u) {
        const char a = open[qindex(u - 1, v - 1)], b = open[qindex(u, v - 1)], c = open[qindex(u - 1, v)],
                   d = open[qindex(u, v)];
        if (a == d && b == c && a != b) {
          open[a ? qindex(u - 1, v - 1) : qindex(u, v - 1)] = 0;
          again = true;
        }
      }
    }
  }
  std::vector<int> comp(open.size(), -1);
  std::vector<std::size_t> sizes;
  std::vector<std::size_t> stack;
  for (std::size_t start = 0; start < comp.size(); ++start) {
    if (open[start] != 0 || comp[start] >= 0) continue;
    const int id = int(sizes.size());
    std::size_t count = 0;
    stack.push_back(start);
    comp[start] = id;
    while (!stack.empty()) {
      const std::size_t c = stack.back();
      stack.pop_back();
      ++count;
      const int iu = int(c % std::size_t(na)), iv = int(c / std::size_t(na));
      const int nu[4] = {iu + 1, iu - 1, iu, iu};
      const int nv[4] = {iv, iv, iv + 1, iv - 1};
      for (int k = 0; k < 4; ++k) {
        if (nv[k] < 0 || nv[k] >= nq) continue;
        const std::size_t d = qindex(nu[k], nv[k]);
        if (open[d] == 0 && comp[d] < 0) {
          comp[d] = id;
          stack.push_back(d);
        }
      }
    }
    sizes.push_back(count);
  }
  auto in = [&](int id, int iu, int iv) { return iv >= 0 && iv < nq && comp[qindex(iu, iv)] == id; };
  // Whether the piece a-b stays on the surface: every point of it on or in a defined quad.
  auto on_surface = [&](const Vec2& a, const Vec2& b) {
    const int n = std::max(1, int(std::ceil((b - a).norm() * 8.0)));
    for (int k = 1; k < n; ++k) {
      const Vec2 q = a + (b - a) * (double(k) / n);
      const int qu = int(std::floor(q.x())), qv = std::min(int(std::floor(q.y())), nq - 1);
      const bool on_u = q.x() == std::floor(q.x()), on_v = q.y() == std::floor(q.y());
      bool ok = qv >= 0 && defined[qindex(qu, qv)] != 0;
      ok = ok || (on_u && qv >= 0 && defined[qindex(qu - 1, qv)] != 0);
      ok = ok || (on_v && qv >= 1 && defined[qindex(qu, qv - 1)] != 0);
      ok = ok || (on_u && on_v && qv >= 1 && defined[qindex(qu - 1, qv - 1)] != 0);
      if (!ok) return false;
    }
    return true;
  };
  std::vector<Polyline> contours;
  for (int id = 0; id < int(sizes.size()); ++id) {
    if (sizes[std::size_t(id)] < min_cells) continue;
    // Crack edges between the area's quads and the rest, the area on the left. Corner (cu, cv) is the
    // sample (cu, cv); cu is periodic.
    std::multimap<std::pair<int, int>, std::pair<int, int>> cracks;
    for (int iv = 0; iv < nq; ++iv) {
      for (int iu = 0; iu < na; ++iu) {
        if (!in(id, iu, iv)) continue;
        const int u1 = (iu + 1) % na;
        if (!in(id, iu, iv - 1)) cracks.insert({{iu, iv}, {u1, iv}});
        if (!in(id, iu + 1, iv)) cracks.insert({{u1, iv}, {u1, iv + 1}});
        if (!in(id, iu, iv + 1)) cracks.insert({{u1, iv + 1}, {iu, iv + 1}});
        if (!in(id, iu - 1, iv)) cracks.insert({{iu, iv + 1}, {iu, iv}});
      }
    }
    while (!cracks.empty()) {
      std::vector<Vec2> loop;
      auto it = cracks.begin();
      const auto first = it->first;
      std::pair<int, int> at = first, dir{0, 0};
      double u = first.first;
      for (;;) {
        // Among the cracks leaving this corner, turn left first.
        auto [lo, hi] = cracks.equal_range(at);
        if (lo == hi) break;
        auto pick = lo;
        if (std::next(lo) != hi) {
          for (auto c = lo; c != hi; ++c) {
            int du = c->second.first - at.first;
            if (du > 1) du -= na;
            if (du < -1) du += na;
            const int dv = c->second.second - at.second;
            if (dir.first * dv - dir.second * du > 0) pick = c;  // a left turn
          }
        }
        int du = pick->second.first - at.first;
        if (du > 1) du -= na;
        if (du < -1) du += na;
        dir = {du, pick->second.second - at.second};
        loop.emplace_back(u, double(at.second));
        u += du;
        at = pick->second;
        cracks.erase(pick);
        if (at == first) break;
      }
      if (loop.size() < 3) continue;
      const bool on_border =
          std::all_of(loop.begin(), loop.end(), [&](const Vec2& p) { return p.y() == 0.0; }) ||
          std::all_of(loop.begin(), loop.end(), [&](const Vec2& p) { return p.y() == nq; });
      if (on_border) continue;
      const double shift = (u - first.first);  // whole turns travelled: 0 or +-n_angle
      // Simplify: split the loop at its first point and the point farthest from it. Chords never cut
      // into the void, so the contour stays on the surface.
      std::size_t far = 0;
      for (std::size_t i = 0; i < loop.size(); ++i) {
        if ((loop[i] - loop[0]).norm() > (loop[far] - loop[0]).norm()) far = i;
      }
      std::vector<Vec2> closed = loop;
      closed.push_back(loop[0] + Vec2(shift, 0.0));
      std::vector<char> keep(closed.size(), 0);
      keep[0] = keep[far] = keep.back() = 1;
      simplify(closed, 0, far, 0.75, on_surface, keep);
      simplify(closed, far, closed.size() - 1, 0.75, on_surface, keep);
      Polyline pl{-1, true, true, {}, shift};
      for (std::size_t i = 0; i + 1 < closed.size(); ++i) {
        if (keep[i]) pl.points.push_back(closed[i]);
      }
      if (pl.points.size() >= 3 || (shift != 0.0 && pl.points.size() >= 2)) contours.push_back(std::move(pl));
    }
  }
  return contours;
}

double choose_cut(const std::vector<Polyline>& lines, double n_angle, double pixel) {
  for (int k = 0; k < 1000; ++k) {
    const double cut =
        std::round(std::fmod(0.3183098861837907 + 0.6180339887498949 * k, 1.0) / pixel) * pixel;
    bool clear = true;
    for (const auto& l : lines) {
      for (const Vec2& p : l.points) {
        const double r = std::fmod(std::fmod(p.x() - cut, n_angle) + n_angle, n_angle);
        if (r < pixel || r > n_angle - pixel) {
          clear = false;
          break;
        }
      }
      if (!clear) break;
    }
    if (clear) return cut;
  }
  // Vertices on every candidate: a cut they touch still works exactly, only less evenly snapped.
  return std::round((0.5 * (1.0 + std::sqrt(5.0)) - 1.0) / pixel) * pixel;
}

}  // namespace scanmesh::meshing::detail

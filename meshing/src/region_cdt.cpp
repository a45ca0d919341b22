#include "region_cdt.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace scanmesh::meshing {

Chart chart_for(const RegionMap& map, const Region& reg, const std::vector<LocalNode>& nodes,
                const std::vector<std::array<int, 2>>& chords, double stretch) {
  const double period = map.n_angle;
  Chart annulus(map.n_angle, map.n_height, stretch);  // not const: returned by move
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

double median_u_step(const std::vector<std::pair<int, int>>& cells, const SampleCache& cache) {
  std::vector<double> steps;
  for (const auto& [column, row] : cells) {
    const double d = cache.distance(column, row, column + 1, row);
    if (d > 0 && std::isfinite(d)) steps.push_back(d);
  }
  if (steps.empty()) return 0;
  std::nth_element(steps.begin(), steps.begin() + std::ptrdiff_t(steps.size() / 2), steps.end());
  return steps[steps.size() / 2];
}

GridBox chart_box(const RegionMap& map, const Chart& chart, const std::vector<LocalNode>& nodes) {
  GridBox box;
  double ulo = HUGE_VAL, uhi = -HUGE_VAL, vlo = HUGE_VAL, vhi = -HUGE_VAL;
  for (const LocalNode& n : nodes) {
    const double u = chart.unwrapped_u(n.uv.x());
    ulo = std::min(ulo, u);
    uhi = std::max(uhi, u);
    vlo = std::min(vlo, n.uv.y());
    vhi = std::max(vhi, n.uv.y());
  }
  constexpr int kMargin = 2;
  const int period = map.n_angle;
  if (chart.annulus) {
    box.i0 = 0;
    box.w = period;
  } else {
    box.i0 = int(std::floor(ulo)) - kMargin;
    box.w = std::min(int(std::ceil(uhi)) + kMargin - box.i0, period + 2 * kMargin);
  }
  box.j0 = std::max(0, int(std::floor(vlo)) - kMargin);
  const int last_row = std::min(map.n_height - 1, int(std::ceil(vhi)) + kMargin);
  box.h = std::max(1, last_row - box.j0);
  if (box.j0 + box.h > map.n_height - 1) box.j0 = std::max(0, map.n_height - 1 - box.h);
  box.mid_row = std::clamp(int(std::lround(0.5 * (vlo + vhi))) - box.j0, 0, box.h);
  return box;
}

// The squared log anisotropy of the map from the surface triangle (p0, p1, p2) to the chart triangle
// (c0, c1, c2): the log of the ratio of its singular values, squared; 0 where either is degenerate.
double anisotropy2(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec2& c0, const Vec2& c1,
                   const Vec2& c2) {
  const Vec3 e1 = p1 - p0, e2 = p2 - p0;
  const double l1 = e1.norm();
  const double area2 = e1.cross(e2).norm();
  if (!(l1 > 0) || !(area2 > 1e-12 * l1 * l1)) return 0.0;
  const double x2 = e2.dot(e1) / l1, y2 = area2 / l1;  // p2 in the triangle's own frame; p1 at (l1, 0)
  Eigen::Matrix2d local, mapped;
  local << l1, x2, 0.0, y2;
  mapped << (c1 - c0).x(), (c2 - c0).x(), (c1 - c0).y(), (c2 - c0).y();
  const Eigen::Matrix2d j = mapped * local.inverse();
  // Singular values of a 2 x 2 matrix from its Frobenius norm and determinant.
  const double f2 = j.squaredNorm(), det = std::abs(j.determinant());
  if (!(det > 0)) return 0.0;
  const double root = std::sqrt(std::max(0.0, f2 * f2 - 4 * det * det));
  const double s1 = std::sqrt(0.5 * (f2 + root)), s2 = det / s1;
  const double l = std::log(s1 / s2);
  return l * l;
}

double plain_chart_shape(const std::vector<std::pair<int, int>>& cells, const SampleCache& cache,
                         double stretch) {
  double sum = 0;
  std::size_t counted = 0;
  const Vec2 f00(0, 0), f10(1, 0), f01(0, stretch), f11(1, stretch);
  for (const auto& [column, row] : cells) {
    if (row + 1 >= cache.n_height()) continue;
    const Vec3* p00 = cache.position(column, row);
    const Vec3* p10 = cache.position(column + 1, row);
    const Vec3* p01 = cache.position(column, row + 1);
    const Vec3* p11 = cache.position(column + 1, row + 1);
    if (p00 == nullptr || p10 == nullptr || p01 == nullptr || p11 == nullptr) continue;
    sum += anisotropy2(*p00, *p10, *p11, f00, f10, f11) + anisotropy2(*p00, *p11, *p01, f00, f11, f01);
    counted += 2;
  }
  return counted == 0 ? 0.0 : sum / double(counted);
}

std::shared_ptr<const ArcGrid> arc_grid_for(const RegionMap& map, const Region& reg, const SampleCache& cache,
                                            const Chart& chart, const std::vector<LocalNode>& nodes) {
  if (nodes.empty()) return nullptr;
  // The u step unit: the median over a spread of the region's cells of the 3D distance to the next column.
  const std::vector<std::pair<int, int>> cells = region_cell_spread(map, reg);
  const double unit = median_u_step(cells, cache);
  if (!(unit > 0)) return nullptr;
  auto grid = std::make_shared<ArcGrid>();
  const GridBox box = chart_box(map, chart, nodes);
  grid->i0 = box.i0;
  grid->w = box.w;
  grid->j0 = box.j0;
  grid->h = box.h;
  grid->v.resize(std::size_t(grid->w + 1) * std::size_t(grid->h + 1));
  for (int i = 0; i <= grid->w; ++i) {
    double v = chart.stretch * grid->j0;
    for (int j = 0; j <= grid->h; ++j) {
      if (j > 0) v += cache.distance(grid->i0 + i, grid->j0 + j - 1, grid->i0 + i, grid->j0 + j) / unit;
      grid->v[std::size_t(j) * std::size_t(grid->w + 1) + std::size_t(i)] = v;
    }
  }
  // The annulus's unit circle in the middle of the region's rows, on the mean column.
  double mid = 0;
  const int jm = box.mid_row;
  for (int i = 0; i <= grid->w; ++i)
    mid += grid->v[std::size_t(jm) * std::size_t(grid->w + 1) + std::size_t(i)];
  grid->centre = mid / double(grid->w + 1);
  // The chart the region gets is the one nearer the surface: over the same cells, the mean squared log
  // ratio of chart length to surface length (both in u steps) of each cell's four edges and diagonals.
  // The arc chart follows a ledge that runs along the rows (under a jaw, round a neck); where a ledge or a
  // cavity's rim crosses the columns at a slant (a chin's round underside, a mouth), it shears the cells
  // and the plain chart is nearer. And it must not distort the cells' shapes more: the mean squared log
  // of the ratio of the singular values of the map from each cell's two triangles on the surface to the
  // chart. Where a ledge ends part way round (a fin's or a blade's ends), the arc chart shifts the columns
  // beyond it against their neighbours by the ledge's depth: lengths across the fins' walls come out right,
  // but every cell beside the shift is sheared, the empty circles of the chart there are nothing like the
  // surface's, and the front's triangles spanned the cylinder between fins (80 mm from the scan).
  double plain = 0, arc = 0, plain_shape = 0, arc_shape = 0;
  std::size_t counted = 0;
  for (const auto& [column, row] : cells) {
    const int i = int(std::lround(chart.unwrapped_u(column))) - grid->i0, j = row - grid->j0;
    if (i < 0 || i + 1 > grid->w || j < 0 || j + 1 > grid->h) continue;
    const auto v = [&](int a, int b) {
      return grid->v[std::size_t(j + b) * std::size_t(grid->w + 1) + std::size_t(i + a)];
    };
    const std::array<double, 4> surface{cache.distance(column, row, column + 1, row) / unit,
                                        cache.distance(column, row, column, row + 1) / unit,
                                        cache.distance(column, row, column + 1, row + 1) / unit,
                                        cache.distance(column + 1, row, column, row + 1) / unit};
    const double s = chart.stretch;
    const std::array<double, 4> flat{1.0, s, std::hypot(1.0, s), std::hypot(1.0, s)};
    const std::array<double, 4> arced{std::hypot(1.0, v(1, 0) - v(0, 0)), v(0, 1) - v(0, 0),
                                      std::hypot(1.0, v(1, 1) - v(0, 0)), std::hypot(1.0, v(0, 1) - v(1, 0))};
    for (std::size_t k = 0; k < 4; ++k) {
      const double lp = std::log(flat[k] / surface[k]), la = std::log(arced[k] / surface[k]);
      plain += lp * lp;
      arc += la * la;
    }
    const Vec3* p00 = cache.position(column, row);
    const Vec3* p10 = cache.position(column + 1, row);
    const Vec3* p01 = cache.position(column, row + 1);
    const Vec3* p11 = cache.position(column + 1, row + 1);
    if (p00 != nullptr && p10 != nullptr && p01 != nullptr && p11 != nullptr) {
      const Vec2 f00(0, 0), f10(1, 0), f01(0, s), f11(1, s);
      const Vec2 a00(0, v(0, 0)), a10(1, v(1, 0)), a01(0, v(0, 1)), a11(1, v(1, 1));
      plain_shape +=
          anisotropy2(*p00, *p10, *p11, f00, f10, f11) + anisotropy2(*p00, *p11, *p01, f00, f11, f01);
      arc_shape +=
          anisotropy2(*p00, *p10, *p11, a00, a10, a11) + anisotropy2(*p00, *p11, *p01, a00, a11, a01);
    }
    ++counted;
  }
  if (counted == 0 || !(arc < plain) || !(arc_shape <= plain_shape)) return nullptr;
  return grid;
}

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

}  // namespace scanmesh::meshing

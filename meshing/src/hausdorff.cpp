// Approximation error and line conformance (DESIGN.md 4.3): sampled distances between the mesh, the surface
// and the sketched curves. No spatial index is needed: every sample knows which triangle (or which chain)
// it belongs to, so the cost is O(samples).
#include <fmt/format.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"
#include "scanmesh/base/progress.hpp"
#include "scanmesh/meshing/quality.hpp"

namespace scanmesh::meshing {
namespace {

/// Max and sum of squares of one direction, summed from the triangles' own (add_to below).
struct Accumulator {
  double max = 0, sum2 = 0;
  std::size_t n = 0;
  double rms() const { return n > 0 ? std::sqrt(sum2 / double(n)) : 0.0; }
};

struct ErrorAccumulator {
  Accumulator to_surface, to_mesh;
  ApproximationError result(double spacing) const {
    ApproximationError e;
    e.mesh_to_surface_max_mm = to_surface.max;
    e.mesh_to_surface_rms_mm = to_surface.rms();
    e.surface_to_mesh_max_mm = to_mesh.max;
    e.surface_to_mesh_rms_mm = to_mesh.rms();
    e.hausdorff_mm = std::max(e.mesh_to_surface_max_mm, e.surface_to_mesh_max_mm);
    e.samples = to_surface.n + to_mesh.n;
    e.mesh_to_surface_samples = to_surface.n;
    e.surface_to_mesh_samples = to_mesh.n;
    e.spacing_mm = spacing;
    return e;
  }
};

void check_mesh(const TriangleMesh& mesh, double spacing_mm, const char* what) {
  if (!(spacing_mm > 0.0) || !std::isfinite(spacing_mm)) {
    throw ArgumentError(fmt::format("{}: the sample spacing must be > 0 mm, got {}", what, spacing_mm));
  }
  mesh.validate(what);
}

/// Subdivisions of a triangle's barycentric grid: even (so edge midpoints are samples), at least 2.
int subdivisions(const std::array<Vec3, 3>& p, double spacing) {
  const double longest = std::max({(p[1] - p[0]).norm(), (p[2] - p[1]).norm(), (p[0] - p[2]).norm()});
  const double n = std::ceil(longest / spacing);
  const int k = std::isfinite(n) ? int(std::clamp(n, 2.0, 1000.0)) : 2;
  return k + (k % 2);
}

std::size_t samples_of(int k) { return std::size_t(k + 1) * std::size_t(k + 2) / 2 + 1; }

/// Calls f(a, b, c) for every barycentric sample of a k-grid, and the centroid.
template <class F>
void for_each_sample(int k, F&& f) {
  for (int i = 0; i <= k; ++i) {
    for (int j = 0; i + j <= k; ++j) {
      const double a = double(i) / k, b = double(j) / k;
      f(a, b, 1.0 - a - b);
    }
  }
  f(1.0 / 3, 1.0 / 3, 1.0 / 3);
}

/// The point of triangle (a, b, c) closest to p (by Voronoi regions, Ericson 5.1.5), as the weights (v, w)
/// of b and c: the point is a + v (b - a) + w (c - a).
Vec2 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {0, 0};
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return {d1 / (d1 - d3), 0};
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return {0, d2 / (d2 - d6)};
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {1 - w, w};
  }
  const double sum = va + vb + vc;
  if (!(std::abs(sum) > 0)) {  // degenerate: the nearest corner
    const double na = ap.norm(), nb = bp.norm(), nc = cp.norm();
    return na <= nb && na <= nc ? Vec2(0, 0) : (nb <= nc ? Vec2(1, 0) : Vec2(0, 1));
  }
  return {vb / sum, vc / sum};
}

/// Gauss-Newton steps from parameter q towards the surface point closest to p; the smaller of `best` and
/// every distance to a surface point met on the way. `first`, when given, is the surface's tangents at q,
/// which the caller has computed anyway.
double closest_from(const Surface& surface, const Vec3& p, Vec2 q, double best,
                    const std::optional<SurfaceTangents>& first = std::nullopt) {
  constexpr int kSteps = 5;
  constexpr double kMaxStep = 4.0;      // index units per step, so a step cannot jump across the object
  constexpr double kConverged2 = 1e-6;  // mm^2
  for (int step = 0; step < kSteps; ++step) {
    const auto sp = step == 0 && first ? first : surface.tangents(q.x(), q.y());
    if (!sp) break;
    const Vec3 d = p - sp->position;
    best = std::min(best, d.norm());
    const double E = sp->du.dot(sp->du), F = sp->du.dot(sp->dv), G = sp->dv.dot(sp->dv);
    const double det = E * G - F * F;
    if (!(det > 0)) break;
    const double a = d.dot(sp->du), b = d.dot(sp->dv);
    Vec2 delta((G * a - F * b) / det, (E * b - F * a) / det);
    const double len = delta.norm();
    if (!std::isfinite(len)) break;
    if (len > kMaxStep) delta *= kMaxStep / len;
    // Converged once the step would move the point by less than a micrometre on the tangent plane: the
    // point reached is then no more than that nearer than the one just measured, so it is not evaluated.
    const double moved2 =
        E * delta.x() * delta.x() + 2 * F * delta.x() * delta.y() + G * delta.y() * delta.y();
    if (moved2 < kConverged2) return best;
    q += delta;
  }
  if (const auto last = surface.position(q.x(), q.y())) best = std::min(best, (p - *last).norm());
  return best;
}

}  // namespace

double distance_to_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec2 w = closest_on_triangle(p, a, b, c);
  return (p - (a + w.x() * (b - a) + w.y() * (c - a))).norm();
}

std::optional<double> distance_to_surface(const Surface& surface, const Vec3& p) {
  // The radial offset (Surface::radial_offset), with the parameter kept as the search's start.
  const Vec2 q = surface.parameter_of(p);
  const auto radial = surface.position(q.x(), q.y());
  if (!radial) return std::nullopt;
  return closest_from(surface, p, q,
                      std::abs(std::hypot(p.x(), p.y()) - std::hypot(radial->x(), radial->y())));
}

namespace {

std::size_t sample_count(const TriangleMesh& mesh, int region, double spacing) {
  std::size_t total = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (region >= 0 && mesh.triangle_region[t] != region) continue;
    const auto& tri = mesh.triangles[t];
    const std::array<Vec3, 3> p{mesh.xyz[std::size_t(tri[0])], mesh.xyz[std::size_t(tri[1])],
                                mesh.xyz[std::size_t(tri[2])]};
    total += 2 * samples_of(subdivisions(p, spacing));
  }
  return total;
}

// A triangle of the ring a surface sample is measured against, with the ball that holds it.
struct RingTriangle {
  std::array<Vec3, 3> p;
  int id;
  Vec3 centre;
  double radius;
  RingTriangle(const std::array<Vec3, 3>& corners, int triangle)
      : p(corners), id(triangle), centre((corners[0] + corners[1] + corners[2]) / 3.0) {
    radius = std::max({(p[0] - centre).norm(), (p[1] - centre).norm(), (p[2] - centre).norm()});
  }
  // True when every point of the triangle is farther from q than `best` (with a margin for rounding, so
  // a triangle that could tie is still measured): the minimum is the same without it.
  bool cannot_beat(const Vec3& q, double best) const {
    return (q - centre).norm() - radius > best * (1.0 + 1e-9) + 1e-9;
  }
};

// The surface around one mesh triangle as the scan's cells see it: the surface points at the whole (u, v)
// of a window over the triangle's (u, v) box and a margin, each cell as its two planar triangles with the
// ball that holds them. The cell triangle nearest a point gives the (u, v) where Gauss-Newton starts
// towards the closest surface point; every distance taken is to a true surface point, so it never
// understates. It is what finds the closest surface point where a triangle spans an occluded step or a
// cavity: there the radial ray and the search from it stop on the wrong side of the step, several times
// too far (27.8 mm against at most 7.1 mm on the worst triangle of the head's nose).
class SurfaceWindow {
 public:
  // The window is built only for triangles whose box holds at most this many cells; a larger triangle
  // keeps the radial and Gauss-Newton distance.
  static constexpr int kMaxCells = 4096;
  static constexpr int kMargin = 2;  // cells around the triangle's (u, v) box

  // Builds the window over (u, v) box [u0, u1] x [v0, v1] (u unwrapped). False when it is too large.
  bool build(const Surface& surface, double u0, double u1, double v0, double v1) {
    cells_.clear();
    surface_ = &surface;
    const double vmin = surface.v_min(), vmax = surface.v_max();
    const int i0 = int(std::floor(u0)) - kMargin, i1 = int(std::ceil(u1)) + kMargin;
    const int j0 = int(std::max(std::floor(vmin), std::floor(v0) - kMargin));
    const int j1 = int(std::min(std::ceil(vmax), std::ceil(v1) + kMargin));
    const int w = i1 - i0, h = j1 - j0;
    if (w <= 0 || h <= 0 || double(w) * double(h) > kMaxCells) return false;
    const double period = surface.period_u();
    points_.assign(std::size_t(w + 1) * std::size_t(h + 1), std::nullopt);
    for (int j = 0; j <= h; ++j) {
      for (int i = 0; i <= w; ++i) {
        double u = std::fmod(double(i0 + i), period);
        if (u < 0) u += period;
        points_[std::size_t(j) * std::size_t(w + 1) + std::size_t(i)] =
            surface.position(u, std::min(vmax, double(j0 + j)));
      }
    }
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const auto& p00 = points_[std::size_t(j) * std::size_t(w + 1) + std::size_t(i)];
        const auto& p10 = points_[std::size_t(j) * std::size_t(w + 1) + std::size_t(i + 1)];
        const auto& p01 = points_[std::size_t(j + 1) * std::size_t(w + 1) + std::size_t(i)];
        const auto& p11 = points_[std::size_t(j + 1) * std::size_t(w + 1) + std::size_t(i + 1)];
        if (!p00 || !p10 || !p01 || !p11) continue;
        Cell c{{*p00, *p10, *p11, *p01}, Vec2(double(i0 + i), double(j0 + j)), Vec3::Zero(), 0};
        c.centre = 0.25 * (c.p[0] + c.p[1] + c.p[2] + c.p[3]);
        for (const Vec3& q : c.p) c.radius = std::max(c.radius, (q - c.centre).norm());
        cells_.push_back(c);
      }
    }
    return true;
  }

  // The smaller of `best` and the distance from p to the surface found from the nearest cell triangles:
  // Gauss-Newton starts at the closest point of each of the kStarts nearest, since on a cell twisted by a
  // step the planar triangles and the surface part ways and the nearest alone can lead it off.
  double distance(const Vec3& p, double best) const {
    static constexpr std::size_t kStarts = 3;
    std::array<std::pair<double, Vec2>, kStarts> starts;
    starts.fill({best, Vec2::Zero()});
    for (const Cell& c : cells_) {
      if ((p - c.centre).norm() - c.radius >= starts.back().first) continue;
      // Triangles (p00, p10, p11) and (p00, p11, p01), their (u, v) the cell's corners likewise.
      const Vec2 w1 = closest_on_triangle(p, c.p[0], c.p[1], c.p[2]);
      const Vec2 w2 = closest_on_triangle(p, c.p[0], c.p[2], c.p[3]);
      const double d1 = (p - (c.p[0] + w1.x() * (c.p[1] - c.p[0]) + w1.y() * (c.p[2] - c.p[0]))).norm();
      const double d2 = (p - (c.p[0] + w2.x() * (c.p[2] - c.p[0]) + w2.y() * (c.p[3] - c.p[0]))).norm();
      const double d = std::min(d1, d2);
      if (d >= starts.back().first) continue;
      starts.back() = {
          d, d1 <= d2 ? c.corner + Vec2(w1.x() + w1.y(), w1.y()) : c.corner + Vec2(w2.x(), w2.x() + w2.y())};
      std::sort(starts.begin(), starts.end(), [](const auto& l, const auto& r) { return l.first < r.first; });
    }
    const double period = surface_->period_u();
    for (const auto& [d, start] : starts) {
      if (!(d < best)) break;  // no nearer than what is found already
      double u = std::fmod(start.x(), period);
      if (u < 0) u += period;
      best = closest_from(*surface_, p, Vec2(u, start.y()), best);
    }
    return best;
  }

 private:
  struct Cell {
    std::array<Vec3, 4> p;  // (i, j), (i+1, j), (i+1, j+1), (i, j+1)
    Vec2 corner;            // (i, j), u unwrapped
    Vec3 centre;
    double radius;
  };
  const Surface* surface_ = nullptr;
  std::vector<std::optional<Vec3>> points_;
  std::vector<Cell> cells_;
};

// Above this distance (mm) from the surface, as the radial ray and Gauss-Newton measure it, a mesh sample
// is also measured against the surface window of its triangle. Below it the cheaper bound is kept: it
// still never understates, and searching every sample would cost the head's default mesh about a fifth
// more time for distances that no bound the head uses (0.2 mm and up) depends on.
constexpr double kWindowSearchAbove_mm = 0.15;

void add_to(TriangleError& e, bool to_surface, double d) {
  if (to_surface) {
    e.to_surface_max = std::max(e.to_surface_max, d);
    e.to_surface_sum2 += d * d;
    ++e.to_surface_n;
  } else {
    e.to_mesh_max = std::max(e.to_mesh_max, d);
    e.to_mesh_sum2 += d * d;
    ++e.to_mesh_n;
  }
}

// Samples the triangles `ids` of the mesh at `spacing`: one TriangleError per id, in id order. The
// triangles are shared out over the machine's cores in fixed chunks; each triangle's samples are summed
// in one order by one thread, so the result does not depend on the number of threads.
std::vector<TriangleError> sample_triangles(const TriangleMesh& mesh, const Surface& surface,
                                            const std::vector<std::size_t>& ids, double spacing,
                                            Progress* progress, unsigned threads = 0) {
  auto corners = [&](std::size_t t) {
    const auto& tri = mesh.triangles[t];
    return std::array<Vec3, 3>{mesh.xyz[std::size_t(tri[0])], mesh.xyz[std::size_t(tri[1])],
                               mesh.xyz[std::size_t(tri[2])]};
  };
  // Triangles at each node: a surface point of one (u, v) triangle may lie over a neighbour in 3D (the
  // map from (u, v) to the surface is not affine), so it is measured against the covering triangle's ring.
  std::vector<std::vector<int>> node_triangles(mesh.xyz.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (const int n : mesh.triangles[t]) node_triangles[std::size_t(n)].push_back(int(t));
  }
  std::vector<TriangleError> out(ids.size());
  auto sample_range = [&](std::size_t begin, std::size_t end) {
    std::vector<RingTriangle> ring;
    SurfaceWindow window;
    std::vector<std::pair<double, Vec3>> far;  // a triangle's samples over kWindowSearchAbove_mm
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t t = ids[i];
      const auto p = corners(t);
      if (!p[0].allFinite() || !p[1].allFinite() || !p[2].allFinite()) continue;
      const auto& tri = mesh.triangles[t];
      const Vec2 q0 = mesh.uv[std::size_t(tri[0])];
      const Vec2 q1 = mesh.uv_near(tri[1], q0.x()), q2 = mesh.uv_near(tri[2], q0.x());
      const int k = subdivisions(p, spacing);
      // The triangle itself first (usually the nearest, so the bound below skips most of the others),
      // then each neighbour once.
      ring.clear();
      ring.push_back(RingTriangle(p, int(t)));
      for (const int n : tri) {
        for (const int other : node_triangles[std::size_t(n)]) {
          if (std::any_of(ring.begin(), ring.end(), [&](const RingTriangle& r) { return r.id == other; }))
            continue;
          const auto q = corners(std::size_t(other));
          if (q[0].allFinite() && q[1].allFinite() && q[2].allFinite()) ring.emplace_back(q, other);
        }
      }
      TriangleError& e = out[i];
      // Mesh -> surface: Gauss-Newton from each sample's own (u, v), whose surface point is the first
      // candidate; where that is still far, from the radial ray's foot too. The samples still far are
      // measured against the triangle's surface window farthest first, and only while they could raise the
      // triangle's largest distance: the rest keep their bound, which never understates.
      far.clear();
      for_each_sample(k, [&](double a, double b, double c) {
        const Vec3 x = a * p[0] + b * p[1] + c * p[2];
        const Vec2 q = a * q0 + b * q1 + c * q2;
        const auto at = surface.tangents(q.x(), q.y());
        const std::optional<Vec3> on = at ? std::optional<Vec3>(at->position) : std::nullopt;
        std::optional<double> d;
        if (on) d = closest_from(surface, x, q, (x - *on).norm(), at);
        if (!d || *d > kWindowSearchAbove_mm) {
          if (const auto radial = distance_to_surface(surface, x)) d = d ? std::min(*d, *radial) : *radial;
        }
        if (d && *d > kWindowSearchAbove_mm) {
          far.emplace_back(*d, x);
        } else if (d) {
          add_to(e, true, *d);
        }
        if (on) {
          double to_mesh = std::numeric_limits<double>::infinity();
          for (const RingTriangle& r : ring) {
            if (r.cannot_beat(*on, to_mesh)) continue;
            to_mesh = std::min(to_mesh, distance_to_triangle(*on, r.p[0], r.p[1], r.p[2]));
          }
          add_to(e, false, to_mesh);
        }
      });
      std::stable_sort(far.begin(), far.end(),
                       [](const auto& l, const auto& r) { return l.first > r.first; });
      int window_state = 0;  // 0 not built, 1 built, -1 too large
      for (const auto& [d, x] : far) {
        if (d <= e.to_surface_max) {
          add_to(e, true, d);
          continue;
        }
        if (window_state == 0) {
          window_state =
              window.build(surface, std::min({q0.x(), q1.x(), q2.x()}), std::max({q0.x(), q1.x(), q2.x()}),
                           std::min({q0.y(), q1.y(), q2.y()}), std::max({q0.y(), q1.y(), q2.y()}))
                  ? 1
                  : -1;
        }
        add_to(e, true, window_state == 1 ? window.distance(x, d) : d);
      }
    }
  };
  constexpr std::size_t kChunk = 256;
  const std::size_t chunks = (ids.size() + kChunk - 1) / kChunk;
  if (chunks <= 1) {
    sample_range(0, ids.size());
    return out;
  }
  // Progress is reported, and a cancel seen, between chunks; only the calling thread reports.
  const std::thread::id caller = std::this_thread::get_id();
  std::atomic<std::size_t> done{0};
  std::vector<std::function<void()>> tasks;
  tasks.reserve(chunks);
  for (std::size_t c = 0; c < chunks; ++c) {
    tasks.emplace_back([&, c] {
      if (progress != nullptr && progress->cancelled()) return;
      sample_range(c * kChunk, std::min(ids.size(), (c + 1) * kChunk));
      const std::size_t finished = ++done;
      if (progress != nullptr && std::this_thread::get_id() == caller) {
        progress->advance(double(finished) / double(chunks));
      }
    });
  }
  run_tasks(tasks, threads);
  if (progress != nullptr) progress->check();
  return out;
}

// The spacing the cap allows for `region` (-1: all): `spacing_mm`, widened until the samples fit, but
// never past half the longest edge: there every triangle is down to its fewest samples, and widening
// further changes nothing but the spacing reported (a mesh of more triangles than the cap holds at that
// floor is measured at it, above the cap).
double capped_spacing(const TriangleMesh& mesh, int region, double spacing_mm) {
  double longest = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (region >= 0 && mesh.triangle_region[t] != region) continue;
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const double e =
          (mesh.xyz[std::size_t(tri[std::size_t(k)])] - mesh.xyz[std::size_t(tri[std::size_t((k + 1) % 3)])])
              .norm();
      if (std::isfinite(e)) longest = std::max(longest, e);
    }
  }
  const double widest = std::max(spacing_mm, 0.5 * longest);
  // Start no finer than the samples the cap holds over the region's area: a spacing asked for far below it
  // (a quarter of a 1e-300 mm edge) would otherwise need more widening steps than the loop takes, and a
  // count of samples past any integer.
  double area = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (region >= 0 && mesh.triangle_region[t] != region) continue;
    const auto& tri = mesh.triangles[t];
    const Vec3& a = mesh.xyz[std::size_t(tri[0])];
    const double doubled =
        (mesh.xyz[std::size_t(tri[1])] - a).cross(mesh.xyz[std::size_t(tri[2])] - a).norm();
    if (std::isfinite(doubled)) area += 0.5 * doubled;
  }
  double spacing = std::min(widest, std::max(spacing_mm, std::sqrt(area / double(kMaxApproximationSamples))));
  for (int attempt = 0; attempt < 20 && spacing < widest; ++attempt) {
    const std::size_t total = sample_count(mesh, region, spacing);
    if (total <= kMaxApproximationSamples) break;
    spacing = std::min(widest, spacing * std::sqrt(double(total) / double(kMaxApproximationSamples)) * 1.05);
  }
  return spacing;
}

// The triangles of `region` (-1: all) and their samples at the capped spacing.
struct MeshSamples {
  std::vector<std::size_t> ids;
  std::vector<TriangleError> errors;  // per id
  double spacing = 0;
};

MeshSamples sample_mesh(const TriangleMesh& mesh, const Surface& surface, int region, double spacing_mm,
                        Progress* progress = nullptr, unsigned threads = 0) {
  MeshSamples s;
  s.spacing = capped_spacing(mesh, region, spacing_mm);
  s.ids.reserve(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (region < 0 || mesh.triangle_region[t] == region) s.ids.push_back(t);
  }
  s.errors = sample_triangles(mesh, surface, s.ids, s.spacing, progress, threads);
  return s;
}

void add_to(ErrorAccumulator& acc, const TriangleError& e) {
  acc.to_surface.max = std::max(acc.to_surface.max, e.to_surface_max);
  acc.to_surface.sum2 += e.to_surface_sum2;
  acc.to_surface.n += e.to_surface_n;
  acc.to_mesh.max = std::max(acc.to_mesh.max, e.to_mesh_max);
  acc.to_mesh.sum2 += e.to_mesh_sum2;
  acc.to_mesh.n += e.to_mesh_n;
}

/// Points along a polyline, at most `spacing` apart, the vertices included.
std::vector<Vec3> densify(const std::vector<Vec3>& polyline, double spacing) {
  std::vector<Vec3> out;
  for (std::size_t i = 0; i + 1 < polyline.size(); ++i) {
    const double len = (polyline[i + 1] - polyline[i]).norm();
    const int k = std::isfinite(len) ? int(std::clamp(std::ceil(len / spacing), 1.0, 1e4)) : 1;
    for (int j = 0; j < k; ++j) {
      out.push_back(polyline[i] + (double(j) / k) * (polyline[i + 1] - polyline[i]));
    }
  }
  if (!polyline.empty()) out.push_back(polyline.back());
  return out;
}

double distance_to_polyline(const Vec3& p, const std::vector<Vec3>& polyline) {
  if (polyline.size() == 1) return (p - polyline[0]).norm();
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < polyline.size(); ++i) {
    const Vec3 d = polyline[i + 1] - polyline[i];
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - polyline[i]).dot(d) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - (polyline[i] + t * d)).norm());
  }
  return best;
}

double one_sided(const std::vector<Vec3>& samples, const std::vector<Vec3>& polyline) {
  double worst = 0;
  for (const Vec3& p : samples) worst = std::max(worst, distance_to_polyline(p, polyline));
  return worst;
}

}  // namespace

ApproximationError approximation_error(const TriangleMesh& mesh, const Surface& surface, int region,
                                       double spacing_mm) {
  check_mesh(mesh, spacing_mm, "approximation_error");
  const MeshSamples s = sample_mesh(mesh, surface, region, spacing_mm);
  ErrorAccumulator acc;
  for (const TriangleError& e : s.errors) add_to(acc, e);
  return acc.result(s.spacing);
}

ApproximationReport approximation_error_by_region(const TriangleMesh& mesh, const Surface& surface,
                                                  double spacing_mm, Progress* progress,
                                                  std::vector<TriangleError>* per_triangle) {
  check_mesh(mesh, spacing_mm, "approximation_error_by_region");
  MeshSamples s = sample_mesh(mesh, surface, -1, spacing_mm, progress);
  std::map<int, ErrorAccumulator> regions;
  ErrorAccumulator total;
  for (std::size_t i = 0; i < s.ids.size(); ++i) {
    add_to(regions[mesh.triangle_region[s.ids[i]]], s.errors[i]);
    add_to(total, s.errors[i]);
  }
  ApproximationReport report;
  for (const auto& [r, acc] : regions) report.regions[r] = acc.result(s.spacing);
  report.total = total.result(s.spacing);
  if (per_triangle != nullptr) *per_triangle = std::move(s.errors);  // every triangle, so ids are 0, 1, ...
  return report;
}

std::vector<TriangleError> triangle_error_samples(const TriangleMesh& mesh, const Surface& surface,
                                                  const std::vector<std::size_t>& triangles,
                                                  double spacing_mm) {
  check_mesh(mesh, spacing_mm, "triangle_error_samples");
  for (const std::size_t t : triangles) {
    if (t >= mesh.triangles.size())
      throw ArgumentError(fmt::format("triangle_error_samples: triangle {} is out of range, the mesh has {}",
                                      t, mesh.triangles.size()));
  }
  return sample_triangles(mesh, surface, triangles, spacing_mm, nullptr);
}

ApproximationError aggregate(const std::vector<TriangleError>& triangles, double spacing_mm) {
  ErrorAccumulator acc;
  for (const TriangleError& e : triangles) add_to(acc, e);
  return acc.result(spacing_mm);
}

std::size_t approximation_samples(const TriangleMesh& mesh, int region, double spacing_mm) {
  check_mesh(mesh, spacing_mm, "approximation_samples");
  return sample_count(mesh, region, spacing_mm);
}

ApproximationError combine(const std::vector<ApproximationError>& parts) {
  ApproximationError e;
  double to_surface2 = 0, to_mesh2 = 0;
  for (const ApproximationError& p : parts) {
    e.mesh_to_surface_max_mm = std::max(e.mesh_to_surface_max_mm, p.mesh_to_surface_max_mm);
    e.surface_to_mesh_max_mm = std::max(e.surface_to_mesh_max_mm, p.surface_to_mesh_max_mm);
    to_surface2 += double(p.mesh_to_surface_samples) * p.mesh_to_surface_rms_mm * p.mesh_to_surface_rms_mm;
    to_mesh2 += double(p.surface_to_mesh_samples) * p.surface_to_mesh_rms_mm * p.surface_to_mesh_rms_mm;
    e.mesh_to_surface_samples += p.mesh_to_surface_samples;
    e.surface_to_mesh_samples += p.surface_to_mesh_samples;
    e.spacing_mm = std::max(e.spacing_mm, p.spacing_mm);
  }
  e.samples = e.mesh_to_surface_samples + e.surface_to_mesh_samples;
  if (e.mesh_to_surface_samples > 0)
    e.mesh_to_surface_rms_mm = std::sqrt(to_surface2 / double(e.mesh_to_surface_samples));
  if (e.surface_to_mesh_samples > 0)
    e.surface_to_mesh_rms_mm = std::sqrt(to_mesh2 / double(e.surface_to_mesh_samples));
  e.hausdorff_mm = std::max(e.mesh_to_surface_max_mm, e.surface_to_mesh_max_mm);
  return e;
}

std::vector<double> triangle_errors(const TriangleMesh& mesh, const Surface& surface, int region,
                                    double spacing_mm, unsigned threads) {
  check_mesh(mesh, spacing_mm, "triangle_errors");
  const MeshSamples s = sample_mesh(mesh, surface, region, spacing_mm, nullptr, threads);
  std::vector<double> worst(mesh.triangles.size(), 0.0);
  for (std::size_t i = 0; i < s.ids.size(); ++i) {
    worst[s.ids[i]] = std::max(s.errors[i].to_surface_max, s.errors[i].to_mesh_max);
  }
  return worst;
}

double line_conformance_mm(const TriangleMesh& mesh, const RegionMap& map, const Surface& surface,
                           double spacing_mm, int region) {
  if (!(spacing_mm > 0.0) || !std::isfinite(spacing_mm)) {
    throw ArgumentError(
        fmt::format("line_conformance_mm: the sample spacing must be > 0 mm, got {}", spacing_mm));
  }
  if (mesh.segment_nodes.size() != map.segments.size()) {
    throw ArgumentError(
        fmt::format("line_conformance_mm: the mesh has chains for {} segments, the map has {}",
                    mesh.segment_nodes.size(), map.segments.size()));
  }
  double worst = 0;
  for (std::size_t s = 0; s < map.segments.size(); ++s) {
    const auto& chain = mesh.segment_nodes[s];
    const bool animation =
        s < mesh.segment_line.size() ? mesh.segment_line[s] >= 0 : !map.segments[s].lines.empty();
    const Segment& segment = map.segments[s];
    const bool beside = region < 0 || segment.left_region == region || segment.right_region == region;
    if (chain.empty() || !animation || !beside) continue;
    std::vector<Vec3> nodes;
    for (const int n : chain) {
      if (n < 0 || std::size_t(n) >= mesh.xyz.size()) {
        throw ArgumentError(fmt::format(
            "line_conformance_mm: segment {} names node {}, the mesh has {} nodes", s, n, mesh.xyz.size()));
      }
      nodes.push_back(mesh.xyz[std::size_t(n)]);
    }
    // The sketched curve: its points on the surface, with the pieces between them subdivided in (u, v).
    const auto& points = map.segments[s].points;
    std::vector<Vec3> curve;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Vec2 a = points[i];
      const Vec2 b = i + 1 < points.size() ? points[i + 1] : a;
      const auto pa = surface.position(a.x(), a.y());
      const auto pb = surface.position(b.x(), b.y());
      if (!pa) continue;
      // Pieces at most one spacing long in 3D and one index unit long in (u, v): a piece's chord says
      // nothing of its length when it runs all the way round (its ends are one point).
      const double len = pb ? (*pb - *pa).norm() : 0.0;
      const double pieces = std::max(len / spacing_mm, (b - a).norm());
      const int k = std::isfinite(pieces) ? int(std::clamp(std::ceil(pieces), 1.0, 1e4)) : 1;
      for (int j = 0; j < (i + 1 < points.size() ? k : 1); ++j) {
        const Vec2 q = a + (double(j) / k) * (b - a);
        if (const auto p = surface.position(q.x(), q.y())) curve.push_back(*p);
      }
    }
    if (curve.empty()) continue;
    worst = std::max({worst, one_sided(densify(nodes, spacing_mm), curve), one_sided(curve, nodes)});
  }
  return worst;
}

}  // namespace scanmesh::meshing

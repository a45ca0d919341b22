#include "size_field.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <queue>

namespace scanmesh::meshing {

namespace {

constexpr std::uint8_t kValid = 1, kVoid = 2, kCurvatureKnown = 4;
// The radius the nominal cell size of a void sample is taken at: distances through a void only grade the
// field across it, they are never meshed.
constexpr double kNominalRadiusMm = 100;

int wrap_column(int i, int n) {
  i %= n;
  return i < 0 ? i + n : i;
}

}  // namespace

SampleCache::SampleCache(const Surface& surface, int n_angle, int n_height)
    : surface_(&surface),
      n_angle_(std::max(n_angle, 1)),
      n_height_(std::max(n_height, 1)),
      samples_(std::size_t(n_angle_) * std::size_t(n_height_)) {
  const GridMetadata& m = surface.layout();
  const double step = m.angle_step_rad != 0 ? m.angle_step_rad : 2 * std::numbers::pi / n_angle_;
  nominal_u_mm_ = std::abs(step) * kNominalRadiusMm;
  nominal_v_mm_ = m.height_step_mm;
}

double SampleCache::cell_mm(int i, int j) const {
  return std::max(distance(i, j, i + 1, j), distance(i, j, i, std::min(j + 1, n_height_ - 1)));
}

SampleCache::Sample& SampleCache::at(int i, int j) const {
  Sample& s = samples_[std::size_t(j) * std::size_t(n_angle_) + std::size_t(i)];
  if ((s.state & (kValid | kVoid)) == 0) {
    const auto p = surface_->position(i, j);
    s.state |= p ? kValid : kVoid;
    if (p) s.xyz = *p;
  }
  return s;
}

double SampleCache::distance(int i0, int j0, int i1, int j1) const {
  const Sample& a = at(wrap_column(i0, n_angle_), j0);
  const Sample& b = at(wrap_column(i1, n_angle_), j1);
  if ((a.state & kValid) != 0 && (b.state & kValid) != 0) return (a.xyz - b.xyz).norm();
  const double du = (i1 - i0) * nominal_u_mm_, dv = (j1 - j0) * nominal_v_mm_;
  return std::sqrt(du * du + dv * dv);
}

const Vec3* SampleCache::position(int i, int j) const {
  const Sample& s = at(wrap_column(i, n_angle_), j);
  return (s.state & kValid) != 0 ? &s.xyz : nullptr;
}

double SampleCache::curvature(int i, int j) const {
  Sample& s = at(wrap_column(i, n_angle_), j);
  if ((s.state & kCurvatureKnown) == 0) {
    s.state |= kCurvatureKnown;
    s.curvature = 0;
    if ((s.state & kValid) != 0) {
      if (const auto p = surface_->evaluate(i, j)) {
        const double k = std::max(std::abs(p->k1), std::abs(p->k2));
        if (std::isfinite(k)) s.curvature = float(k);
      }
    }
  }
  return s.curvature;
}

SizeField::SizeField(const SampleCache& cache, double target, double gradation)
    : cache_(&cache),
      target_(target),
      gradation_(std::max(gradation, 0.05)),
      smallest_(target),
      n_angle_(cache.n_angle()),
      n_height_(cache.n_height()) {}

double SizeField::at(const Vec2& uv) const {
  if (h_.empty()) return target_;
  const double v = std::clamp(uv.y(), 0.0, double(n_height_ - 1));
  const double fu = std::floor(uv.x()), fv = std::min(std::floor(v), double(std::max(n_height_ - 2, 0)));
  const double s = uv.x() - fu, t = v - fv;
  const int i0 = wrap_column(int(std::fmod(fu, double(n_angle_))), n_angle_);
  const int i1 = wrap_column(i0 + 1, n_angle_);
  const int j0 = int(fv), j1 = std::min(j0 + 1, n_height_ - 1);
  auto h = [&](int i, int j) { return double(h_[std::size_t(j) * std::size_t(n_angle_) + std::size_t(i)]); };
  return (1 - t) * ((1 - s) * h(i0, j0) + s * h(i1, j0)) + t * ((1 - s) * h(i0, j1) + s * h(i1, j1));
}

void SizeField::lower_sample(int i, int j, double h) {
  if (!(h < target_)) return;
  if (h_.empty()) h_.assign(std::size_t(n_angle_) * std::size_t(n_height_), float(target_));
  const std::size_t k = std::size_t(j) * std::size_t(n_angle_) + std::size_t(i);
  if (!(float(h) < h_[k])) return;
  h_[k] = float(h);
  smallest_ = std::min(smallest_, double(float(h)));
  pending_.push_back(std::uint32_t(k));
}

void SizeField::lower(const Vec2& uv, double h) {
  const double v = std::clamp(uv.y(), 0.0, double(n_height_ - 1));
  const int i0 = wrap_column(int(std::floor(std::fmod(uv.x(), double(n_angle_)))), n_angle_);
  const int j0 = std::min(int(std::floor(v)), std::max(n_height_ - 2, 0));
  for (int dj = 0; dj <= 1 && j0 + dj < n_height_; ++dj) {
    for (int di = 0; di <= 1; ++di) lower_sample(wrap_column(i0 + di, n_angle_), j0 + dj, h);
  }
}

void SizeField::lower_to_curvature(double u0, double u_span, double v0, double v1, double bound,
                                   double floor) {
  if (!(bound > 0)) return;
  const int j0 = std::clamp(int(std::floor(v0)), 0, n_height_ - 1);
  const int j1 = std::clamp(int(std::ceil(v1)), 0, n_height_ - 1);
  const int first = int(std::floor(u0));
  const int count = u_span >= n_angle_ ? n_angle_ : std::clamp(int(std::ceil(u_span)) + 1, 0, n_angle_);
  // Flatter than this asks for nothing below the target (curvature_edge's rule); a step in the scan is
  // left to refinement's own judgement.
  const double kmin = 6 * bound / (target_ * target_);
  for (int j = j0; j <= j1; ++j) {
    for (int c = 0; c < count; ++c) {
      const int i = wrap_column(first + c, n_angle_);
      const double k = cache_->curvature(i, j);
      if (!(k > kmin)) continue;
      const double h = curvature_edge(k, cache_->cell_mm(i, j), bound);
      if (std::isfinite(h)) lower_sample(i, j, std::max(floor, h));
    }
  }
}

void SizeField::settle() {
  if (pending_.empty()) return;
  // Dijkstra in the (min, +) sense from every lowered sample over the 8-neighbourhood: each sample ends at
  // the least h_i + gradation * distance over the lowered samples, and only samples that change are
  // visited.
  using Item = std::pair<float, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (const std::uint32_t k : pending_) queue.emplace(h_[k], k);
  pending_.clear();
  const float top = float(target_);
  while (!queue.empty()) {
    const auto [h, k] = queue.top();
    queue.pop();
    if (h > h_[k]) continue;
    const int i = int(k % std::uint32_t(n_angle_)), j = int(k / std::uint32_t(n_angle_));
    for (int dj = -1; dj <= 1; ++dj) {
      const int nj = j + dj;
      if (nj < 0 || nj >= n_height_) continue;
      for (int di = -1; di <= 1; ++di) {
        if (di == 0 && dj == 0) continue;
        const int ni = wrap_column(i + di, n_angle_);
        const std::size_t nk = std::size_t(nj) * std::size_t(n_angle_) + std::size_t(ni);
        if (h_[nk] <= h) continue;
        const float nh = std::min(top, float(h + gradation_ * cache_->distance(i, j, i + di, nj)));
        if (nh < h_[nk]) {
          h_[nk] = nh;
          queue.emplace(nh, std::uint32_t(nk));
        }
      }
    }
  }
}

// Pieces are halved on the surface, through the midpoints of their sides, so that a curved triangle's
// area is its pieces' and not its chord's.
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

}  // namespace scanmesh::meshing

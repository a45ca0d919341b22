// What every peer of the comparison shares: the size in index units, turning peer output into a mesh.
#include <algorithm>
#include <cmath>

#include "compare_peers.hpp"

namespace scanmesh::bench {

void RegionInput::set_up_size_table() {
  double lo_u = 1e300, hi_u = -1e300, lo_v = 1e300, hi_v = -1e300;
  for (const Vec2& p : uv) {
    lo_u = std::min(lo_u, p.x());
    hi_u = std::max(hi_u, p.x());
    lo_v = std::min(lo_v, p.y());
    hi_v = std::max(hi_v, p.y());
  }
  min_u = std::floor(lo_u) - 1;
  min_v = std::floor(lo_v) - 1;
  table_w = int(std::ceil(hi_u) - min_u) + 2;
  table_h = int(std::ceil(hi_v) - min_v) + 2;
  table.assign(std::size_t(table_w) * std::size_t(table_h), -1.0);
  table_mm.assign(table.size(), target_mm);
  double sum = 0;
  std::size_t n = 0;
  for (int j = 0; j < table_h; ++j) {
    for (int i = 0; i < table_w; ++i) {
      const double v = std::clamp(min_v + j, surface->v_min(), surface->v_max());
      const auto sp = surface->evaluate(min_u + i, v);
      if (!sp) continue;
      const double det = sp->E * sp->G - sp->F * sp->F;
      if (!(det > 0)) continue;
      const double s = target_mm / std::pow(det, 0.25);
      table[std::size_t(j) * std::size_t(table_w) + std::size_t(i)] = s;
      const double k = std::max(std::abs(sp->k1), std::abs(sp->k2));
      const double cell = std::sqrt(std::max(sp->E, sp->G));
      if (bound_mm > 0 && k > 0 && std::isfinite(k) && k * cell <= 1) {
        table_mm[std::size_t(j) * std::size_t(table_w) + std::size_t(i)] =
            std::clamp(std::sqrt(6 * bound_mm / k), 0.2 * target_mm, target_mm);
      }
      sum += s;
      ++n;
    }
  }
  // Void points (no metric) take the mean, so a peer never sees a hole in the size field.
  const double mean = n > 0 ? sum / double(n) : 1.0;
  for (double& s : table) {
    if (s < 0) s = mean;
  }
}

double RegionInput::bilinear(const std::vector<double>& values, double u, double v) const {
  const double x = std::clamp(u - min_u, 0.0, double(table_w - 1) - 1e-9);
  const double y = std::clamp(v - min_v, 0.0, double(table_h - 1) - 1e-9);
  const int i = int(x), j = int(y);
  const double fx = x - i, fy = y - j;
  auto at = [&](int a, int b) { return values[std::size_t(b) * std::size_t(table_w) + std::size_t(a)]; };
  return (1 - fy) * ((1 - fx) * at(i, j) + fx * at(i + 1, j)) +
         fy * ((1 - fx) * at(i, j + 1) + fx * at(i + 1, j + 1));
}

double RegionInput::surface_size_mm(double u, double v) const { return bilinear(table_mm, u, v); }

double RegionInput::size_uv(double u, double v) const { return bilinear(table, u, v); }

ScaledSurface::ScaledSurface(const Surface& inner, double scale)
    : inner_(&inner), scale_(scale), layout_(inner.layout()) {
  layout_.height_step_mm /= scale;
}

std::optional<SurfacePoint> ScaledSurface::evaluate(double u, double v) const {
  auto p = inner_->evaluate(u, v / scale_);
  if (!p) return std::nullopt;
  p->dv /= scale_;
  p->F /= scale_;
  p->G /= scale_ * scale_;
  p->M /= scale_;
  p->N /= scale_ * scale_;
  return p;
}

std::optional<Vec3> ScaledSurface::position(double u, double v) const {
  return inner_->position(u, v / scale_);
}

double square_cell_scale(const RegionInput& in) {
  std::vector<double> ratios;
  for (int j = 0; j < in.table_h; ++j) {
    for (int i = 0; i < in.table_w; ++i) {
      const double v = in.min_v + j;
      if (v < in.surface->v_min() || v > in.surface->v_max()) continue;
      const auto t = in.surface->tangents(in.min_u + i, v);
      if (!t) continue;
      const double su = t->du.norm(), sv = t->dv.norm();
      if (su > 0 && sv > 0 && std::isfinite(sv / su)) ratios.push_back(sv / su);
    }
  }
  if (ratios.empty()) return 1.0;
  std::nth_element(ratios.begin(), ratios.begin() + std::ptrdiff_t(ratios.size() / 2), ratios.end());
  return std::clamp(ratios[ratios.size() / 2], 0.25, 4.0);
}

RegionInput scaled_input(const RegionInput& in, const ScaledSurface& scaled) {
  RegionInput out = in;
  out.surface = &scaled;
  for (Vec2& p : out.uv) p.y() *= scaled.scale();
  out.set_up_size_table();
  return out;
}

namespace detail {

meshing::TriangleMesh region_mesh(const RegionInput& in, const std::vector<Vec2>& uv,
                                  const std::vector<Vec3>& xyz, const std::vector<int>& boundary,
                                  std::vector<std::array<int, 3>> triangles) {
  meshing::TriangleMesh m;
  m.n_angle = in.n_angle;
  m.n_height = in.n_height;
  const double period = in.n_angle;
  for (std::size_t i = 0; i < uv.size(); ++i) {
    m.uv.emplace_back(uv[i].x() - std::floor(uv[i].x() / period) * period, uv[i].y());
    m.xyz.push_back(xyz[i]);
    const int b = boundary[i];
    m.node_size_mm.push_back(b >= 0 ? in.size_mm[std::size_t(b)] : in.target_mm);
    m.node_origin.push_back(b >= 0 ? meshing::NodeOrigin{meshing::NodeOrigin::Kind::segment, -1}
                                   : meshing::NodeOrigin{meshing::NodeOrigin::Kind::interior, in.region});
  }
  for (auto& t : triangles) {
    const Vec2 a = uv[std::size_t(t[0])], b = uv[std::size_t(t[1])], c = uv[std::size_t(t[2])];
    const double cross = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (cross < 0) std::swap(t[1], t[2]);
  }
  m.triangles = std::move(triangles);
  m.triangle_region.assign(m.triangles.size(), in.region);
  m.rebuild_edges();
  return m;
}

BoundaryLookup::BoundaryLookup(const RegionInput& in) {
  for (std::size_t i = 0; i < in.uv.size(); ++i) {
    by_uv_.push_back({{in.uv[i].x(), in.uv[i].y()}, int(i)});
    by_xyz_.push_back({{in.xyz[i].x(), in.xyz[i].y(), in.xyz[i].z()}, int(i)});
  }
  std::sort(by_uv_.begin(), by_uv_.end());
  std::sort(by_xyz_.begin(), by_xyz_.end());
}

int BoundaryLookup::find(double u, double v) const {
  const std::array<double, 2> k{u, v};
  auto it = std::lower_bound(by_uv_.begin(), by_uv_.end(), k,
                             [](const auto& e, const auto& key) { return e.first < key; });
  return it != by_uv_.end() && it->first == k ? it->second : -1;
}

int BoundaryLookup::find(const Vec3& xyz) const {
  const std::array<double, 3> k{xyz.x(), xyz.y(), xyz.z()};
  auto it = std::lower_bound(by_xyz_.begin(), by_xyz_.end(), k,
                             [](const auto& e, const auto& key) { return e.first < key; });
  return it != by_xyz_.end() && it->first == k ? it->second : -1;
}

}  // namespace detail

}  // namespace scanmesh::bench

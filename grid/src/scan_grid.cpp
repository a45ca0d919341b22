#include "scanmesh/grid/scan_grid.hpp"

#include <fmt/format.h>
#include <cmath>
#include <limits>
#include <numbers>

#include "scanmesh/base/error.hpp"

namespace scanmesh {

ScanGrid::ScanGrid(int n_angle, int n_height, GridMetadata meta)
    : n_angle_(n_angle), n_height_(n_height), meta_(std::move(meta)) {
  if (n_angle < 3 || n_angle > kMaxSize) {
    throw ArgumentError(fmt::format("grid angle count {} is outside 3..{}", n_angle, kMaxSize));
  }
  if (n_height < 2 || n_height > kMaxSize) {
    throw ArgumentError(fmt::format("grid height count {} is outside 2..{}", n_height, kMaxSize));
  }
  if (!(meta_.height_step_mm > 0.0) || !std::isfinite(meta_.height_step_mm)) {
    throw ArgumentError(fmt::format("grid height step {} mm must be positive", meta_.height_step_mm));
  }
  if (meta_.angle_step_rad == 0.0) meta_.angle_step_rad = 2.0 * std::numbers::pi / n_angle;
  // The columns cover one full turn: u is periodic with period n_angle everywhere in the product.
  if (!std::isfinite(meta_.angle_step_rad) ||
      std::abs(meta_.angle_step_rad * n_angle - 2.0 * std::numbers::pi) > 1e-6 * 2.0 * std::numbers::pi) {
    throw ArgumentError(fmt::format("grid angle step {} rad times {} columns is not one full turn",
                                    meta_.angle_step_rad, n_angle));
  }
  if (!std::isfinite(meta_.angle_origin_rad) || std::abs(meta_.angle_origin_rad) > 1e3) {
    throw ArgumentError(
        fmt::format("grid angle origin {} rad is not a plausible angle", meta_.angle_origin_rad));
  }
  if (!(std::abs(meta_.height_origin_mm) <= kMaxExtentMm) ||
      !(meta_.height_step_mm * (n_height - 1) <= kMaxExtentMm)) {
    throw ArgumentError(fmt::format("grid heights from {} mm in {} steps of {} mm reach beyond {} mm",
                                    meta_.height_origin_mm, n_height - 1, meta_.height_step_mm,
                                    kMaxExtentMm));
  }
  const std::size_t n = std::size_t(n_angle) * std::size_t(n_height);
  radius_.assign(n, std::numeric_limits<float>::quiet_NaN());
  mask_.assign(n, 0);
  texture_.assign(n, Rgb8{});
}

void ScanGrid::set_radius(int iu, int iv, float radius_mm) {
  if (!std::isfinite(radius_mm) || radius_mm < 0.0f) {
    throw ArgumentError(
        fmt::format("radius {} mm at cell ({}, {}) must be finite and non-negative", radius_mm, iu, iv));
  }
  const std::size_t i = index(iu, iv);
  radius_[i] = radius_mm;
  mask_[i] = 1;
}

void ScanGrid::set_void(int iu, int iv) noexcept {
  const std::size_t i = index(iu, iv);
  radius_[i] = std::numeric_limits<float>::quiet_NaN();
  mask_[i] = 0;
}

double ScanGrid::u_at(double theta_rad) const noexcept {
  const double u = (theta_rad - meta_.angle_origin_rad) / meta_.angle_step_rad;
  const double w = std::fmod(u, double(n_angle_));
  return w < 0.0 ? w + n_angle_ : w;
}

Vec3 ScanGrid::point(double u, double v, double r_mm) const noexcept {
  const double t = angle_at(u);
  return {r_mm * std::cos(t), r_mm * std::sin(t), height_at(v)};
}

Vec3 ScanGrid::cylindrical_of(const Vec3& p) const noexcept {
  return {u_at(std::atan2(p.y(), p.x())), v_at(p.z()), std::hypot(p.x(), p.y())};
}

double ScanGrid::valid_share() const noexcept {
  std::size_t n = 0;
  for (auto m : mask_) n += m != 0;
  return double(n) / double(mask_.size());
}

std::pair<float, float> ScanGrid::radius_range() const noexcept {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (std::size_t i = 0; i < radius_.size(); ++i) {
    if (mask_[i] == 0) continue;
    lo = std::min(lo, radius_[i]);
    hi = std::max(hi, radius_[i]);
  }
  if (lo > hi) return {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::quiet_NaN()};
  return {lo, hi};
}

bool operator==(const ScanGrid& a, const ScanGrid& b) {
  if (a.n_angle_ != b.n_angle_ || a.n_height_ != b.n_height_ || !(a.meta_ == b.meta_) || a.mask_ != b.mask_ ||
      a.texture_ != b.texture_) {
    return false;
  }
  for (std::size_t i = 0; i < a.radius_.size(); ++i) {
    if (a.mask_[i] != 0 && a.radius_[i] != b.radius_[i]) return false;
  }
  return true;
}

}  // namespace scanmesh

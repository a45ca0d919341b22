#pragma once
// The cylindrical range grid every scan ends in, and the frames its indices live in.
//
// Frames and units:
//  - Grid index space (u, v): u is the angle index in [0, n_angle), periodic (u and u + n_angle are the same
//    column); v is the height index in [0, n_height). Cell (iu, iv) holds the sample at u = iu, v = iv.
//  - Cylindrical coordinates (theta, z, r): theta in radians, counter-clockwise seen from above, theta =
//    angle_origin + u * angle_step; z in mm, z = height_origin + v * height_step; r in mm from the axis.
//  - Turntable frame (x, y, z) in mm: z along the turntable axis (up), x at theta = 0,
//    point = (r cos theta, r sin theta, z).
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/base/rgb.hpp"

namespace scanmesh {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

/// Where the grid sits in space and where it came from.
struct GridMetadata {
  double angle_origin_rad = 0.0;  ///< theta of column u = 0
  double angle_step_rad = 0.0;    ///< theta increment per column; 0 means 2*pi / n_angle
  double height_origin_mm = 0.0;  ///< z of row v = 0
  double height_step_mm = 0.5;    ///< z increment per row, > 0
  std::string units = "mm";       ///< unit of radius and height; only "mm" is produced
  std::string device_id;          ///< scanner or simulator identity that captured the grid
  std::string calibration_id;     ///< identity of the calibration used, empty if none
  std::string capture_time;       ///< ISO 8601 UTC, e.g. "2026-12-14T04:37:00Z"
  std::string notes;              ///< free text for the operator
  friend bool operator==(const GridMetadata&, const GridMetadata&) = default;
};

/// Radius + texture + validity over an n_angle x n_height cylindrical grid.
/// Storage is row-major by height: cell (iu, iv) is element iv * n_angle + iu.
/// A void cell has valid() == false and radius NaN; its texture is kept (it may still carry colour).
class ScanGrid {
 public:
  static constexpr int kDefaultSize = 512;
  static constexpr int kMaxSize = 16384;       ///< largest n_angle or n_height any loader accepts
  static constexpr double kMaxExtentMm = 1e6;  ///< largest |height origin| and height span, mm

  /// Throws ArgumentError unless 3 <= n_angle <= kMaxSize, 2 <= n_height <= kMaxSize, height_step > 0, the
  /// columns cover one full turn (n_angle * angle_step = 2 pi to 1e-6) and the heights stay within
  /// kMaxExtentMm. All cells start void; angle_step 0 in meta becomes 2*pi / n_angle.
  ScanGrid(int n_angle = kDefaultSize, int n_height = kDefaultSize, GridMetadata meta = {});

  int n_angle() const noexcept { return n_angle_; }
  int n_height() const noexcept { return n_height_; }
  std::size_t cell_count() const noexcept { return radius_.size(); }
  const GridMetadata& metadata() const noexcept { return meta_; }
  GridMetadata& metadata() noexcept { return meta_; }

  /// Index of a cell; iu wraps around (any integer), iv must be in [0, n_height).
  std::size_t index(int iu, int iv) const noexcept { return std::size_t(iv) * n_angle_ + wrap_u(iu); }
  int wrap_u(int iu) const noexcept { return ((iu % n_angle_) + n_angle_) % n_angle_; }

  bool valid(int iu, int iv) const noexcept { return mask_[index(iu, iv)] != 0; }
  /// Radius in mm; NaN where void.
  float radius(int iu, int iv) const noexcept { return radius_[index(iu, iv)]; }
  Rgb8 texture(int iu, int iv) const noexcept { return texture_[index(iu, iv)]; }

  /// Sets a valid sample. Throws ArgumentError for a radius that is negative or not finite.
  void set_radius(int iu, int iv, float radius_mm);
  void set_void(int iu, int iv) noexcept;
  void set_texture(int iu, int iv, Rgb8 c) noexcept { texture_[index(iu, iv)] = c; }

  std::span<const float> radii() const noexcept { return radius_; }
  std::span<const std::uint8_t> mask() const noexcept { return mask_; }
  std::span<const Rgb8> texels() const noexcept { return texture_; }
  std::span<Rgb8> texels() noexcept { return texture_; }

  // Conversions (see the frame description at the top of this header).
  double angle_at(double u) const noexcept { return meta_.angle_origin_rad + u * meta_.angle_step_rad; }
  double height_at(double v) const noexcept { return meta_.height_origin_mm + v * meta_.height_step_mm; }
  /// Angle index of theta, wrapped into [0, n_angle).
  double u_at(double theta_rad) const noexcept;
  /// Height index of z (not clamped).
  double v_at(double z_mm) const noexcept { return (z_mm - meta_.height_origin_mm) / meta_.height_step_mm; }
  /// Turntable-frame point of (u, v) at radius r.
  Vec3 point(double u, double v, double r_mm) const noexcept;
  /// (u, v, r) of a turntable-frame point; u wrapped into [0, n_angle).
  Vec3 cylindrical_of(const Vec3& p) const noexcept;

  /// Share of valid cells in [0, 1].
  double valid_share() const noexcept;
  /// Smallest and largest valid radius; {NaN, NaN} when no cell is valid.
  std::pair<float, float> radius_range() const noexcept;

  friend bool operator==(const ScanGrid& a, const ScanGrid& b);

 private:
  int n_angle_;
  int n_height_;
  GridMetadata meta_;
  std::vector<float> radius_;
  std::vector<std::uint8_t> mask_;
  std::vector<Rgb8> texture_;
};

}  // namespace scanmesh

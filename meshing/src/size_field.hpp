#pragma once
// The edge length the front wants at each point of a region (docs/meshing.md, "The size field"), kept on
// the scan's own sample grid: one value per sample, interpolated between them, graded so that it grows by
// at most `gradation` mm per mm of surface between neighbouring samples.
//
// Written here rather than taken from a library: CGAL's and gmsh's size fields live on their own meshes
// (a background triangulation, an octree), while this one lives on the grid the surface is already sampled
// on, so a lookup is four array reads and grading is a shortest-path sweep over the samples that change.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "scanmesh/grid/surface.hpp"

namespace scanmesh::meshing {

/// Curvature sizing never goes below this share of the region's target edge: where a smaller size is
/// needed, refinement finds it from the measured error.
inline constexpr double kCurvatureFloorShare = 0.2;

/// The rule curvature sizing follows, in the size field and on the boundary alike: the side of an
/// equilateral triangle whose sag on a surface of curvature k (1/mm) is `bound` mm, sqrt(6 bound / k)
/// (the sag is about k h^2 / 6). Infinity where k is not positive, and where the curve is tighter than
/// the cell of `cell_mm` resolves (k cell > 1): that is a step in the scan (an occluded flank), and
/// smaller triangles over it would not follow it.
inline double curvature_edge(double k, double cell_mm, double bound) {
  if (!(k > 0) || !std::isfinite(k) || k * cell_mm > 1) return std::numeric_limits<double>::infinity();
  return std::sqrt(6 * bound / k);
}

/// What every region's size field reads from the scan, cached as it is asked for: the surface point of each
/// sample and its largest principal curvature. Shared by all regions of one mesher; not thread-safe.
class SampleCache {
 public:
  SampleCache(const Surface& surface, int n_angle, int n_height);
  int n_angle() const noexcept { return n_angle_; }
  int n_height() const noexcept { return n_height_; }
  /// The 3D distance between two neighbouring samples (mm); the nominal cell size where either is void.
  double distance(int i0, int j0, int i1, int j1) const;
  /// The longer of the two grid edges from a sample to its next column and row (mm).
  double cell_mm(int i, int j) const;
  /// max(|k1|, |k2|) at a sample (1/mm); 0 in void.
  double curvature(int i, int j) const;
  /// The surface point of a sample (column wrapped); null in void.
  const Vec3* position(int i, int j) const;

 private:
  struct Sample {
    Vec3 xyz;
    float curvature = 0;
    std::uint8_t state = 0;  // 0 unknown, 1 valid, 2 void; 4 curvature known (a bit)
  };
  Sample& at(int i, int j) const;
  const Surface* surface_;
  int n_angle_, n_height_;
  double nominal_u_mm_, nominal_v_mm_;
  mutable std::vector<Sample> samples_;
};

/// The size field of one region. `lower` asks for a smaller size at a point; `settle` grades the field out
/// from every point lowered since the last settle. `at` reads the settled field.
class SizeField {
 public:
  SizeField(const SampleCache& cache, double target, double gradation);

  /// The settled size at (u, v) in index space (u wrapped, v clamped to the rows).
  double at(const Vec2& uv) const;
  /// Lowers the size at the four samples around (u, v) to h (never raises it).
  void lower(const Vec2& uv, double h);
  /// Lowers the size at every sample of rows [v0, v1] and of the columns from u0 over `u_span` (wrapped;
  /// the whole circle when u_span >= n_angle) to what keeps an equilateral triangle on the surface within
  /// `bound` mm of it: sqrt(6 bound / k), k the sample's largest curvature; never below `floor`.
  void lower_to_curvature(double u0, double u_span, double v0, double v1, double bound, double floor);
  /// Grades the field from every sample lowered since the last call: h_j <= h_i + gradation * |ij|.
  void settle();

  double target() const noexcept { return target_; }
  /// The samples the field reads (the calling thread's).
  const SampleCache& cache() const noexcept { return *cache_; }
  double smallest() const noexcept { return smallest_; }

 private:
  void lower_sample(int i, int j, double h);
  const SampleCache* cache_;
  double target_, gradation_, smallest_;
  int n_angle_, n_height_;
  std::vector<float> h_;  // empty while nothing is lowered: the target everywhere
  std::vector<std::uint32_t> pending_;
};

/// How many triangles `size` asks for over the triangle uv[0]-uv[1]-uv[2] (index space unwrapped, with
/// its surface points): the integral of 1 / (sqrt(3)/4 h^2), halving the triangle's sides on the surface,
/// at most `depth` times, until the size over each piece is nearly constant.
double wanted_triangles(const Surface& surface, const SizeField& size, const std::array<Vec2, 3>& uv,
                        const std::array<Vec3, 3>& xyz, int depth);

}  // namespace scanmesh::meshing

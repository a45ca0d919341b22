#pragma once
// Animation lines as the operator sketches them on a scan, and their versioned JSON file format
// (docs/formats.md, "Line sets").
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

/// One sketched curve in grid index space. Points are (u, v): u the angle index, v the height index.
/// u is unwrapped: consecutive points are joined by the straight piece between them as written, so a line
/// crossing the angle seam runs past n_angle (or below 0); u is reduced modulo n_angle only where the
/// line is placed on the grid.
/// A line is drawn either as a polyline (`points` as written) or as a uniform cubic B-spline
/// (`control_points`; clamped at both ends when open, periodic when closed). For a B-spline, `points` holds
/// its samples (see sample_bspline), so every consumer reads `points` alone.
struct AnimationLine {
  std::string id;    ///< unique within its set; [A-Za-z0-9_.-], 1..64 characters
  std::string name;  ///< for people
  bool closed = false;
  std::vector<Vec2> points;
  std::vector<Vec2> control_points;  ///< empty for a polyline
  bool is_bspline() const noexcept { return !control_points.empty(); }
  friend bool operator==(const AnimationLine&, const AnimationLine&) = default;
};

/// Samples a uniform cubic B-spline densely enough that consecutive samples are at most `max_step` grid
/// units apart (and at least 4 per span). Open: clamped, passes through the first and last control point
/// (needs >= 4 control points). Closed: periodic (needs >= 3), the last sample is not repeated.
/// Throws ArgumentError for too few control points, or when the samples would exceed `max_points` (checked
/// before any is made).
std::vector<Vec2> sample_bspline(const std::vector<Vec2>& control_points, bool closed, double max_step = 0.5,
                                 std::size_t max_points = 100000);

/// The target edges a region may ask for, mm: from a micrometre (far below the scan's rows) to a metre
/// (past its whole circumference). Line sets, saved mesh jobs and the CLI refuse others by these bounds.
inline constexpr double kFinestEdge_mm = 1e-3;
inline constexpr double kCoarsestEdge_mm = 1e3;

/// What the mesher does with a region.
enum class RegionRole { mesh, hole, interface };
const char* to_string(RegionRole role) noexcept;

/// Settings for the region that contains `label` (a point in grid index space). Keyed by a point inside
/// the region rather than by a region number so that they survive edits of other lines. Unset fields take
/// the line set's defaults.
struct RegionSettings {
  Vec2 label = Vec2::Zero();
  std::string name;
  std::optional<double> target_edge_mm;  ///< desired 3D edge length, > 0
  std::optional<double> max_error_mm;    ///< largest allowed approximation error, > 0
  std::optional<RegionRole> role;
  std::optional<std::uint64_t> seed;  ///< seed of the mesher's random front-edge choice
  friend bool operator==(const RegionSettings&, const RegionSettings&) = default;
};

/// Settings of every region without a label of its own.
struct RegionDefaults {
  double target_edge_mm = 6.0;
  double max_error_mm = 0.5;
  RegionRole role = RegionRole::mesh;
  std::uint64_t seed = 1;
  friend bool operator==(const RegionDefaults&, const RegionDefaults&) = default;
};

struct LineSet {
  static constexpr int kFormatVersion = 2;  ///< written; versions 1 and 2 are read
  static constexpr std::size_t kMaxLines = 10000;
  static constexpr std::size_t kMaxPointsPerLine = 100000;
  static constexpr std::size_t kMaxTotalPoints = 2000000;  ///< over all lines, B-spline samples included
  static constexpr std::size_t kMaxFileBytes = 64u << 20;

  int n_angle = ScanGrid::kDefaultSize;  ///< size of the grid the coordinates refer to
  int n_height = ScanGrid::kDefaultSize;
  std::vector<AnimationLine> lines;
  std::vector<RegionSettings> regions;
  RegionDefaults defaults;

  const AnimationLine* find(std::string_view id) const noexcept;
  /// Whether the lines were drawn on a grid of `grid`'s size (their coordinates refer to it).
  bool drawn_on(const ScanGrid& grid) const noexcept {
    return n_angle == grid.n_angle() && n_height == grid.n_height();
  }
  friend bool operator==(const LineSet&, const LineSet&) = default;
};

/// Throws FileError naming `lines_file` when `lines` were not drawn on a grid of `grid`'s size (the scan
/// `scan_file`): "drawn on a W x H grid, but SCAN is w x h".
void require_drawn_on(const LineSet& lines, const ScanGrid& grid, const std::filesystem::path& lines_file,
                      const std::filesystem::path& scan_file);

/// Parses a line set from JSON text. `source` names the input in errors (a path or "<stdin>").
/// Throws FileError naming the source, the JSON location (e.g. "lines[3].points[7]") and the problem for
/// malformed JSON, a wrong format or version, unknown keys, duplicate ids, coordinates out of range
/// (v outside [0, n_height - 1], u outside [-n_angle, 2 n_angle]), too few points (2 open, 3 closed),
/// non-positive edge lengths or error bounds, unknown roles, or sizes above the limits. Version 1 files
/// (lines only) are read as well.
LineSet parse_line_set(std::string_view json_text, const std::filesystem::path& source);
std::string format_line_set(const LineSet& set);

LineSet load_line_set(const std::filesystem::path& path);
/// Saves atomically (the previous file stays intact if anything fails).
void save_line_set(const LineSet& set, const std::filesystem::path& path);

}  // namespace scanmesh

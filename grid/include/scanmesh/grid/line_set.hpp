#pragma once
// Animation lines as the operator sketches them on a scan, and their versioned JSON file format
// (docs/formats.md, "Line sets").
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh {

/// One sketched curve in grid index space. Points are (u, v): u the angle index, v the height index.
/// u is unwrapped: consecutive points are joined by the straight piece between them as written, so a line
/// crossing the angle seam runs past n_angle (or below 0); u is reduced modulo n_angle only where the
/// line is placed on the grid.
struct AnimationLine {
  std::string id;    ///< unique within its set; [A-Za-z0-9_.-], 1..64 characters
  std::string name;  ///< for people
  bool closed = false;
  std::vector<Vec2> points;
  friend bool operator==(const AnimationLine&, const AnimationLine&) = default;
};

struct LineSet {
  static constexpr int kFormatVersion = 1;
  static constexpr std::size_t kMaxLines = 10000;
  static constexpr std::size_t kMaxPointsPerLine = 100000;
  static constexpr std::size_t kMaxFileBytes = 64u << 20;

  int n_angle = ScanGrid::kDefaultSize;  ///< size of the grid the coordinates refer to
  int n_height = ScanGrid::kDefaultSize;
  std::vector<AnimationLine> lines;

  const AnimationLine* find(std::string_view id) const noexcept;
  friend bool operator==(const LineSet&, const LineSet&) = default;
};

/// Parses a line set from JSON text. `source` names the input in errors (a path or "<stdin>").
/// Throws FileError naming the source, the JSON location (e.g. "lines[3].points[7]") and the problem for
/// malformed JSON, a wrong format or version, unknown keys, duplicate ids, coordinates out of range
/// (v outside [0, n_height - 1], u outside [-n_angle, 2 n_angle]), too few points (2 open, 3 closed) or
/// sizes above the limits.
LineSet parse_line_set(std::string_view json_text, const std::filesystem::path& source);
std::string format_line_set(const LineSet& set);

LineSet load_line_set(const std::filesystem::path& path);
/// Saves atomically (the previous file stays intact if anything fails).
void save_line_set(const LineSet& set, const std::filesystem::path& path);

}  // namespace scanmesh

#pragma once
// Animation lines -> segments -> regions on the cylinder (DESIGN.md 4.1, the paper's 3.2).
//
// The domain is the grid's index space, a cylinder: u is periodic with period n_angle, v runs from 0 (bottom
// row) to n_height - 1 (top row). Lines are split into segments at intersections, at line endpoints and at
// T-junctions; segments share endpoints; each region has boundary cycles of segments and may hold internal
// segments (dangling or isolated chains). The grid's top and bottom rows and the edges of large void areas
// are boundaries too. Everything is in grid index units unless a name says mm.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_grid.hpp"
#include "scanmesh/grid/surface.hpp"

namespace scanmesh::meshing {

/// What a segment runs along.
enum class SegmentKind {
  line,       ///< part of one or more animation lines
  border,     ///< the grid's bottom (v = 0) or top (v = n_height - 1) row
  void_edge,  ///< the edge of a large void area of the scan
};
const char* to_string(SegmentKind kind) noexcept;

/// A point where segments meet or a line ends; shared by every segment that starts or ends there.
struct Endpoint {
  Vec2 uv;                    ///< u in [0, n_angle)
  std::vector<int> segments;  ///< ids of the segments that start or end here (a closed chain: twice)
};

/// A maximal chain between two endpoints along which nothing changes (same lines, same two regions).
struct Segment {
  SegmentKind kind = SegmentKind::line;
  std::vector<int>
      lines;  ///< indices into LineSet::lines; several where lines were drawn on top of each other
  int start = -1,
      end = -1;  ///< endpoint ids; equal for a closed chain (an isolated loop, a full-turn border)
  std::vector<Vec2> points;  ///< the chain from start to end, u unwrapped (continuous across the seam)
  int left_region = -1;      ///< region on the left walking from start to end; -1 is outside the grid
  int right_region = -1;
  bool internal() const noexcept { return left_region == right_region; }
  double length_mm = 0.0;  ///< 3D arc length on the surface (0 without a surface)
};

/// One use of a segment in a boundary cycle, walked forwards (start -> end) or backwards.
struct SegmentUse {
  int segment = -1;
  bool forward = true;
  friend bool operator==(const SegmentUse&, const SegmentUse&) = default;
};

/// A closed boundary of a region, with the region on its left.
struct BoundaryCycle {
  enum class Kind {
    outer,  ///< encloses the region (counter-clockwise in (u, v))
    inner,  ///< a hole in the region (clockwise)
    wrap,   ///< goes once around the cylinder (a band region has two of these)
  };
  Kind kind = Kind::outer;
  std::vector<SegmentUse> uses;
};

const char* to_string(BoundaryCycle::Kind kind) noexcept;

struct Region {
  int id = -1;
  std::string name;  ///< from its label, or "region-<id>"
  RegionRole role = RegionRole::mesh;
  double target_edge_mm = 0;  ///< resolved from the label's settings or the defaults
  double max_error_mm = 0;
  std::uint64_t seed = 0;
  std::optional<int> label;               ///< index into LineSet::regions of the label that named it
  bool is_void = false;                   ///< a large void area of the scan: never meshed
  std::vector<BoundaryCycle> boundaries;  ///< outer first (or the wrap cycles, lowest first), then inner ones
  std::vector<int> internal_segments;     ///< segments with this region on both sides
  double area_mm2 = 0.0;            ///< surface area over the region's valid cells (0 without a surface)
  double boundary_length_mm = 0.0;  ///< sum of its boundary segments' lengths
  std::size_t cells = 0;            ///< grid cells whose sample point lies in the region

  /// Whether the mesher meshes it: neither a void of the scan nor a hole.
  bool meshed() const noexcept { return !is_void && role != RegionRole::hole; }
  /// "void" for a void of the scan, else its role's name ("mesh", "hole", "interface").
  const char* role_name() const noexcept { return is_void ? "void" : to_string(role); }
};

/// A problem found in the line set, with what it concerns.
struct Diagnostic {
  enum class Severity { warning, error };
  enum class Code {
    close_segments,     ///< segments of different regions closer than their edge lengths allow
    small_region,       ///< a region smaller than a few target edges
    zero_length_piece,  ///< a line with two equal consecutive points (the piece is dropped)
    overlapping_lines,  ///< two lines drawn along the same path
    label_outside,      ///< a label point on a line or in the void
    duplicate_label,    ///< two labels in one region (the first wins)
    line_outside,       ///< a line leaves the grid's height range or holds a non-finite point (dropped)
    snapped_endpoint,   ///< a line end moved onto a nearby line or end (a T-junction as drawn by hand)
    line_in_void,       ///< a line whose every segment lies between voids of the scan: it shapes no edge
    long_way_round,     ///< a line piece over half a turn in u (drawn across the seam the wrong way)
  };
  Severity severity = Severity::warning;
  Code code = Code::close_segments;
  std::string message;        ///< one sentence an operator can act on
  std::vector<int> regions;   ///< regions concerned
  std::vector<int> segments;  ///< segments concerned
  std::vector<int> lines;     ///< lines concerned (indices into LineSet::lines)
};
const char* to_string(Diagnostic::Code code) noexcept;

struct DecomposeOptions {
  /// A line end within this distance (grid units) of another line or line end is moved onto it.
  double snap_tolerance = 2.0;
  /// Segments of different regions closer than this share of the smaller target edge length are reported.
  double close_factor = 0.5;
  /// A region with less area than this many equilateral triangles of its target edge is reported.
  double small_region_triangles = 4.0;
  /// Void areas of at least this many cells become regions of their own, bounded by void edges.
  std::size_t min_void_cells = 64;
};

/// The decomposition: one topological structure for segments shared by two regions and endpoints shared
/// by many.
struct RegionMap {
  int n_angle = 0, n_height = 0;
  std::vector<Endpoint> endpoints;
  std::vector<Segment> segments;
  std::vector<Region> regions;
  std::vector<Diagnostic> diagnostics;
  /// Region of every grid cell's sample point, row-major by height like ScanGrid (-1 where none).
  std::vector<int> cell_region;

  int region_at_cell(int iu, int iv) const noexcept;
  const Region* find_region(std::string_view name) const noexcept;
  bool has_errors() const noexcept;
  /// How many diagnostics concern region `id`.
  std::size_t diagnostics_of(int id) const noexcept;
};

/// Splits the lines into segments and regions. `grid` (optional) supplies the void areas and, with
/// `surface`, the lengths and areas in mm; without them the domain is the line set's grid size with no void.
/// Throws ArgumentError when the line set refers to a grid of another size than `grid`. Everything else
/// the lines get wrong is reported in RegionMap::diagnostics, never thrown.
RegionMap decompose_regions(const LineSet& lines, const ScanGrid* grid = nullptr,
                            const Surface* surface = nullptr, const DecomposeOptions& options = {});

}  // namespace scanmesh::meshing

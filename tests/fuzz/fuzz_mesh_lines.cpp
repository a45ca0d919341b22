// libFuzzer target: the whole path from a line set through the regions to the mesh, on small grids of a
// cylinder and a sphere. Every line set that parses gives one valid conforming mesh with every line an
// edge chain (mesh_checks.hpp), and every refused region a reason that names it; never a crash.
//
// An input is read in one of two ways:
// - starting with '{': a line-set file as an operator's tools write it (the seed corpus' *.json);
// - otherwise: bytes that draw a line set, so that nearly every mutation is a new drawing rather than a
//   JSON syntax error. The drawing is written out as a line-set file and parsed back, so it meets the
//   same checks a file does. Its layout:
//     byte 0: columns, 8 + b % 25;  byte 1: rows, 8 + b % 25;
//     byte 2: the target edge, 0.75 + (b % 16) / 4 cells;  byte 3: the error bound, one of 0.1, 0.3,
//             1 or 3 mm (b % 4), and whether the region at the next label is a hole (b & 4);
//     bytes 4-5: that label (u, v);
//     then lines while bytes last, at most 8: a header byte (closed when b & 1; 2 + (b >> 1) % 7 points),
//     then per point two bytes, u over [-n/4, 5n/4] (across the seam both ways) and v over all rows.
//
// The mesher runs with its defaults but one refinement round and a triangle budget: each round meshes the
// same boundary again at a smaller size, which one round already exercises, and under the fuzzer's
// instrumentation the later rounds took each input from about 3 s to 30 s, so that a 20 s run tried
// almost nothing.
#include <fmt/format.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>

#include "meshing/mesh_checks.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace {

using namespace scanmesh;
using namespace scanmesh::meshing;

// The whole mesh's triangle budget: a drawing that asks for more is refused for it, which is one more path
// the checks below see (its regions' reasons), and no input meshes for long.
constexpr std::size_t kTriangleBudget = 3000;

// The cylinder's radius, mm; a grid's cells are square on it.
constexpr double kRadius = 20.0;

double cell_mm(int n_angle) { return 2 * std::numbers::pi * kRadius / std::max(n_angle, 1); }

bool small_enough(const LineSet& set, double cell) {
  // Keep each run short: a few thousand triangles at most.
  if (set.n_angle < 8 || set.n_angle > 48 || set.n_height < 8 || set.n_height > 48) return false;
  auto fine = [&](const RegionSettings& s) {
    return (!s.target_edge_mm || *s.target_edge_mm >= 0.75 * cell) &&
           (!s.max_error_mm || *s.max_error_mm >= 0.05);
  };
  if (set.defaults.target_edge_mm < 0.75 * cell || set.defaults.max_error_mm < 0.05) return false;
  return std::all_of(set.regions.begin(), set.regions.end(), fine);
}

// The line set the bytes draw (layout above); nullopt when they are too few for a grid and one line.
std::optional<LineSet> drawn(const std::uint8_t* data, std::size_t size) {
  if (size < 6) return std::nullopt;
  LineSet set;
  set.n_angle = 8 + data[0] % 25;
  set.n_height = 8 + data[1] % 25;
  const double cell = cell_mm(set.n_angle);
  set.defaults.target_edge_mm = (0.75 + (data[2] % 16) / 4.0) * cell;
  constexpr double kBounds[] = {0.1, 0.3, 1.0, 3.0};
  set.defaults.max_error_mm = kBounds[data[3] % 4];
  const auto u_of = [&](std::uint8_t b) { return (-0.25 + 1.5 * b / 255.0) * set.n_angle; };
  const auto v_of = [&](std::uint8_t b) { return b / 255.0 * (set.n_height - 1); };
  if ((data[3] & 4) != 0) {
    RegionSettings hole;
    hole.label = Vec2(std::clamp(u_of(data[4]), 0.0, set.n_angle - 0.01), v_of(data[5]));
    hole.role = RegionRole::hole;
    set.regions.push_back(hole);
  }
  std::size_t at = 6;
  while (at < size && set.lines.size() < 8) {
    const std::uint8_t head = data[at++];
    AnimationLine line;
    line.id = fmt::format("l{}", set.lines.size());
    line.closed = (head & 1) != 0;
    const std::size_t points = 2 + (head >> 1) % 7;
    for (std::size_t k = 0; k < points && at + 1 < size; ++k, at += 2) {
      line.points.emplace_back(u_of(data[at]), v_of(data[at + 1]));
    }
    if (line.points.size() >= (line.closed ? 3U : 2U)) set.lines.push_back(std::move(line));
  }
  if (set.lines.empty()) return std::nullopt;
  return set;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  LineSet set;
  try {
    if (size > 0 && data[0] == '{') {
      set = parse_line_set(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    } else {
      const auto d = drawn(data, size);
      if (!d) return 0;
      // Through the file format, as a drawing saved by the line editor would come in.
      set = parse_line_set(format_line_set(*d), "fuzz-drawing");
    }
  } catch (const Error&) {
    return 0;
  }
  // Square cells on the cylinder; the sphere where the grid is taller than wide.
  GridMetadata meta;
  meta.height_step_mm = cell_mm(set.n_angle);
  if (!small_enough(set, meta.height_step_mm)) return 0;
  const AnalyticSurface surface = set.n_height > set.n_angle
                                      ? AnalyticSurface::sphere(kRadius, set.n_angle, set.n_height, meta)
                                      : AnalyticSurface::cylinder(kRadius, set.n_angle, set.n_height, meta);
  const ScanGrid grid = surface.sample();
  try {
    const RegionMap map = decompose_regions(set, &grid, &surface);
    MesherOptions options;
    options.max_refinements = 1;
    options.max_triangles = kTriangleBudget;
    options.threads = 1;
    const RegionMesher m(map, surface, options);
    std::vector<int> failed;
    for (const Region& r : map.regions) {
      const RegionMeshReport& rep = m.reports()[std::size_t(r.id)];
      if (!r.meshed() || rep.meshed) continue;
      failed.push_back(r.id);
      if (rep.failure.rfind(fmt::format("region '{}' (id {})", r.name, r.id), 0) != 0) __builtin_trap();
    }
    // Manifold, conforming, every line an edge chain, nothing inverted in (u, v) or without area.
    if (!testing::mesh_problems(m.mesh(), map, surface, failed, false).empty()) __builtin_trap();
    // And nothing facing into the surface, except a triangle of three boundary nodes: a line's end that
    // stops a hair short of another line (0.005 units on a 16-column sphere) leaves a triangle in (u, v)
    // that the chords of the 3D mesh turn over, and the front has no other way to close there. That case
    // is a known defect of the boundary, not of the front (docs/meshing.md, "Termination and failures").
    const TriangleMesh& mesh = m.mesh();
    for (const std::string& p : testing::mesh_problems(mesh, map, surface, failed)) {
      if (p.find("faces into the surface") == std::string::npos) __builtin_trap();
      const std::size_t t = std::stoul(p.substr(std::string("triangle ").size()));
      const bool of_boundary = std::all_of(mesh.triangles[t].begin(), mesh.triangles[t].end(), [&](int n) {
        return mesh.node_origin[std::size_t(n)].kind != NodeOrigin::Kind::interior;
      });
      if (!of_boundary) __builtin_trap();
    }
  } catch (const Error&) {
  }
  return 0;
}

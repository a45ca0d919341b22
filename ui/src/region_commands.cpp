// `scanmesh regions`: the segments and regions the animation lines make on a scan.
#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <ostream>

#include "commands.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/grid_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/regions.hpp"
#include "scanmesh/render/region_picture.hpp"

namespace scanmesh::ui {
namespace {

using meshing::Diagnostic;
using meshing::RegionMap;

std::size_t warnings_of(const RegionMap& m, int region) {
  std::size_t n = 0;
  for (const auto& d : m.diagnostics)
    n += std::find(d.regions.begin(), d.regions.end(), region) != d.regions.end();
  return n;
}

std::size_t boundary_segments(const meshing::Region& r) {
  std::size_t n = 0;
  for (const auto& b : r.boundaries) n += b.uses.size();
  return n;
}

nlohmann::json region_json(const RegionMap& m, const LineSet& lines) {
  using nlohmann::json;
  json regions = json::array(), segments = json::array(), endpoints = json::array(), diags = json::array();
  for (const auto& r : m.regions) {
    json cycles = json::array();
    for (const auto& b : r.boundaries) {
      json uses = json::array();
      for (const auto& u : b.uses) uses.push_back({{"segment", u.segment}, {"forward", u.forward}});
      cycles.push_back({{"kind", meshing::to_string(b.kind)}, {"uses", uses}});
    }
    regions.push_back({{"id", r.id},
                       {"name", r.name},
                       {"role", to_string(r.role)},
                       {"void", r.is_void},
                       {"target_edge_mm", r.target_edge_mm},
                       {"max_error_mm", r.max_error_mm},
                       {"seed", r.seed},
                       {"area_mm2", r.area_mm2},
                       {"boundary_length_mm", r.boundary_length_mm},
                       {"cells", r.cells},
                       {"boundaries", cycles},
                       {"internal_segments", r.internal_segments},
                       {"warnings", warnings_of(m, r.id)}});
  }
  for (std::size_t s = 0; s < m.segments.size(); ++s) {
    const auto& seg = m.segments[s];
    json ids = json::array();
    for (int l : seg.lines) ids.push_back(lines.lines[std::size_t(l)].id);
    json pts = json::array();
    for (const auto& p : seg.points) pts.push_back({p.x(), p.y()});
    segments.push_back({{"id", s},
                        {"kind", meshing::to_string(seg.kind)},
                        {"lines", ids},
                        {"start", seg.start},
                        {"end", seg.end},
                        {"left_region", seg.left_region},
                        {"right_region", seg.right_region},
                        {"length_mm", seg.length_mm},
                        {"points", pts}});
  }
  for (const auto& e : m.endpoints)
    endpoints.push_back({{"uv", {e.uv.x(), e.uv.y()}}, {"segments", e.segments}});
  for (const auto& d : m.diagnostics) {
    diags.push_back({{"severity", d.severity == Diagnostic::Severity::error ? "error" : "warning"},
                     {"code", meshing::to_string(d.code)},
                     {"message", d.message},
                     {"regions", d.regions},
                     {"segments", d.segments}});
  }
  return {{"regions", regions}, {"segments", segments}, {"endpoints", endpoints}, {"diagnostics", diags}};
}

}  // namespace

void print_region_table(std::ostream& out, const RegionMap& m) {
  out << fmt::format("{:>3}  {:<20} {:<9} {:>10} {:>11} {:>8} {:>8} {:>8}\n", "id", "name", "role",
                     "area mm2", "boundary mm", "segments", "internal", "warnings");
  for (const auto& r : m.regions) {
    out << fmt::format("{:>3}  {:<20} {:<9} {:>10.1f} {:>11.1f} {:>8} {:>8} {:>8}\n", r.id, r.name,
                       r.is_void ? "void" : to_string(r.role), r.area_mm2, r.boundary_length_mm,
                       boundary_segments(r), r.internal_segments.size(), warnings_of(m, r.id));
  }
  out << fmt::format("{} regions, {} segments, {} endpoints\n", m.regions.size(), m.segments.size(),
                     m.endpoints.size());
  for (const auto& d : m.diagnostics) {
    out << (d.severity == Diagnostic::Severity::error ? "error: " : "warning: ") << d.message << " ["
        << meshing::to_string(d.code) << "]\n";
  }
}

void add_region_commands(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("regions",
                                 "Split animation lines into segments and regions; print the region table");
  auto scan = std::make_shared<std::string>();
  auto lines = std::make_shared<std::string>();
  auto png = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("SCAN", *scan, "The scan the lines were drawn on (.scan or Echo)")->required();
  cmd->add_option("LINES", *lines, "Animation lines (JSON line set)")->required();
  cmd->add_flag("--json", *json, "Print regions, segments, endpoints and diagnostics as JSON");
  cmd->add_option("-o,--output", *png, "Also write a picture of the regions over the texture (PNG)");
  cmd->callback([&action, scan, lines, png, json] {
    action = [scan, lines, png, json](CommandContext& ctx) {
      const ScanGrid grid = load_grid(*scan);
      const LineSet set = load_line_set(*lines);
      if (set.n_angle != grid.n_angle() || set.n_height != grid.n_height()) {
        throw FileError(*lines, fmt::format("drawn on a {} x {} grid, but {} is {} x {}", set.n_angle,
                                            set.n_height, *scan, grid.n_angle(), grid.n_height()));
      }
      const GridSurface surface(grid);
      const RegionMap map = meshing::decompose_regions(set, &grid, &surface);
      if (*json) {
        ctx.out << region_json(map, set).dump(1) << "\n";
      } else {
        print_region_table(ctx.out, map);
      }
      if (!png->empty()) {
        write_png(render::region_picture(&grid, map), *png);
        if (!*json) ctx.out << "wrote " << *png << "\n";
      }
      if (map.has_errors()) throw FileError(*lines, "the line set has errors (listed above)");
    };
  });
}

}  // namespace scanmesh::ui

// `scanmesh regions`: the segments and regions the animation lines make on a scan.
#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/views.hpp"
#include "scanmesh/base/error.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

struct RegionsOptions {
  std::string scan, lines, png;
  bool json = false;
};

}  // namespace

void add_region_commands(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("regions",
                                 "Split animation lines into segments and regions; print the region table");
  auto o = std::make_shared<RegionsOptions>();
  cmd->add_option("SCAN", o->scan, "The scan the lines were drawn on (.scan or Echo)")->required();
  CLI::Option* lines_given = cmd->add_option(
      "LINES", o->lines,
      "Animation lines (JSON line set); without it the whole scan is one region with its voids");
  cmd->add_flag("--json", o->json, "Print regions, segments, endpoints and diagnostics as JSON");
  cmd->add_option("-o,--output", o->png, "Also write a picture of the regions over the texture (PNG)");
  cmd->callback([&action, o, lines_given] {
    const bool empty_lines = lines_given->count() > 0 && o->lines.empty();
    action = [o, empty_lines](CommandContext& ctx) {
      if (empty_lines)
        throw ArgumentError("LINES is an empty path; leave it out to see the scan's regions without lines");
      const app::RegionsResult r = app::decompose_lines(o->scan, o->lines, o->png);
      if (o->json) {
        ctx.out << app::to_json(r).dump(1) << "\n";
      } else {
        print_region_table(ctx.out, *r.map);
        if (!o->png.empty()) ctx.out << "wrote " << o->png << "\n";
      }
      if (r.map->has_errors()) throw FileError(o->lines, "the line set has errors (listed above)");
    };
  });
}

}  // namespace scanmesh::ui

// `scanmesh export`: a saved mesh written for other tools (OBJ, PLY, glTF binary).
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/views.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

struct ExportOptions {
  std::string dir, format, file;
  bool json = false;
};

}  // namespace

void add_export_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "export", "Write a saved mesh for other tools: OBJ, binary PLY with region ids, or glTF binary (.glb)");
  auto o = std::make_shared<ExportOptions>();
  cmd->add_option("OUT_DIR", o->dir, "A folder written by `scanmesh mesh`")->required();
  cmd->add_option("--format", o->format, "obj, ply or glb (docs/formats.md)")
      ->required()
      ->check(CLI::IsMember({"obj", "ply", "glb"}));
  cmd->add_option("-o,--output", o->file, "The file to write (default: OUT_DIR/mesh.<format>)");
  cmd->add_flag("--json", o->json, "Print what was written as JSON");
  cmd->callback([&action, o] {
    action = [o](CommandContext& ctx) {
      ctx.listen_for_interrupt();
      if (o->json) ctx.keep_stdout_for_json();
      const app::ExportResult r = app::export_mesh({o->dir, o->format, o->file}, &ctx.progress);
      if (!r.rebuilt_note.empty() && !o->json) ctx.out << "note: " << r.rebuilt_note << "\n";
      if (o->json) {
        ctx.out << app::to_json(r).dump(1) << "\n";
      } else {
        ctx.out << fmt::format("{}\n{} nodes, {} triangles, {} regions, {} animation line chains\n",
                               r.file.string(), r.nodes, r.triangles, r.regions, r.line_chains);
        for (const auto& failure : r.failures)
          ctx.out << fmt::format("note: {}; the export has a hole there\n", failure);
      }
      // Written, but not whole: a script sees it as `scanmesh mesh` reports it, by the exit code.
      if (!r.failures.empty())
        throw FileError(r.file, fmt::format("written with {} region(s) not meshed: the mesh has holes there",
                                            r.failures.size()));
    };
  });
}

}  // namespace scanmesh::ui

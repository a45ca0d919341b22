// `scanmesh report`: the quality report of a saved mesh (DESIGN.md 4.3), as a table or as JSON.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "commands.hpp"

namespace scanmesh::ui {

void add_report_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "report",
      "Print a saved mesh's quality per region: counts, gamma, angles, Hausdorff, line conformance");
  auto dir = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("OUT_DIR", *dir, "A folder written by `scanmesh mesh`")->required();
  cmd->add_flag("--json", *json, "Print the summary as JSON (the keys of mesh.json's summary)");
  cmd->callback([&action, dir, json] {
    action = [dir, json](CommandContext& ctx) {
      const std::filesystem::path folder(*dir);
      const formats::MeshJob job = read_mesh_job(folder);
      // With --json, stdout carries the JSON only; anything load_mesh prints goes to stderr.
      const LoadedMesh loaded = load_mesh(job, folder / "mesh.json", *json ? ctx.err : ctx.out);
      const meshing::RegionMesher& mesher = *loaded.mesher;
      const MeshMeasures measures = measure_mesh(mesher);
      if (*json) {
        ctx.out << summary_json(mesher, measures, loaded.stage_ms).dump(1) << "\n";
        return;
      }
      ctx.out << fmt::format("mesh of {} along {} ({} mode, seed {}): {} nodes, {} triangles\n\n",
                             job.scan.string(), job.lines.string(), to_string(job.mode), job.seed,
                             mesher.mesh().node_count(), mesher.mesh().triangle_count());
      print_mesh_table(ctx.out, mesher, measures);
    };
  });
}

}  // namespace scanmesh::ui

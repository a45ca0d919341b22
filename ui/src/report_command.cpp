// `scanmesh report`: the quality report a saved mesh holds (DESIGN.md 4.3), as a table or as JSON.
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/views.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

struct ReportOptions {
  std::string dir;
  bool json = false;
};

}  // namespace

void add_report_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "report",
      "Print a saved mesh's quality per region: counts, gamma, angles, Hausdorff, line conformance");
  auto o = std::make_shared<ReportOptions>();
  cmd->add_option("OUT_DIR", o->dir, "A folder written by `scanmesh mesh`")->required();
  cmd->add_flag("--json", o->json, "Print the summary as JSON (the keys of mesh.json's summary)");
  cmd->callback([&action, o] {
    action = [o](CommandContext& ctx) {
      const app::ReportResult r = app::read_report(o->dir);
      // A mesh with regions that could not be meshed has holes: reported, and said by the exit code as
      // `scanmesh mesh` says it.
      std::size_t failed = 0;
      for (const auto& region : r.document.summary.regions) failed += !region.report.failure.empty();
      auto check_whole = [&] {
        if (failed > 0)
          throw FileError(r.folder / "mesh.json",
                          fmt::format("{} region(s) could not be meshed: the mesh has holes there", failed));
      };
      if (o->json) {
        ctx.out << app::to_json(r).dump(1) << "\n";
        check_whole();
        return;
      }
      const formats::MeshJob& job = r.document.job;
      const auto& total = r.document.summary.total_quality;
      ctx.out << fmt::format("mesh of {} {} ({} mode, seed {}): {} nodes, {} triangles\n\n",
                             job.scan.string(),
                             job.lines.empty() ? std::string("with no lines") : "along " + job.lines.string(),
                             to_string(job.mode), job.seed, total.nodes, total.triangles);
      print_mesh_table(ctx.out, r.document.summary);
      check_whole();
    };
  });
}

}  // namespace scanmesh::ui

// `scanmesh mesh` and `scanmesh remesh`: the animation mesh of a scan, and one region of it again.
#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/views.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

struct MeshOptions {
  std::string scan, lines, dir, mode = "rotative";
  std::uint64_t seed = 0;
  bool raw = false, json = false;
};

struct RemeshOptions {
  std::string dir, region;
  std::optional<std::uint64_t> seed;
  std::optional<double> edge;
  std::optional<std::string> mode;
  bool json = false;
};

void print_paths(std::ostream& out, const app::MeshResult& r) {
  out << fmt::format("\nmesh      {}\nsummary   {}\npicture   {}\n", r.files.obj.string(),
                     r.files.document.string(), r.files.picture.string());
}

}  // namespace

void add_mesh_commands(CLI::App& app, Action& action) {
  {
    auto* cmd = app.add_subcommand("mesh",
                                   "Mesh a scan along its animation lines (or, with none, as one region): "
                                   "OBJ with UVs, summary, picture");
    auto o = std::make_shared<MeshOptions>();
    cmd->add_option("SCAN", o->scan, "The scan (.scan or Echo)")->required();
    CLI::Option* lines_given = cmd->add_option(
        "LINES", o->lines,
        "Its animation lines (JSON line set); without it the whole scan meshes as one region with "
        "its voids as holes");
    cmd->add_option("-o,--output", o->dir, "Folder for mesh.obj, mesh.json and mesh-quality.png")->required();
    cmd->add_option("--mode", o->mode,
                    "Construction of new nodes: 2d (index space) or rotative (on the surface)")
        ->check(CLI::IsMember({"2d", "rotative"}))
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "Mixed into every region's seed; the same seed gives the same mesh")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    cmd->add_flag(
        "--no-cleanup", o->raw,
        "Keep the advancing front's triangles as they are (no flips, no smoothing; folded triangles are "
        "still repaired)");
    cmd->add_flag("--json", o->json, "Print what was written and the summary as JSON instead of the table");
    cmd->callback([&action, o, lines_given] {
      // An empty LINES (an unset shell variable) is not taken for "no lines".
      const bool empty_lines = lines_given->count() > 0 && o->lines.empty();
      action = [o, empty_lines](CommandContext& ctx) {
        if (empty_lines)
          throw ArgumentError("LINES is an empty path; leave it out to mesh the scan without lines");
        ctx.listen_for_interrupt();
        if (o->json) ctx.keep_stdout_for_json();
        app::MeshRequest request;
        request.scan = o->scan;
        request.lines = o->lines;
        request.output = o->dir;
        request.mode = meshing::parse_construction_mode(o->mode);
        request.seed = o->seed;
        request.cleanup = !o->raw;
        const app::MeshResult r = app::mesh_scan(request, ctx.progress);
        if (o->json) {
          ctx.out << app::to_json(r).dump(1) << "\n";
        } else {
          print_mesh_result(ctx.out, r);
          print_paths(ctx.out, r);
        }
        if (r.failed > 0)
          throw FileError(
              o->lines.empty() ? o->scan : o->lines,
              fmt::format("{} region(s) could not be meshed (listed above); the mesh has holes there",
                          r.failed));
      };
    });
  }
  {
    auto* cmd = app.add_subcommand(
        "remesh", "Mesh one region of a saved mesh again; every other region stays as it is");
    auto o = std::make_shared<RemeshOptions>();
    cmd->add_option("OUT_DIR", o->dir, "A folder written by `scanmesh mesh`")->required();
    cmd->add_option("--region", o->region, "The region's name (as `scanmesh regions` lists it)")->required();
    cmd->add_option("--seed", o->seed, "Another seed for the region's random front-edge choice")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--edge", o->edge,
                    fmt::format("Another target edge length inside the region, mm ({:g} to {:g})",
                                kFinestEdge_mm, kCoarsestEdge_mm))
        ->check(CLI::Range(kFinestEdge_mm, kCoarsestEdge_mm));
    cmd->add_option("--mode", o->mode, "Another construction mode for the region")
        ->check(CLI::IsMember({"2d", "rotative"}));
    cmd->add_flag("--json", o->json, "Print what was written and the summary as JSON instead of the table");
    cmd->callback([&action, o] {
      action = [o](CommandContext& ctx) {
        ctx.listen_for_interrupt();
        if (o->json) ctx.keep_stdout_for_json();
        app::RemeshRequest request;
        request.folder = o->dir;
        request.region = o->region;
        request.change.seed = o->seed;
        request.change.target_edge_mm = o->edge;
        if (o->mode) request.change.mode = meshing::parse_construction_mode(*o->mode);
        const app::RemeshResult r = app::remesh_region(request, ctx.progress);
        if (o->json) {
          ctx.out << app::to_json(r).dump(1) << "\n";
        } else {
          // Where the saved mesh could not be loaded (its inputs changed), every region was meshed again:
          // the note below says why, and the headline does not claim the others stayed.
          ctx.out << fmt::format("remeshing '{}' ({} mode, seed {}, edge {:.2f} mm); {}\n", r.region,
                                 to_string(r.plan.mode), r.plan.seed, r.plan.target_edge_mm,
                                 r.mesh.rebuilt_note.empty() ? "every other region stays as it is"
                                                             : "every other region was meshed again too");
          print_mesh_result(ctx.out, r.mesh);
          print_paths(ctx.out, r.mesh);
        }
        if (r.mesh.failed > 0)
          throw FileError(r.mesh.job.lines.empty() ? r.mesh.job.scan : r.mesh.job.lines,
                          fmt::format("{} region(s) could not be meshed", r.mesh.failed));
      };
    });
  }
}

}  // namespace scanmesh::ui

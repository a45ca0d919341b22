// Verbs of the simulated scanner: figure list, sim ideal-scan.
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>

#include "commands.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/grid/grid_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::ui {
namespace {

struct IdealScanArgs {
  std::string figure = "head";
  std::string figure_file;
  double scale = 1.0;
  std::vector<double> offset = {0.0, 0.0, 0.0};
  sim::IdealScanOptions options;
  std::string output;
  std::string lines;
};

}  // namespace

void add_sim_commands(CLI::App& app, Action& action) {
  auto* figure = app.add_subcommand("figure", "Figures the simulated scanner can scan");
  figure->require_subcommand(1);
  {
    auto* cmd = figure->add_subcommand("list", "List the built-in figures");
    auto json = std::make_shared<bool>(false);
    cmd->add_flag("--json", *json, "Print a JSON array");
    cmd->callback([&action, json] {
      action = [json](CommandContext& ctx) {
        const auto figures = sim::figure_catalog();
        if (*json) {
          nlohmann::json j = nlohmann::json::array();
          for (const auto& f : figures) j.push_back({{"name", f.name}, {"description", f.description}});
          ctx.out << j.dump(2) << "\n";
          return;
        }
        for (const auto& f : figures) ctx.out << fmt::format("{:<22} {}\n", f.name, f.description);
      };
    });
  }

  auto* simulator = app.add_subcommand("sim", "The simulated scanner");
  simulator->require_subcommand(1);
  {
    auto* cmd = simulator->add_subcommand("ideal-scan", "Scan a figure with the ideal cylindrical sampler");
    auto a = std::make_shared<IdealScanArgs>();
    auto* by_name = cmd->add_option("--figure", a->figure, "Built-in figure (see: scanmesh figure list)")
                        ->capture_default_str();
    auto* by_file =
        cmd->add_option("--figure-file", a->figure_file, "OBJ or PLY mesh to scan instead (mm, z up)");
    by_name->excludes(by_file);
    cmd->add_option("--scale", a->scale, "Scale of the --figure-file mesh about its origin")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    cmd->add_option("--offset", a->offset, "Offset X Y Z in mm after scaling")
        ->expected(3)
        ->capture_default_str();
    cmd->add_option("--n-angle", a->options.n_angle, "Angle samples per revolution")
        ->check(CLI::Range(3, ScanGrid::kMaxSize))
        ->capture_default_str();
    cmd->add_option("--n-height", a->options.n_height, "Height samples")
        ->check(CLI::Range(2, ScanGrid::kMaxSize))
        ->capture_default_str();
    cmd->add_option("--height-step", a->options.height_step_mm, "Row spacing in mm")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    cmd->add_option("--height-origin", a->options.height_origin_mm, "Height of row 0 in mm")
        ->capture_default_str();
    cmd->add_option("-o,--output", a->output, "The scan to write (.scan or .echo)")->required();
    cmd->add_option("--lines", a->lines, "Also write the figure's default animation lines (JSON) here");
    cmd->callback([&action, a] {
      action = [a](CommandContext& ctx) {
        grid_format_for_name(a->output);
        sim::FigureMesh mesh;
        std::string what;
        if (!a->figure_file.empty()) {
          mesh = sim::load_figure_mesh(a->figure_file);
          sim::place(mesh, sim::Placement{a->scale, Vec3(a->offset[0], a->offset[1], a->offset[2])});
          what = a->figure_file;
        } else {
          mesh = sim::make_figure(a->figure);
          what = a->figure;
        }
        if (!a->lines.empty() && (a->figure != "head" || !a->figure_file.empty())) {
          throw ArgumentError("--lines: only the built-in head has default animation lines");
        }
        ScanGrid grid = sim::ideal_scan(mesh, a->options);
        grid.metadata().notes = "ideal scan of " + what;
        // The lines first: if they cannot be made for this layout, nothing is written.
        std::optional<LineSet> lines;
        if (!a->lines.empty())
          lines = sim::head_default_lines({}, grid.metadata(), grid.n_angle(), grid.n_height());
        for (const auto& loss : save_grid(grid, a->output))
          ctx.err << "scanmesh: warning: not kept: " << loss << "\n";
        ctx.out << fmt::format("wrote {} ({} x {}, {:.1f} % valid)\n", a->output, grid.n_angle(),
                               grid.n_height(), 100.0 * grid.valid_share());
        if (lines) {
          save_line_set(*lines, a->lines);
          ctx.out << "wrote " << a->lines << "\n";
        }
      };
    });
  }
}

}  // namespace scanmesh::ui

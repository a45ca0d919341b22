// Verbs of the simulated scanner's figures: figure list, sim ideal-scan.
#include <fmt/format.h>

#include <cmath>

#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/views.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

struct IdealScanOptions {
  app::IdealScanRequest request;
  std::string figure_file, output, lines;
  std::vector<double> offset = {0.0, 0.0, 0.0};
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
          ctx.out << app::to_json(figures).dump(2) << "\n";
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
    auto o = std::make_shared<IdealScanOptions>();
    app::IdealScanRequest& r = o->request;
    auto* by_name = cmd->add_option("--figure", r.figure, "Built-in figure (see: scanmesh figure list)")
                        ->capture_default_str();
    auto* by_file =
        cmd->add_option("--figure-file", o->figure_file, "OBJ, PLY or STL mesh to scan instead (mm)");
    by_name->excludes(by_file);
    cmd->add_option("--up", r.up, "The --figure-file mesh's axis that points up")
        ->transform(CLI::CheckedTransformer(std::map<std::string, sim::UpAxis>{
            {"x", sim::UpAxis::x}, {"y", sim::UpAxis::y}, {"z", sim::UpAxis::z}}))
        ->default_str("z")
        ->needs(by_file);
    auto* fit = cmd->add_flag("--fit", r.fit,
                              "Centre the --figure-file mesh on the axis and scale it into the scan's rows "
                              "(90 % of their height, within 150 mm of the axis)")
                    ->needs(by_file);
    auto* scale = cmd->add_option("--scale", r.scale, "Scale of the --figure-file mesh about its origin")
                      ->check(CLI::PositiveNumber)
                      ->capture_default_str();
    auto* offset = cmd->add_option("--offset", o->offset, "Offset X Y Z in mm after scaling")
                       ->expected(3)
                       ->capture_default_str();
    fit->excludes(scale)->excludes(offset);
    cmd->add_option("--n-angle", r.options.n_angle, "Angle samples per revolution")
        ->check(CLI::Range(3, ScanGrid::kMaxSize))
        ->capture_default_str();
    cmd->add_option("--n-height", r.options.n_height, "Height samples")
        ->check(CLI::Range(2, ScanGrid::kMaxSize))
        ->capture_default_str();
    cmd->add_option("--height-step", r.options.height_step_mm, "Row spacing in mm")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    cmd->add_option("--height-origin", r.options.height_origin_mm, "Height of row 0 in mm")
        ->capture_default_str();
    cmd->add_option("-o,--output", o->output, "The scan to write (.scan or .echo)")->required();
    cmd->add_option("--lines", o->lines,
                    "Also write the figure's default animation lines (JSON) here; a figure without any gets "
                    "a line set with none (the whole scan meshes as one region)");
    cmd->callback([&action, o] {
      action = [o](CommandContext& ctx) {
        app::IdealScanRequest request = o->request;
        request.figure_file = o->figure_file;
        request.offset = Vec3(o->offset[0], o->offset[1], o->offset[2]);
        request.output = o->output;
        request.lines = o->lines;
        const app::IdealScanResult result = app::ideal_scan(request);
        for (const auto& loss : result.losses) ctx.err << "scanmesh: warning: not kept: " << loss << "\n";
        if (result.fitted) {
          // Printed to 0.1 mm, with no "-0.0" for what rounds to nothing.
          const Vec3 d =
              result.fitted->offset.unaryExpr([](double x) { return std::abs(x) < 0.05 ? 0.0 : x; });
          ctx.out << fmt::format("fitted: scale {:.4g}, then offset ({:.1f}, {:.1f}, {:.1f}) mm\n",
                                 result.fitted->scale, d.x(), d.y(), d.z());
        }
        ctx.out << fmt::format("wrote {} ({} x {}, {:.1f} % valid)\n", o->output, result.n_angle,
                               result.n_height, 100.0 * result.valid_share);
        if (!result.lines.empty()) {
          ctx.out << "wrote " << o->lines
                  << (result.line_count == 0 ? " (no lines: the whole scan meshes as one region)\n" : "\n");
        }
      };
    });
  }
}

}  // namespace scanmesh::ui

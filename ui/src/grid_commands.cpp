// Verbs on scan files: scan-info, convert, preview.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <ostream>

#include "commands.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/grid/grid_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/render/draw.hpp"
#include "scanmesh/render/grid_pictures.hpp"

namespace scanmesh::ui {
namespace {

nlohmann::json scan_info_json(const std::string& file, const ScanGrid& g) {
  const auto& m = g.metadata();
  const auto [lo, hi] = g.radius_range();
  nlohmann::json j = {{"file", file},
                      {"format", sniff_grid_format(file) == GridFormat::scan ? "scan" : "echo"},
                      {"n_angle", g.n_angle()},
                      {"n_height", g.n_height()},
                      {"angle_origin_rad", m.angle_origin_rad},
                      {"angle_step_rad", m.angle_step_rad},
                      {"height_origin_mm", m.height_origin_mm},
                      {"height_step_mm", m.height_step_mm},
                      {"height_top_mm", g.height_at(g.n_height() - 1)},
                      {"units", m.units},
                      {"device_id", m.device_id},
                      {"calibration_id", m.calibration_id},
                      {"capture_time", m.capture_time},
                      {"notes", m.notes},
                      {"valid_share", g.valid_share()}};
  j["radius_min_mm"] = std::isnan(lo) ? nlohmann::json(nullptr) : nlohmann::json(lo);
  j["radius_max_mm"] = std::isnan(hi) ? nlohmann::json(nullptr) : nlohmann::json(hi);
  return j;
}

void print_scan_info(std::ostream& out, const nlohmann::json& j) {
  auto text = [](const nlohmann::json& v) {
    return v.get<std::string>().empty() ? std::string("-") : v.get<std::string>();
  };
  out << fmt::format("file           {} ({})\n", j["file"].get<std::string>(),
                     j["format"].get<std::string>());
  out << fmt::format("grid           {} angles x {} heights\n", j["n_angle"].get<int>(),
                     j["n_height"].get<int>());
  out << fmt::format("angle          from {:.4f} rad in steps of {:.6f} rad\n",
                     j["angle_origin_rad"].get<double>(), j["angle_step_rad"].get<double>());
  out << fmt::format("height         {:.3f} .. {:.3f} mm in steps of {:.4f} mm\n",
                     j["height_origin_mm"].get<double>(), j["height_top_mm"].get<double>(),
                     j["height_step_mm"].get<double>());
  out << fmt::format("valid          {:.1f} % of cells\n", 100.0 * j["valid_share"].get<double>());
  if (j["radius_min_mm"].is_null()) {
    out << "radius         - (no valid cell)\n";
  } else {
    out << fmt::format("radius         {:.3f} .. {:.3f} mm\n", j["radius_min_mm"].get<double>(),
                       j["radius_max_mm"].get<double>());
  }
  out << fmt::format("device         {}\n", text(j["device_id"]));
  out << fmt::format("calibration    {}\n", text(j["calibration_id"]));
  out << fmt::format("captured       {}\n", text(j["capture_time"]));
  out << fmt::format("notes          {}\n", text(j["notes"]));
}

}  // namespace

void add_grid_commands(CLI::App& app, Action& action) {
  {
    auto* cmd = app.add_subcommand("scan-info", "Show a scan's metadata, valid share and radius range");
    auto file = std::make_shared<std::string>();
    auto json = std::make_shared<bool>(false);
    cmd->add_option("FILE", *file, "A .scan or Echo file")->required();
    cmd->add_flag("--json", *json, "Print one JSON object instead of a table");
    cmd->callback([&action, file, json] {
      action = [file, json](CommandContext& ctx) {
        const ScanGrid g = load_grid(*file);
        const auto j = scan_info_json(*file, g);
        if (*json) {
          ctx.out << j.dump(2) << "\n";
        } else {
          print_scan_info(ctx.out, j);
        }
      };
    });
  }
  {
    auto* cmd =
        app.add_subcommand("convert", "Convert between .scan and Cyberware Echo (.echo) by file extension");
    auto in = std::make_shared<std::string>();
    auto out_path = std::make_shared<std::string>();
    cmd->add_option("IN", *in, "Input scan (.scan or Echo, recognised by content)")->required();
    cmd->add_option("OUT", *out_path, "Output file; its extension picks the format")->required();
    cmd->callback([&action, in, out_path] {
      action = [in, out_path](CommandContext& ctx) {
        grid_format_for_name(*out_path);  // refuse a bad extension before reading anything
        const ScanGrid g = load_grid(*in);
        for (const auto& loss : save_grid(g, *out_path))
          ctx.err << "scanmesh: warning: not kept: " << loss << "\n";
        ctx.out << "wrote " << *out_path << "\n";
      };
    });
  }
  {
    auto* cmd = app.add_subcommand("preview", "Write a PNG: depth as a colour map beside the texture");
    auto file = std::make_shared<std::string>();
    auto png = std::make_shared<std::string>();
    auto lines = std::make_shared<std::string>();
    cmd->add_option("FILE", *file, "A .scan or Echo file")->required();
    cmd->add_option("-o,--output", *png, "The PNG to write")->required();
    cmd->add_option("--lines", *lines, "Animation lines (JSON) to draw over both pictures");
    cmd->callback([&action, file, png, lines] {
      action = [file, png, lines](CommandContext& ctx) {
        const ScanGrid g = load_grid(*file);
        Image depth = render::depth_image(g), texture = render::texture_image(g);
        if (!lines->empty()) {
          const LineSet set = load_line_set(*lines);
          render::draw_line_set(depth, set, Rgb8{0, 170, 255});
          render::draw_line_set(texture, set, Rgb8{0, 170, 255});
        }
        write_png(render::side_by_side(depth, texture), *png);
        ctx.out << "wrote " << *png << "\n";
      };
    });
  }
}

}  // namespace scanmesh::ui

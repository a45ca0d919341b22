// Verbs on scan files: scan-info, convert, preview.
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <ostream>

#include "scanmesh/app/views.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

void print_scan_info(std::ostream& out, const app::ScanInfo& i) {
  auto text = [](const std::string& v) { return v.empty() ? std::string("-") : v; };
  const auto& m = i.metadata;
  out << fmt::format("file           {} ({})\n", i.file.string(),
                     i.format == GridFormat::scan ? "scan" : "echo");
  out << fmt::format("grid           {} angles x {} heights\n", i.n_angle, i.n_height);
  out << fmt::format("angle          from {:.4f} rad in steps of {:.6f} rad\n", m.angle_origin_rad,
                     m.angle_step_rad);
  out << fmt::format("height         {:.3f} .. {:.3f} mm in steps of {:.4f} mm\n", m.height_origin_mm,
                     i.height_top_mm, m.height_step_mm);
  out << fmt::format("valid          {:.1f} % of cells\n", 100.0 * i.valid_share);
  if (!i.radius_min_mm) {
    out << "radius         - (no valid cell)\n";
  } else {
    out << fmt::format("radius         {:.3f} .. {:.3f} mm\n", *i.radius_min_mm, *i.radius_max_mm);
  }
  out << fmt::format("device         {}\n", text(m.device_id));
  out << fmt::format("calibration    {}\n", text(m.calibration_id));
  out << fmt::format("captured       {}\n", text(m.capture_time));
  out << fmt::format("notes          {}\n", text(m.notes));
}

struct ScanInfoOptions {
  std::string file;
  bool json = false;
};
struct ConvertOptions {
  std::string in, out;
};
struct PreviewOptions {
  std::string file, png, lines;
};

}  // namespace

void add_grid_commands(CLI::App& app, Action& action) {
  {
    auto* cmd = app.add_subcommand("scan-info", "Show a scan's metadata, valid share and radius range");
    auto o = std::make_shared<ScanInfoOptions>();
    cmd->add_option("FILE", o->file, "A .scan or Echo file")->required();
    cmd->add_flag("--json", o->json, "Print one JSON object instead of a table");
    cmd->callback([&action, o] {
      action = [o](CommandContext& ctx) {
        const app::ScanInfo info = app::scan_info(o->file);
        if (o->json) {
          ctx.out << app::to_json(info).dump(2) << "\n";
        } else {
          print_scan_info(ctx.out, info);
        }
      };
    });
  }
  {
    auto* cmd =
        app.add_subcommand("convert", "Convert between .scan and Cyberware Echo (.echo) by file extension");
    auto o = std::make_shared<ConvertOptions>();
    cmd->add_option("IN", o->in, "Input scan (.scan or Echo, recognised by content)")->required();
    cmd->add_option("OUT", o->out, "Output file; its extension picks the format")->required();
    cmd->callback([&action, o] {
      action = [o](CommandContext& ctx) {
        const app::ConvertResult r = app::convert_scan(o->in, o->out);
        for (const auto& loss : r.losses) ctx.err << "scanmesh: warning: not kept: " << loss << "\n";
        ctx.out << "wrote " << o->out << "\n";
      };
    });
  }
  {
    auto* cmd = app.add_subcommand("preview", "Write a PNG: depth as a colour map beside the texture");
    auto o = std::make_shared<PreviewOptions>();
    cmd->add_option("FILE", o->file, "A .scan or Echo file")->required();
    cmd->add_option("-o,--output", o->png, "The PNG to write")->required();
    cmd->add_option("--lines", o->lines, "Animation lines (JSON) to draw over both pictures");
    cmd->callback([&action, o] {
      action = [o](CommandContext& ctx) {
        app::write_preview(o->file, o->png, o->lines);
        ctx.out << "wrote " << o->png << "\n";
      };
    });
  }
}

}  // namespace scanmesh::ui

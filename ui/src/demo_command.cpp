// `scanmesh demo`: the main job end to end on the simulated scanner, as far as the product goes today: the
// devices on their real transports, the scan (the ideal sampler until camera acquisition lands), the regions
// and the head's mesh with its report and exports.
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <ostream>

#include "commands.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/grid/echo_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/regions.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/render/draw.hpp"
#include "scanmesh/render/grid_pictures.hpp"
#include "scanmesh/render/region_picture.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::ui {

void add_demo_command(CLI::App& app, Action& action) {
  auto* cmd =
      app.add_subcommand("demo", "Scan the simulated head, decompose its animation lines and mesh it");
  auto dir = std::make_shared<std::string>("scanmesh-demo");
  cmd->add_option("-o,--output", *dir, "Folder for the results")->capture_default_str();
  cmd->callback([&action, dir] {
    action = [dir](CommandContext& ctx) {
      namespace fs = std::filesystem;
      using Clock = std::chrono::steady_clock;
      const fs::path out = *dir;
      std::error_code ec;
      fs::create_directories(out, ec);
      if (ec) throw FileError(out, "cannot create the results folder: " + ec.message());
      auto ms = [](Clock::time_point a) {
        return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
      };

      auto t = Clock::now();
      const DeviceCheck devices = check_simulated_devices();
      ctx.out << fmt::format(
          "[1/7] the simulated scanner on its real transports: motion controller {} (serial {}), sensor head "
          "{} ({}); both axes homed, one turn gave {} of 512 trigger pulses ({:.0f} ms)\n",
          devices.motion_uri, devices.motion_serial, devices.head_uri, devices.head_serial, devices.triggers,
          ms(t));
      if (devices.triggers != 512) {
        throw DeviceError(DeviceFault::protocol,
                          fmt::format("the simulated turntable gave {} trigger pulses in one turn, not 512",
                                      devices.triggers));
      }

      t = Clock::now();
      const sim::HeadParams params;
      const sim::FigureMesh head = sim::make_head_figure(params);
      ctx.out << fmt::format("[2/7] built the procedural head: {} triangles ({:.0f} ms)\n",
                             head.triangles.size(), ms(t));

      t = Clock::now();
      ScanGrid grid = sim::ideal_scan(head);
      grid.metadata().notes = "ideal scan of head";
      ctx.out << fmt::format("[3/7] ideal scan {} x {}: {:.1f} % valid ({:.0f} ms)\n", grid.n_angle(),
                             grid.n_height(), 100.0 * grid.valid_share(), ms(t));

      t = Clock::now();
      const fs::path scan = out / "head.scan", echo = out / "head.echo", lines_path = out / "head.lines.json";
      save_scan(grid, scan);
      const auto losses = save_echo(grid, echo);
      const LineSet lines = sim::head_default_lines(params, grid.metadata(), grid.n_angle(), grid.n_height());
      save_line_set(lines, lines_path);
      ctx.out << fmt::format("[4/7] saved the scan, its Echo export and {} default lines ({:.0f} ms)\n",
                             lines.lines.size(), ms(t));
      for (const auto& loss : losses) ctx.out << "      not in the Echo file: " << loss << "\n";

      t = Clock::now();
      const fs::path preview = out / "head-preview.png", lined = out / "head-lines.png";
      write_png(render::side_by_side(render::depth_image(grid), render::texture_image(grid)), preview);
      Image over = render::texture_image(grid);
      render::draw_line_set(over, lines, Rgb8{0, 170, 255});
      write_png(over, lined);
      ctx.out << fmt::format("[5/7] wrote the pictures ({:.0f} ms)\n", ms(t));

      t = Clock::now();
      const GridSurface surface(grid);
      const meshing::RegionMap regions = meshing::decompose_regions(lines, &grid, &surface);
      const fs::path regions_png = out / "head-regions.png";
      write_png(render::region_picture(&grid, regions), regions_png);
      std::size_t holes = 0, warnings = 0;
      for (const auto& r : regions.regions) holes += r.role == RegionRole::hole;
      for (const auto& d : regions.diagnostics)
        warnings += d.severity == meshing::Diagnostic::Severity::warning;
      ctx.out << fmt::format(
          "[6/7] regions: {} ({} holes), {} segments, {} warnings, {} errors ({:.0f} ms)\n\n",
          regions.regions.size(), holes, regions.segments.size(), warnings,
          regions.diagnostics.size() - warnings, ms(t));
      print_region_table(ctx.out, regions);

      ctx.out << "\n[7/7] the animation mesh, rotative construction on the surface:\n";
      formats::MeshJob job;
      job.scan = fs::absolute(scan).lexically_normal();
      job.lines = fs::absolute(lines_path).lexically_normal();
      const MeshRunResult mesh = run_mesh_job(job, out / "mesh", ctx.out);
      ctx.out << "\n";
      ctx.out << "Results:\n";
      for (const auto& [what, path] : {std::pair{"scan (native)", scan},
                                       {"scan (Cyberware Echo)", echo},
                                       {"animation lines", lines_path},
                                       {"depth | texture preview", preview},
                                       {"lines over texture", lined},
                                       {"regions", regions_png},
                                       {"mesh (OBJ + MTL, UVs)", mesh.obj},
                                       {"mesh material (MTL)", fs::path(mesh.obj).replace_extension(".mtl")},
                                       {"mesh texture", mesh.texture},
                                       {"mesh (binary PLY)", mesh.ply},
                                       {"mesh (glTF binary)", mesh.glb},
                                       {"mesh job and summary", mesh.summary},
                                       {"mesh quality picture", mesh.picture}}) {
        ctx.out << fmt::format("  {:<24} {}\n", what, fs::absolute(path).lexically_normal().string());
      }
      for (const fs::path& view : mesh.views) {
        ctx.out << fmt::format("  {:<24} {}\n", "mesh render",
                               fs::absolute(view).lexically_normal().string());
      }
      ctx.out << fmt::format("The quality report again: scanmesh report {}\n",
                             fs::absolute(out / "mesh").lexically_normal().string());
    };
  });
}

}  // namespace scanmesh::ui

// `scanmesh demo`: the main job end to end on the simulated scanner (app::run_demo), and where its results
// are.
#include <fmt/format.h>

#include <filesystem>
#include <ostream>

#include "verbs.hpp"

namespace scanmesh::ui {

void add_demo_command(CLI::App& app, Action& action) {
  auto* cmd =
      app.add_subcommand("demo", "Scan the simulated head, decompose its animation lines and mesh it");
  auto dir = std::make_shared<std::string>("scanmesh-demo");
  cmd->add_option("-o,--output", *dir, "Folder for the results")->capture_default_str();
  cmd->callback([&action, dir] {
    action = [dir](CommandContext& ctx) {
      namespace fs = std::filesystem;
      ctx.listen_for_interrupt();
      const app::DemoResult d = app::run_demo(*dir, ctx.progress);
      std::ostream& out = ctx.out;
      const app::DeviceCheck& devices = d.devices;
      out << fmt::format(
          "[1/7] the simulated scanner on its real transports: motion controller {} (serial {}), sensor head "
          "{} ({}); both axes homed, one turn gave {} of 512 trigger pulses ({:.0f} ms)\n",
          devices.motion_uri, devices.motion_serial, devices.head_uri, devices.head_serial, devices.triggers,
          devices.ms);
      out << fmt::format("[2/7] built the procedural head: {} triangles ({:.0f} ms)\n", d.figure_triangles,
                         d.figure_ms);
      out << fmt::format("[3/7] ideal scan {} x {}: {:.1f} % valid ({:.0f} ms)\n", d.n_angle, d.n_height,
                         100.0 * d.valid_share, d.scan_ms);
      out << fmt::format("[4/7] saved the scan, its Echo export and {} default lines ({:.0f} ms)\n",
                         d.line_count, d.save_ms);
      for (const auto& loss : d.echo_losses) out << "      not in the Echo file: " << loss << "\n";
      out << fmt::format("[5/7] wrote the pictures ({:.0f} ms)\n", d.pictures_ms);
      const meshing::RegionMap& regions = *d.regions;
      std::size_t holes = 0, warnings = 0;
      for (const auto& r : regions.regions) holes += r.role == RegionRole::hole;
      for (const auto& diag : regions.diagnostics)
        warnings += diag.severity == meshing::Diagnostic::Severity::warning;
      out << fmt::format("[6/7] regions: {} ({} holes), {} segments, {} warnings, {} errors ({:.0f} ms)\n\n",
                         regions.regions.size(), holes, regions.segments.size(), warnings,
                         regions.diagnostics.size() - warnings, d.regions_ms);
      print_region_table(out, regions);
      out << "\n[7/7] the animation mesh, rotative construction on the surface:\n";
      print_mesh_result(out, d.mesh);
      out << "\nResults:\n";
      const app::MeshFiles& m = d.mesh.files;
      auto line = [&](const char* what, const fs::path& path) {
        out << fmt::format("  {:<24} {}\n", what, fs::absolute(path).lexically_normal().string());
      };
      line("scan (native)", d.scan);
      line("scan (Cyberware Echo)", d.echo);
      line("animation lines", d.lines);
      line("depth | texture preview", d.preview);
      line("lines over texture", d.lines_picture);
      line("regions", d.regions_picture);
      line("mesh (OBJ + MTL, UVs)", m.obj);
      line("mesh material (MTL)", m.material);
      line("mesh texture", m.texture);
      line("mesh (binary PLY)", m.ply);
      line("mesh (glTF binary)", m.glb);
      line("mesh job and summary", m.document);
      line("mesh state (reloads)", m.state);
      line("mesh quality picture", m.picture);
      for (const fs::path& view : m.views) line("mesh render", view);
      out << fmt::format("The quality report again: scanmesh report {}\n",
                         fs::absolute(m.dir).lexically_normal().string());
    };
  });
}

}  // namespace scanmesh::ui

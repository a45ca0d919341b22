// `scanmesh demo`: the main job end to end on the simulated scanner (app::run_demo), and where its results
// are.
#include <fmt/format.h>

#include <filesystem>
#include <ostream>

#include "scanmesh/acquisition/intrinsics.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {

void add_demo_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "demo", "Calibrate the simulated appliance, scan its head, decompose the animation lines and mesh it");
  auto dir = std::make_shared<std::string>("scanmesh-demo");
  cmd->add_option("-o,--output", *dir, "Folder for the results")->capture_default_str();
  auto options = std::make_shared<app::DemoOptions>();
  auto calibration = std::make_shared<std::string>();
  cmd->add_option("--calibration", *calibration,
                  "Scan with this calibration of the simulated scanner instead of calibrating it first");
  cmd->add_option("--columns", options->columns, "The scan's angles (512; fewer for a quicker look)")
      ->check(CLI::IsMember({32, 64, 128, 256, 512}));
  cmd->callback([&action, dir, options, calibration] {
    action = [dir, options, calibration](CommandContext& ctx) {
      namespace fs = std::filesystem;
      ctx.listen_for_interrupt();
      options->calibration = *calibration;
      const app::DemoResult d = app::run_demo(*dir, ctx.progress, *options);
      std::ostream& out = ctx.out;
      const app::DeviceCheck& devices = d.devices;
      out << fmt::format(
          "[1/7] the simulated scanner on its real transports: motion controller {} (serial {}), sensor head "
          "{} ({}); both axes homed, one turn gave {} of 512 trigger pulses ({:.0f} ms)\n",
          devices.motion_uri, devices.motion_serial, devices.head_uri, devices.head_serial, devices.triggers,
          devices.ms);
      if (d.calibration.frames > 0)
        out << fmt::format(
            "[2/7] calibrated the appliance from {} frames: camera {:.3f} px, carriage {:.3f} mm, turntable "
            "{:.3f} mm, laser {:.3f} mm; verdict {}\n",
            d.calibration.frames, d.calibration.camera.rms_px, d.calibration.carriage.residual_mm,
            d.calibration.turntable.residual_mm, d.calibration.laser.residual_mm,
            to_string(d.calibration.verdict));
      else
        out << "[2/7] scanned with the calibration " << d.calibration_file.string() << "\n";
      const app::ScanResult& scan = d.scan_result;
      out << fmt::format(
          "[3/7] scanned the head: {} camera frames rendered at the trigger pulses in {:.1f} s, {} carriage "
          "passes, grid {} x {}: {:.1f} % valid, {} small voids filled, {} left\n",
          scan.frames, scan.capture_s, scan.plan.carriage_mm.size(), d.n_angle, d.n_height,
          100.0 * d.valid_share, scan.grid.filled_cells, scan.grid.large_voids);
      out << fmt::format("[4/7] saved the Echo export and {} default lines ({:.0f} ms)\n", d.line_count,
                         d.save_ms);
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
      out << fmt::format(
          "\nFrom the last frame to the mesh on disk: {:.0f} ms (grid {:.0f} ms, scan saved {:.0f} ms, mesh "
          "{:.0f} ms)\n",
          d.last_frame_to_mesh_ms, scan.build_ms, scan.save_ms, d.mesh_ms);
      out << "\nResults:\n";
      const app::MeshFiles& m = d.mesh.files;
      auto line = [&](const char* what, const fs::path& path) {
        out << fmt::format("  {:<24} {}\n", what, fs::absolute(path).lexically_normal().string());
      };
      line("calibration", d.calibration_file);
      for (const fs::path& p : d.calibration.pictures) line("calibration picture", p);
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

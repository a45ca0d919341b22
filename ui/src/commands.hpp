#pragma once
// Verb registration: each group of verbs adds its subcommands to the application.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "scanmesh/export/mesh_job.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::ui {

/// What a verb needs while it runs.
struct CommandContext {
  std::ostream& out;
  std::ostream& err;
};

/// The verb that CLI11 selected sets this; run_cli calls it after parsing.
using Action = std::function<void(CommandContext&)>;

/// The region table and the diagnostics, as `scanmesh regions` prints them.
void print_region_table(std::ostream& out, const meshing::RegionMap& map);

/// What a mesh job wrote.
struct MeshRunResult {
  std::filesystem::path obj, summary, picture;
  std::filesystem::path texture, ply, glb;  ///< mesh-texture.png (the OBJ's material map), mesh.ply, mesh.glb
  std::vector<std::filesystem::path> views;  ///< mesh-view-<name>.png, one per render::standard_views()
  std::size_t triangles = 0;
  std::size_t failed = 0;  ///< regions that could not be meshed
};

/// A mesh job's inputs and its mesh, rebuilt (meshing is deterministic, so this is the saved mesh exactly).
/// Members point into each other: keep the whole struct alive while using the mesher.
struct LoadedMesh {
  std::unique_ptr<ScanGrid> grid;
  std::unique_ptr<LineSet> lines;
  std::unique_ptr<GridSurface> surface;
  std::unique_ptr<meshing::RegionMap> map;
  std::unique_ptr<meshing::RegionMesher> mesher;
  std::map<std::string, double> stage_ms;  ///< load, regions, mesh
};

/// Loads the job's scan and lines and meshes them. Throws FileError for unreadable inputs, a line set with
/// errors (the region table and diagnostics are printed to `out` first) or a plan naming a region the
/// lines no longer make (`job_file` is named then).
LoadedMesh load_mesh(const formats::MeshJob& job, const std::filesystem::path& job_file, std::ostream& out);

/// A mesh's quality measures (DESIGN.md 4.3), per meshed region (by region id) and for the whole mesh,
/// computed once for both the summary and the table.
struct MeshMeasures {
  std::map<int, meshing::QualitySummary> quality;
  std::map<int, meshing::ApproximationError> approximation;
  std::map<int, double> line_conformance_mm;
  meshing::QualitySummary total_quality;
  meshing::ApproximationError total_approximation;
  double total_line_conformance_mm = 0;
  /// Sample spacing asked for: a quarter of the smallest meshed region's target edge length (the
  /// approximation error may widen it to stay under meshing::kMaxApproximationSamples).
  double spacing_mm = 0;
};
MeshMeasures measure_mesh(const meshing::RegionMesher& m);

/// mesh.json's "summary": per region its plan, quality, approximation error, line conformance, the front's
/// counters and time; the whole mesh's measures; the stage times.
nlohmann::json summary_json(const meshing::RegionMesher& m, const MeshMeasures& measures,
                            const std::map<std::string, double>& stage_ms);
/// The per-region quality table, with the Hausdorff and line conformance columns.
void print_mesh_table(std::ostream& out, const meshing::RegionMesher& m, const MeshMeasures& measures);

/// The mesh folder's job: reads and checks `dir/mesh.json`.
formats::MeshJob read_mesh_job(const std::filesystem::path& dir);

/// Loads the job's scan and lines, meshes them and writes mesh.obj, mesh.json (the job and its summary)
/// mesh-quality.png and the renders mesh-view-<name>.png (render::standard_views) into `out_dir`, printing
/// progress and the per-region table. Throws FileError for unreadable inputs, a line set with errors or an
/// unwritable folder.
MeshRunResult run_mesh_job(const formats::MeshJob& job, const std::filesystem::path& out_dir,
                           std::ostream& out);

void add_grid_commands(CLI::App& app, Action& action);
void add_sim_commands(CLI::App& app, Action& action);
void add_region_commands(CLI::App& app, Action& action);
void add_mesh_commands(CLI::App& app, Action& action);
void add_export_command(CLI::App& app, Action& action);
void add_demo_command(CLI::App& app, Action& action);
void add_report_command(CLI::App& app, Action& action);
/// What the demo's device step saw: the simulated scanner reached over its real transports (Modbus TCP,
/// the head's TCP), both axes homed, one turn with the 512 position-compare triggers a scan uses.
struct DeviceCheck {
  std::string motion_uri, head_uri, head_serial;
  std::uint32_t motion_serial = 0;
  std::uint32_t triggers = 0;
};
DeviceCheck check_simulated_devices();

/// `sim serve` (under the existing `sim` verb, so add_sim_commands must run first) and `device ...`.
void add_device_commands(CLI::App& app, Action& action);

}  // namespace scanmesh::ui

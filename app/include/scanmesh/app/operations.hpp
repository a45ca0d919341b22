#pragma once
// The product's operations on files, as the CLI verbs and the web server run them: scan files, the
// simulated scanner's ideal scan, regions, meshing, remeshing, reports, exports and the demo. Each takes a
// request, returns a result and prints nothing; long ones report to a Progress and stop when it is
// cancelled, leaving the files they save whole or untouched.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scanmesh/app/calibration_operation.hpp"
#include "scanmesh/app/device_operations.hpp"
#include "scanmesh/app/mesh_project.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/base/progress.hpp"
#include "scanmesh/export/mesh_document.hpp"
#include "scanmesh/grid/grid_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_grid.hpp"
#include "scanmesh/meshing/regions.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::app {

// ---- scan files -----------------------------------------------------------------------------------------

/// A scan's metadata, valid share and radius range. Throws FileError for an unreadable scan.
struct ScanInfo {
  std::filesystem::path file;
  GridFormat format = GridFormat::scan;
  int n_angle = 0, n_height = 0;
  GridMetadata metadata;
  double height_top_mm = 0;
  double valid_share = 0;
  std::optional<double> radius_min_mm, radius_max_mm;  ///< none when no cell is valid
};
ScanInfo scan_info(const std::filesystem::path& file);

/// Converts between .scan and Echo by the output's extension; `losses` is what the output could not hold.
/// Throws FileError for a bad extension (before reading anything) or an unreadable input.
struct ConvertResult {
  std::filesystem::path output;
  std::vector<std::string> losses;
};
ConvertResult convert_scan(const std::filesystem::path& input, const std::filesystem::path& output);

/// Depth beside texture, with the lines drawn over both when `lines` is given.
void write_preview(const std::filesystem::path& scan, const std::filesystem::path& png,
                   const std::filesystem::path& lines = {});

// ---- the simulated scanner's figures --------------------------------------------------------------------

struct IdealScanRequest {
  std::string figure = "head";        ///< a built-in figure (sim::figure_catalog)
  std::filesystem::path figure_file;  ///< or an OBJ / PLY / STL mesh, turned up, then placed
  sim::UpAxis up = sim::UpAxis::z;    ///< the file's axis that points up
  /// Place the file's mesh by sim::fit_placement into the scan's rows instead of by scale and offset.
  bool fit = false;
  double scale = 1.0;
  Vec3 offset = Vec3::Zero();
  sim::IdealScanOptions options;
  std::filesystem::path output;  ///< .scan or .echo
  std::filesystem::path lines;   ///< also write the figure's default lines here (none but the head's)
};
struct IdealScanResult {
  std::filesystem::path output, lines;
  std::size_t line_count = 0;            ///< lines written (0: the figure has no default lines)
  std::optional<sim::Placement> fitted;  ///< the placement --fit chose
  int n_angle = 0, n_height = 0;
  double valid_share = 0;
  std::vector<std::string> losses;  ///< what the output format could not hold
};
/// Throws ArgumentError for up or fit without a figure file, or
/// fit with a scale or offset; FileError for a bad output name or an unreadable figure file; nothing is
/// written then.
IdealScanResult ideal_scan(const IdealScanRequest& request);

// ---- regions --------------------------------------------------------------------------------------------

struct RegionsResult {
  std::shared_ptr<const meshing::RegionMap> map;
  std::shared_ptr<const LineSet> lines;
  std::filesystem::path picture;  ///< written when asked for, errors or not (it shows where they are)
};
/// Decomposes the lines on the scan (an empty `lines` path: no lines, the whole scan one region); a line set
/// with errors is returned (map->has_errors()), not thrown.
/// Throws FileError for unreadable inputs or lines drawn on another grid.
RegionsResult decompose_lines(const std::filesystem::path& scan, const std::filesystem::path& lines,
                              const std::filesystem::path& picture = {});

// ---- meshes ---------------------------------------------------------------------------------------------

struct MeshRequest {
  std::filesystem::path scan, lines, output;  ///< inputs, and the folder the mesh goes to
  meshing::ConstructionMode mode = meshing::ConstructionMode::rotative;
  std::uint64_t seed = 0;
  bool cleanup = true;  ///< flips and smoothing after each front
};
/// What a mesh folder holds after an operation.
struct MeshResult {
  MeshFiles files;
  formats::MeshJob job;
  formats::MeshSummary summary;
  std::size_t regions = 0, lines = 0, nodes = 0, triangles = 0;
  std::size_t failed = 0;    ///< regions that could not be meshed
  std::string rebuilt_note;  ///< remesh: why the job was meshed again instead of loaded (MeshProject)
  /// What the line set's decomposition warned of (docs/regions.md), as `scanmesh regions` shows it.
  std::vector<meshing::Diagnostic> diagnostics;
};
/// Meshes and saves (stages "mesh" and "save"). Throws as MeshProject::create and save do.
MeshResult mesh_scan(const MeshRequest& request, Progress& progress);

struct RemeshRequest {
  std::filesystem::path folder;
  std::string region;
  PlanChange change;
};
struct RemeshResult {
  MeshResult mesh;
  std::string region;
  meshing::RegionPlan plan;
};
/// Opens the folder, remeshes the region and saves (stages "open", "remesh", "save").
RemeshResult remesh_region(const RemeshRequest& request, Progress& progress);

/// What a saved mesh says of itself: mesh.json only, nothing meshed or measured.
struct ReportResult {
  std::filesystem::path folder;
  formats::MeshDocument document;
};
ReportResult read_report(const std::filesystem::path& folder);

struct ExportRequest {
  std::filesystem::path folder;
  std::string format;          ///< obj, ply or glb
  std::filesystem::path file;  ///< default: folder/mesh.<format>
};
struct ExportResult {
  std::filesystem::path file;
  std::vector<std::filesystem::path> written;  ///< the file, and for OBJ its material and texture
  std::size_t nodes = 0, triangles = 0, regions = 0, line_chains = 0;
  std::vector<std::string> failures;  ///< regions that could not be meshed: holes in the export
  std::string rebuilt_note;           ///< why the folder's job was meshed again (MeshProject::open)
};
/// Writes the saved mesh (mesh.state; a folder without a usable one is meshed again from its job), its
/// files as one set, making the output's folder when needed. Throws ArgumentError for an unknown format, a
/// file name that does not end in the format's extension, or a folder whose saved mesh had to be meshed
/// again (its inputs changed) with no file given, whose own export would then differ from its mesh.json;
/// FileError as the loaders and writers do; Cancelled.
ExportResult export_mesh(const ExportRequest& request, Progress* progress = nullptr);

// ---- the demo -------------------------------------------------------------------------------------------

struct DemoOptions {
  int columns = ScanGrid::kDefaultSize;  ///< the scan's angles (512; tests take fewer)
  /// A calibration of the simulated appliance to scan with; empty: the demo calibrates it first, as an
  /// appliance's first job is.
  std::filesystem::path calibration;
};

struct DemoResult {
  DeviceCheck devices;
  ScannerCalibrationResult calibration;  ///< frames 0 when an existing calibration was used
  std::filesystem::path calibration_file;
  ScanResult scan_result;
  int n_angle = 0, n_height = 0;
  double valid_share = 0;
  std::filesystem::path scan, echo, lines, preview, lines_picture, regions_picture;
  std::vector<std::string> echo_losses;
  std::size_t line_count = 0;
  double save_ms = 0, pictures_ms = 0, regions_ms = 0, mesh_ms = 0;
  /// From the scan's last frame to the mesh on disk: the grid, the scan saved, the mesh made and written
  /// (the demo's other files are left out: the mesh does not wait for them).
  double last_frame_to_mesh_ms = 0;
  std::shared_ptr<const meshing::RegionMap> regions;
  MeshResult mesh;
};
/// The main job end to end on the simulated appliance: the devices on their real transports, the
/// calibration run on the scanner, the scan of the head (camera frames rendered at each trigger, peaks,
/// triangulation, the grid), the regions, and the head's mesh with its report and exports, all in
/// `folder`.
DemoResult run_demo(const std::filesystem::path& folder, Progress& progress, const DemoOptions& options = {});

}  // namespace scanmesh::app

#include "scanmesh/app/operations.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>

#include "output_paths.hpp"
#include "scanmesh/acquisition/scan_journal.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/export/mesh_io.hpp"
#include "scanmesh/grid/echo_file.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/render/draw.hpp"
#include "scanmesh/render/grid_pictures.hpp"
#include "scanmesh/render/region_picture.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

constexpr Rgb8 kLineColour{0, 170, 255};

MeshResult result_of(const MeshProject& project) {
  MeshResult r;
  r.files = project.files();
  r.job = project.job();
  r.summary = project.summary();
  r.regions = project.map().regions.size();
  r.lines = project.lines().lines.size();
  r.nodes = project.mesher().mesh().node_count();
  r.triangles = project.mesher().mesh().triangle_count();
  for (const auto& rep : project.mesher().reports()) r.failed += !rep.failure.empty();
  r.rebuilt_note = project.rebuilt_note();
  r.diagnostics = project.map().diagnostics;
  return r;
}

}  // namespace

ScanInfo scan_info(const fs::path& file) {
  const ScanGrid g = load_grid(file);
  ScanInfo i;
  i.file = file;
  i.format = sniff_grid_format(file);
  i.n_angle = g.n_angle();
  i.n_height = g.n_height();
  i.metadata = g.metadata();
  i.height_top_mm = g.height_at(g.n_height() - 1);
  i.valid_share = g.valid_share();
  const auto [lo, hi] = g.radius_range();
  if (!std::isnan(lo)) {
    i.radius_min_mm = lo;
    i.radius_max_mm = hi;
  }
  return i;
}

ConvertResult convert_scan(const fs::path& input, const fs::path& output) {
  grid_format_for_name(output);  // refuse a bad extension before reading anything
  detail::check_output_file(output, "OUT", "", {{input, "the input"}});
  const ScanGrid g = load_grid(input);
  return {output, save_grid(g, output)};
}

void write_preview(const fs::path& scan, const fs::path& png, const fs::path& lines) {
  detail::check_output_file(png, "-o", "", {{scan, "the scan"}, {lines, "the lines"}});
  const ScanGrid g = load_grid(scan);
  Image depth = render::depth_image(g), texture = render::texture_image(g);
  if (!lines.empty()) {
    const LineSet set = load_line_set(lines);
    render::draw_line_set(depth, set, kLineColour);
    render::draw_line_set(texture, set, kLineColour);
  }
  write_png(render::side_by_side(depth, texture), png);
}

IdealScanResult ideal_scan(const IdealScanRequest& request) {
  grid_format_for_name(request.output);
  sim::FigureMesh mesh;
  std::string what;
  if (request.figure_file.empty() && (request.fit || request.up != sim::UpAxis::z))
    throw ArgumentError("--up and --fit place a --figure-file mesh; the built-in figures stand in place");
  if (request.fit && (request.scale != 1.0 || !request.offset.isZero()))
    throw ArgumentError("--fit chooses the scale and offset itself; give either --fit or --scale/--offset");
  std::optional<sim::Placement> fitted;
  if (!request.figure_file.empty()) {
    mesh = sim::load_figure_mesh(request.figure_file);
    sim::turn_up(mesh, request.up);
    if (request.fit) {
      fitted = sim::fit_placement(mesh, request.options.height_origin_mm,
                                  (request.options.n_height - 1) * request.options.height_step_mm);
    }
    sim::place(mesh, fitted.value_or(sim::Placement{request.scale, request.offset}));
    what = request.figure_file.string();
  } else {
    mesh = sim::make_figure(request.figure);
    what = request.figure;
  }
  ScanGrid grid = sim::ideal_scan(mesh, request.options);
  grid.metadata().notes = "ideal scan of " + what;
  // The lines first: if they cannot be made for this layout, nothing is written.
  // The head has default lines; any other figure gets a line set with none, on this grid, which meshes
  // the whole scan as one region with its voids as holes.
  std::optional<LineSet> lines;
  if (!request.lines.empty() && request.figure == "head" && request.figure_file.empty()) {
    lines = sim::head_default_lines({}, grid.metadata(), grid.n_angle(), grid.n_height());
  } else if (!request.lines.empty()) {
    lines.emplace();
    lines->n_angle = grid.n_angle();
    lines->n_height = grid.n_height();
  }
  IdealScanResult r;
  r.output = request.output;
  r.fitted = fitted;
  r.losses = save_grid(grid, request.output);
  r.n_angle = grid.n_angle();
  r.n_height = grid.n_height();
  r.valid_share = grid.valid_share();
  if (lines) {
    save_line_set(*lines, request.lines);
    r.lines = request.lines;
    r.line_count = lines->lines.size();
  }
  return r;
}

RegionsResult decompose_lines(const fs::path& scan, const fs::path& lines, const fs::path& picture) {
  const ScanGrid grid = load_grid(scan);
  auto set = std::make_shared<LineSet>();
  if (lines.empty()) {
    // No lines: the whole scan is one region, with its voids.
    set->n_angle = grid.n_angle();
    set->n_height = grid.n_height();
  } else {
    *set = load_line_set(lines);
    require_drawn_on(*set, grid, lines, scan);
  }
  const GridSurface surface(grid);
  RegionsResult r;
  r.map = std::make_shared<meshing::RegionMap>(meshing::decompose_regions(*set, &grid, &surface));
  r.lines = set;
  if (!picture.empty()) {
    write_png(render::region_picture(&grid, *r.map), picture);
    r.picture = picture;
  }
  return r;
}

MeshResult mesh_scan(const MeshRequest& request, Progress& progress) {
  formats::MeshJob job;
  job.scan = fs::absolute(request.scan).lexically_normal();
  if (!request.lines.empty()) job.lines = fs::absolute(request.lines).lexically_normal();
  job.mode = request.mode;
  job.seed = request.seed;
  if (!request.cleanup) {
    job.flip_edges = false;
    job.smoothing_iterations = 0;
  }
  std::optional<MeshProject> project;
  {
    const auto stage = progress.stage("mesh", 1, 2);
    project.emplace(MeshProject::create(job, request.output, &progress));
  }
  {
    const auto stage = progress.stage("save", 2, 2);
    project->save(&progress);
  }
  return result_of(*project);
}

RemeshResult remesh_region(const RemeshRequest& request, Progress& progress) {
  std::optional<MeshProject> project;
  {
    const auto stage = progress.stage("open", 1, 3);
    project.emplace(MeshProject::open(request.folder, &progress));
  }
  RemeshResult r;
  {
    const auto stage = progress.stage("remesh", 2, 3);
    r.plan = project->remesh(request.region, request.change, &progress).plan;
  }
  {
    const auto stage = progress.stage("save", 3, 3);
    project->save(&progress);
  }
  r.region = request.region;
  r.mesh = result_of(*project);
  return r;
}

ReportResult read_report(const fs::path& folder) {
  const fs::path file = folder / "mesh.json";
  ReportResult r;
  r.folder = folder;
  r.document = formats::parse_mesh_document(read_file_text(file, formats::MeshJob::kMaxFileBytes), file);
  return r;
}

ExportResult export_mesh(const ExportRequest& request, Progress* progress) {
  if (request.format != "obj" && request.format != "ply" && request.format != "glb")
    throw ArgumentError(
        fmt::format("unknown export format \"{}\": expected obj, ply or glb", request.format));
  ExportResult r;
  const fs::path own = request.folder / fmt::format("mesh.{}", request.format);  // the folder's own file
  const fs::path given = request.file.empty() ? own : request.file;
  if (given.extension() != "." + request.format)
    throw ArgumentError(fmt::format("{}: an {} export needs a file name ending in .{}", given.string(),
                                    request.format, request.format));
  // The file the export replaces, where a link leads: checked against the inputs as that file, and an
  // OBJ's material and texture saved beside it.
  r.file = save_target(given);
  std::error_code ec;
  if (r.file.has_parent_path()) {
    fs::create_directories(r.file.parent_path(), ec);
    if (ec) throw FileError(r.file.parent_path(), "cannot create the folder: " + ec.message());
  }
  // The folder's own file, named by -o or not (any spelling of the path). Without a usable mesh.state the
  // folder's own export would be of another mesh than its mesh.json describes: refused before the job is
  // meshed again, and the export of the job meshed again goes elsewhere.
  std::error_code same_ec;
  const bool into_own =
      request.file.empty() || fs::weakly_canonical(r.file, same_ec) == fs::weakly_canonical(own, same_ec);
  const auto refuse_rebuild = [&](const std::string& why) {
    if (!into_own) return;
    throw ArgumentError(fmt::format(
        "{}: the saved mesh cannot be exported ({}), and exporting the job meshed again to {} would leave "
        "it unlike the folder's mesh.json; run `scanmesh mesh` again to update the folder, or give -o to "
        "write the export elsewhere",
        request.folder.string(), why, r.file.string()));
  };
  const MeshProject project = MeshProject::open(request.folder, progress, refuse_rebuild);
  r.rebuilt_note = project.rebuilt_note();
  // Never over what the mesh was made from, nor over the folder's other files (by any name or link).
  fs::path material = r.file, texture = r.file;  // an OBJ's set, beside it
  material.replace_extension(".mtl");
  texture.replace_extension();
  texture += "-texture.png";
  std::vector<std::pair<fs::path, fs::path>> outputs = {{given, r.file}};  // as named, as written
  if (request.format == "obj")
    outputs.insert(outputs.end(), {{material, save_target(material)}, {texture, save_target(texture)}});
  const auto refuse = [&](const fs::path& input, const std::string& what) {
    for (const auto& [named, written] : outputs)
      if (!input.empty() && detail::same_file(written, input))
        throw ArgumentError(fmt::format("-o {}: {} is {}: the export would overwrite it; give another file",
                                        given.string(), named.string(), what));
  };
  refuse(project.job().scan,
         fmt::format("the scan {}, which the mesh was made from", project.job().scan.string()));
  refuse(project.job().lines,
         fmt::format("the lines {}, which the mesh was made from", project.job().lines.string()));
  // The folder's own export file itself, by its name (not by where it leads: a link there to mesh.state
  // must not make mesh.state the export's to overwrite).
  for (const fs::path& file : project.files().all())
    if (file != own &&
        !(request.format == "obj" && (file == project.files().material || file == project.files().texture)))
      refuse(file, fmt::format("the mesh folder's {}", file.filename().string()));
  const meshing::TriangleMesh& mesh = project.mesher().mesh();
  const std::vector<std::string> names = project.region_names();
  AtomicFileSet set;
  if (request.format == "obj") {
    // The texture and the material beside the OBJ, named after it, so the export is complete wherever it
    // is written; all three saved as one.
    set.add(texture, encode_png_bytes(render::texture_image(project.grid())));
    set.add(material, formats::mtl_text(texture.filename().string()));
    set.add(r.file, formats::obj_text(mesh, names, material.filename().string()));
    r.written = {r.file, material, texture};
  } else if (request.format == "ply") {
    set.add(r.file, formats::ply_bytes(mesh, names));
    r.written = {r.file};
  } else {
    const std::vector<std::uint8_t> png = encode_png_bytes(render::texture_image(project.grid()));
    set.add(r.file, formats::glb_bytes(mesh, names, png, project.line_ids()));
    r.written = {r.file};
  }
  check_progress(progress);
  set.commit();
  std::vector<int> regions = mesh.triangle_region;
  std::sort(regions.begin(), regions.end());
  regions.erase(std::unique(regions.begin(), regions.end()), regions.end());
  r.nodes = mesh.node_count();
  r.triangles = mesh.triangle_count();
  r.regions = regions.size();
  for (std::size_t s = 0; s < mesh.segment_nodes.size() && s < mesh.segment_line.size(); ++s) {
    r.line_chains += mesh.segment_line[s] >= 0 && mesh.segment_nodes[s].size() >= 2;
  }
  for (const auto& rep : project.mesher().reports()) {
    if (!rep.failure.empty()) r.failures.push_back(rep.failure);
  }
  return r;
}

DemoResult run_demo(const fs::path& out, Progress& progress, const DemoOptions& options) {
  constexpr int kSteps = 7;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw FileError(out, "cannot create the results folder: " + ec.message());
  DemoResult d;
  {
    const auto stage = progress.stage("devices", 1, kSteps);
    d.devices = check_simulated_devices();
  }
  // The appliance as it ships, the head on its turntable; machine time at 20x the wall clock, so that
  // the turns take what the camera's frames take.
  sim::ScannerSimOptions appliance = sim::appliance_options("head");
  appliance.motion.time_scale = 20.0;
  drivers::DeviceConfig timing;
  timing.motion.heartbeat_ms = 50;
  timing.motion.watchdog_ms = 2000;
  // The simulated camera builds the head's ray-tracing scene at its first frame: seconds on a slow or
  // instrumented build, where a real head's 1 s timeout would call it a fault.
  timing.head.timeout_ms = 30000;
  const auto session = ScannerSession::open_simulator(std::make_unique<sim::ScannerSim>(appliance), timing);
  d.calibration_file = options.calibration;
  if (d.calibration_file.empty()) {
    const auto stage = progress.stage("calibrate", 2, kSteps);
    ScannerCalibrationRequest request;
    request.output = out / "calibration.json";
    request.pictures = out / "calibration-pictures";
    d.calibration = calibrate_scanner(*session, request, {}, progress);
    if (d.calibration.verdict == acquisition::Verdict::failed)
      throw DeviceError(DeviceFault::refused, "the simulated appliance did not calibrate");
    d.calibration_file = request.output;
  }
  ScanGrid grid;
  d.scan = out / "head.scan";
  {
    const auto stage = progress.stage("scan", 3, kSteps);
    ScanRequest request;
    request.output = d.scan;
    request.calibration = d.calibration_file;
    request.plan.n_angle = options.columns;
    request.plan.texture_views = std::max(1, options.columns / 32);
    request.notes = "the simulated appliance's scan of the head";
    // A journal left by an interrupted demo is completed, not refused: the demo is run again as it is.
    request.resume = fs::exists(acquisition::journal_path(d.scan));
    d.scan_result = run_scan(*session, request, progress);
    grid = load_scan(d.scan);
    d.n_angle = grid.n_angle();
    d.n_height = grid.n_height();
    d.valid_share = grid.valid_share();
  }
  LineSet lines;
  const sim::HeadParams params;
  {
    const auto stage = progress.stage("save scan", 4, kSteps);
    const auto t = Clock::now();
    d.echo = out / "head.echo";
    d.lines = out / "head.lines.json";
    d.echo_losses = save_echo(grid, d.echo);
    lines = sim::head_default_lines(params, grid.metadata(), grid.n_angle(), grid.n_height());
    save_line_set(lines, d.lines);
    d.line_count = lines.lines.size();
    d.save_ms = ms_since(t);
  }
  {
    const auto stage = progress.stage("pictures", 5, kSteps);
    const auto t = Clock::now();
    d.preview = out / "head-preview.png";
    d.lines_picture = out / "head-lines.png";
    write_png(render::side_by_side(render::depth_image(grid), render::texture_image(grid)), d.preview);
    Image over = render::texture_image(grid);
    render::draw_line_set(over, lines, kLineColour);
    write_png(over, d.lines_picture);
    d.pictures_ms = ms_since(t);
  }
  {
    const auto stage = progress.stage("regions", 6, kSteps);
    const auto t = Clock::now();
    const GridSurface surface(grid);
    d.regions = std::make_shared<meshing::RegionMap>(meshing::decompose_regions(lines, &grid, &surface));
    d.regions_picture = out / "head-regions.png";
    write_png(render::region_picture(&grid, *d.regions), d.regions_picture);
    d.regions_ms = ms_since(t);
  }
  {
    const auto stage = progress.stage("mesh", 7, kSteps);
    const auto t = Clock::now();
    MeshRequest request;
    request.scan = d.scan;
    request.lines = d.lines;
    request.output = out / "mesh";
    d.mesh = mesh_scan(request, progress);
    d.mesh_ms = ms_since(t);
  }
  d.last_frame_to_mesh_ms = d.scan_result.build_ms + d.scan_result.save_ms + d.mesh_ms;
  return d;
}

}  // namespace scanmesh::app

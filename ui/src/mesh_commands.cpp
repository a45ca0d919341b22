// `scanmesh mesh` and `scanmesh remesh`: the animation mesh of a scan, and one region of it again.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>

#include "commands.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/export/mesh_io.hpp"
#include "scanmesh/export/mesh_job.hpp"
#include "scanmesh/grid/grid_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/render/grid_pictures.hpp"
#include "scanmesh/render/mesh_picture.hpp"
#include "scanmesh/render/mesh_render.hpp"

namespace scanmesh::ui {
namespace {

namespace fs = std::filesystem;
using meshing::RegionMesher;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

nlohmann::json quality_json(const meshing::QualitySummary& q) {
  return {{"nodes", q.nodes},
          {"triangles", q.triangles},
          {"gamma_mean", q.gamma_mean},
          {"gamma_min", q.gamma_min},
          {"share_gamma_above_0_9", q.share_gamma_above_0_9},
          {"min_angle_deg", q.min_angle_deg},
          {"max_angle_deg", q.max_angle_deg},
          {"edge_conformance", q.edge_conformance}};
}

nlohmann::json approximation_json(const meshing::ApproximationError& e) {
  return {{"mesh_to_surface_max_mm", e.mesh_to_surface_max_mm},
          {"mesh_to_surface_rms_mm", e.mesh_to_surface_rms_mm},
          {"surface_to_mesh_max_mm", e.surface_to_mesh_max_mm},
          {"surface_to_mesh_rms_mm", e.surface_to_mesh_rms_mm},
          {"hausdorff_mm", e.hausdorff_mm},
          {"samples", e.samples},
          {"spacing_mm", e.spacing_mm}};
}

template <class T>
T value_or(const std::map<int, T>& map, int key) {
  const auto it = map.find(key);
  return it == map.end() ? T{} : it->second;
}

}  // namespace

MeshMeasures measure_mesh(const RegionMesher& m) {
  MeshMeasures r;
  double smallest = std::numeric_limits<double>::infinity();
  for (const auto& rep : m.reports()) {
    if (rep.meshed && rep.plan.target_edge_mm > 0) smallest = std::min(smallest, rep.plan.target_edge_mm);
  }
  r.spacing_mm = std::isfinite(smallest) ? smallest / 4 : 1.0;
  const auto approximation = meshing::approximation_error_by_region(m.mesh(), m.surface(), r.spacing_mm);
  for (const auto& rep : m.reports()) {
    if (!rep.meshed) continue;
    r.quality[rep.region] = meshing::measure_quality(m.mesh(), rep.region);
    r.approximation[rep.region] = value_or(approximation.regions, rep.region);
    r.line_conformance_mm[rep.region] =
        meshing::line_conformance_mm(m.mesh(), m.map(), m.surface(), r.spacing_mm, rep.region);
  }
  r.total_quality = meshing::measure_quality(m.mesh());
  r.total_approximation = approximation.total;
  r.total_line_conformance_mm = meshing::line_conformance_mm(m.mesh(), m.map(), m.surface(), r.spacing_mm);
  return r;
}

nlohmann::json summary_json(const RegionMesher& m, const MeshMeasures& measures,
                            const std::map<std::string, double>& stage_ms) {
  using nlohmann::json;
  json regions = json::array();
  for (const auto& rep : m.reports()) {
    const meshing::Region& r = m.map().regions[std::size_t(rep.region)];
    json entry = {{"id", rep.region},
                  {"name", rep.name},
                  {"role", r.is_void ? "void" : to_string(r.role)},
                  {"meshed", rep.meshed}};
    if (!rep.failure.empty()) entry["failure"] = rep.failure;
    if (rep.meshed) {
      entry["mode"] = meshing::to_string(rep.plan.mode);
      entry["seed"] = rep.plan.seed;
      entry["target_edge_mm"] = rep.plan.target_edge_mm;
      entry["new_nodes"] = rep.nodes;
      entry["quality"] = quality_json(value_or(measures.quality, rep.region));
      entry["approximation_error"] = approximation_json(value_or(measures.approximation, rep.region));
      entry["line_conformance_mm"] = value_or(measures.line_conformance_mm, rep.region);
      entry["front"] = {{"steps", rep.steps},           {"chose_r", rep.chose_r},
                        {"chose_s", rep.chose_s},       {"r_not_built", rep.r_not_built},
                        {"r_died", rep.r_died},         {"r_too_close", rep.r_too_close},
                        {"r_captured", rep.r_captured}, {"r_over_tolerance", rep.r_over_tolerance},
                        {"r_lowered", rep.r_lowered},   {"r_planar", rep.r_planar},
                        {"s_forced", rep.s_forced},     {"front_joins", rep.front_joins},
                        {"flips", rep.flips},           {"smoothing_moves", rep.smoothing_moves}};
      entry["error_bound"] = {{"max_error_mm", rep.error_bound_mm},
                              {"checked_error_mm", rep.error_mm},
                              {"refinements", rep.refinements},
                              {"holds", rep.error_note.empty()}};
      if (!rep.error_note.empty()) entry["error_bound"]["note"] = rep.error_note;
      entry["ms"] = rep.seconds * 1e3;
    }
    regions.push_back(entry);
  }
  json total = quality_json(measures.total_quality);
  total["approximation_error"] = approximation_json(measures.total_approximation);
  total["line_conformance_mm"] = measures.total_line_conformance_mm;
  return {{"regions", regions}, {"total", total}, {"stages_ms", stage_ms}};
}

void print_mesh_table(std::ostream& out, const RegionMesher& m, const MeshMeasures& measures) {
  out << fmt::format(
      "{:>3}  {:<18} {:<8} {:>6} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6} {:>9} {:>7} {:>7} {:>7} {:>7}\n", "id",
      "region", "mode", "edge", "nodes", "tris", "gamma", ">0.9", "min ang", "conf", "hausdorff", "rms m-s",
      "rms s-m", "line", "ms");
  auto row_end = [](const meshing::ApproximationError& e, double line) {
    return fmt::format("{:>9.3f} {:>7.3f} {:>7.3f} {:>7.3f}", e.hausdorff_mm, e.mesh_to_surface_rms_mm,
                       e.surface_to_mesh_rms_mm, line);
  };
  for (const auto& rep : m.reports()) {
    if (!rep.meshed) {
      if (!rep.failure.empty())
        out << fmt::format("{:>3}  {:<18} not meshed: {}\n", rep.region, rep.name, rep.failure);
      continue;
    }
    const auto q = value_or(measures.quality, rep.region);
    out << fmt::format(
        "{:>3}  {:<18} {:<8} {:>6.1f} {:>7} {:>7} {:>6.3f} {:>5.0f}% {:>7.1f} {:>5.0f}% {} {:>7.1f}\n",
        rep.region, rep.name, meshing::to_string(rep.plan.mode), rep.plan.target_edge_mm, q.nodes,
        q.triangles, q.gamma_mean, 100 * q.share_gamma_above_0_9, q.min_angle_deg, 100 * q.edge_conformance,
        row_end(value_or(measures.approximation, rep.region),
                value_or(measures.line_conformance_mm, rep.region)),
        rep.seconds * 1e3);
  }
  const auto& q = measures.total_quality;
  out << fmt::format("     {:<18} {:<8} {:>6} {:>7} {:>7} {:>6.3f} {:>5.0f}% {:>7.1f} {:>5.0f}% {}\n",
                     "whole mesh", "", "", q.nodes, q.triangles, q.gamma_mean, 100 * q.share_gamma_above_0_9,
                     q.min_angle_deg, 100 * q.edge_conformance,
                     row_end(measures.total_approximation, measures.total_line_conformance_mm));
  out << fmt::format(
      "(distances in mm: hausdorff two-sided max, rms mesh->surface and surface->mesh, line "
      "conformance; sampled every {:.2f} mm)\n",
      measures.spacing_mm);
  std::size_t refined = 0, held = 0, checked = 0;
  for (const auto& rep : m.reports()) {
    if (!rep.meshed || !(rep.error_bound_mm > 0)) continue;
    ++checked;
    refined += rep.refinements > 0;
    held += rep.error_note.empty();
  }
  if (checked > 0) {
    out << fmt::format("error bounds: {} of {} regions hold their max_error_mm, {} refined to it\n", held,
                       checked, refined);
  }
  for (const auto& rep : m.reports()) {
    if (rep.meshed && !rep.error_note.empty()) out << fmt::format("  {}\n", rep.error_note);
  }
}

formats::MeshJob read_mesh_job(const fs::path& dir) {
  const fs::path summary = dir / "mesh.json";
  return formats::parse_mesh_job(read_file_text(summary, formats::MeshJob::kMaxFileBytes), summary);
}

LoadedMesh load_mesh(const formats::MeshJob& job, const fs::path& job_file, std::ostream& out) {
  LoadedMesh m;
  auto t = Clock::now();
  m.grid = std::make_unique<ScanGrid>(load_grid(job.scan));
  m.lines = std::make_unique<LineSet>(load_line_set(job.lines));
  if (m.lines->n_angle != m.grid->n_angle() || m.lines->n_height != m.grid->n_height()) {
    throw FileError(job.lines,
                    fmt::format("drawn on a {} x {} grid, but {} is {} x {}", m.lines->n_angle,
                                m.lines->n_height, job.scan.string(), m.grid->n_angle(), m.grid->n_height()));
  }
  m.surface = std::make_unique<GridSurface>(*m.grid);
  m.stage_ms["load"] = ms_since(t);
  t = Clock::now();
  m.map = std::make_unique<meshing::RegionMap>(
      meshing::decompose_regions(*m.lines, m.grid.get(), m.surface.get()));
  m.stage_ms["regions"] = ms_since(t);
  if (m.map->has_errors()) {
    print_region_table(out, *m.map);
    throw FileError(job.lines, "the line set has errors (listed above)");
  }
  meshing::MesherOptions options;
  try {
    options = job.options(*m.map);
  } catch (const ArgumentError& e) {
    throw FileError(job_file, e.what());
  }
  t = Clock::now();
  m.mesher = std::make_unique<RegionMesher>(*m.map, *m.surface, options);
  m.stage_ms["mesh"] = ms_since(t);
  return m;
}

MeshRunResult run_mesh_job(const formats::MeshJob& job, const fs::path& out_dir, std::ostream& out) {
  LoadedMesh loaded = load_mesh(job, out_dir / "mesh.json", out);
  std::map<std::string, double>& stage_ms = loaded.stage_ms;
  const ScanGrid& grid = *loaded.grid;
  const meshing::RegionMap& map = *loaded.map;
  const RegionMesher& mesher = *loaded.mesher;
  out << fmt::format("[1/3] {} regions from {} lines ({:.0f} ms)\n", map.regions.size(),
                     loaded.lines->lines.size(), stage_ms["load"] + stage_ms["regions"]);
  out << fmt::format("[2/3] meshed in {} mode: {} nodes, {} triangles ({:.0f} ms)\n", to_string(job.mode),
                     mesher.mesh().node_count(), mesher.mesh().triangle_count(), stage_ms["mesh"]);

  auto t = Clock::now();
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw FileError(out_dir, "cannot create the output folder: " + ec.message());
  MeshRunResult result;
  result.obj = out_dir / "mesh.obj";
  result.summary = out_dir / "mesh.json";
  result.picture = out_dir / "mesh-quality.png";
  std::vector<std::string> names;
  for (const auto& r : map.regions) names.push_back(r.name);
  const Image texture = render::texture_image(grid);
  result.texture = out_dir / "mesh-texture.png";
  write_png(texture, result.texture);
  formats::write_obj(result.obj, mesher.mesh(), names, result.texture.filename().string());
  result.ply = out_dir / "mesh.ply";
  formats::write_ply(result.ply, mesher.mesh(), names);
  result.glb = out_dir / "mesh.glb";
  std::vector<std::string> line_ids;
  for (const auto& line : loaded.lines->lines) line_ids.push_back(line.id);
  formats::write_glb(result.glb, mesher.mesh(), names, &texture, line_ids);
  write_png(render::mesh_picture(mesher.mesh(), &texture, 2), result.picture);
  for (const auto& view : render::standard_views()) {
    result.views.push_back(out_dir / fmt::format("mesh-view-{}.png", view.name));
    write_png(render::render_mesh(mesher.mesh(), view), result.views.back());
  }
  stage_ms["write"] = ms_since(t);
  t = Clock::now();
  const MeshMeasures measures = measure_mesh(mesher);
  stage_ms["measure"] = ms_since(t);
  nlohmann::json doc = {{"format", "scanmesh-mesh"},
                        {"version", formats::MeshJob::kFormatVersion},
                        {"job", nlohmann::json::parse(formats::mesh_job_json(job))},
                        {"summary", summary_json(mesher, measures, stage_ms)}};
  atomic_write_file(result.summary, doc.dump(1) + "\n");
  out << fmt::format(
      "[3/3] wrote the mesh, its summary, its quality picture and {} views ({:.0f} ms; measured in {:.0f} "
      "ms)\n\n",
      result.views.size(), stage_ms["write"], stage_ms["measure"]);
  print_mesh_table(out, mesher, measures);
  for (const auto& rep : mesher.reports()) result.failed += !rep.failure.empty();
  result.triangles = mesher.mesh().triangle_count();
  return result;
}

void add_mesh_commands(CLI::App& app, Action& action) {
  {
    auto* cmd =
        app.add_subcommand("mesh", "Mesh a scan along its animation lines: OBJ with UVs, summary, picture");
    auto job = std::make_shared<formats::MeshJob>();
    auto scan = std::make_shared<std::string>(), lines = std::make_shared<std::string>();
    auto dir = std::make_shared<std::string>(), mode = std::make_shared<std::string>("rotative");
    auto raw = std::make_shared<bool>(false);
    cmd->add_option("SCAN", *scan, "The scan (.scan or Echo)")->required();
    cmd->add_option("LINES", *lines, "Its animation lines (JSON line set)")->required();
    cmd->add_option("-o,--output", *dir, "Folder for mesh.obj, mesh.json and mesh-quality.png")->required();
    cmd->add_option("--mode", *mode,
                    "Construction of new nodes: 2d (index space) or rotative (on the surface)")
        ->check(CLI::IsMember({"2d", "rotative"}))
        ->capture_default_str();
    cmd->add_option("--seed", job->seed, "Mixed into every region's seed; the same seed gives the same mesh")
        ->capture_default_str();
    cmd->add_flag("--no-cleanup", *raw,
                  "Keep the advancing front's triangles as they are (no flips, no smoothing)");
    cmd->callback([&action, job, scan, lines, dir, mode, raw] {
      action = [job, scan, lines, dir, mode, raw](CommandContext& ctx) {
        formats::MeshJob j = *job;
        j.scan = fs::absolute(*scan).lexically_normal();
        j.lines = fs::absolute(*lines).lexically_normal();
        j.mode = meshing::parse_construction_mode(*mode);
        if (*raw) {
          j.flip_edges = false;
          j.smoothing_iterations = 0;
        }
        const MeshRunResult r = run_mesh_job(j, *dir, ctx.out);
        ctx.out << fmt::format("\nmesh      {}\nsummary   {}\npicture   {}\n", r.obj.string(),
                               r.summary.string(), r.picture.string());
        if (r.failed > 0)
          throw FileError(*lines, fmt::format("{} region(s) could not be meshed (listed above); the mesh has "
                                              "holes there",
                                              r.failed));
      };
    });
  }
  {
    auto* cmd = app.add_subcommand(
        "remesh", "Mesh one region of a saved mesh again; every other region stays as it is");
    auto dir = std::make_shared<std::string>(), region = std::make_shared<std::string>();
    auto seed = std::make_shared<std::optional<std::uint64_t>>();
    auto edge = std::make_shared<std::optional<double>>();
    auto mode = std::make_shared<std::optional<std::string>>();
    cmd->add_option("OUT_DIR", *dir, "A folder written by `scanmesh mesh`")->required();
    cmd->add_option("--region", *region, "The region's name (as `scanmesh regions` lists it)")->required();
    cmd->add_option("--seed", *seed, "Another seed for the region's random front-edge choice");
    cmd->add_option("--edge", *edge, "Another target edge length inside the region, mm")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--mode", *mode, "Another construction mode for the region")
        ->check(CLI::IsMember({"2d", "rotative"}));
    cmd->callback([&action, dir, region, seed, edge, mode] {
      action = [dir, region, seed, edge, mode](CommandContext& ctx) {
        formats::MeshJob job = read_mesh_job(*dir);
        // The region's current plan: its saved one, or the default the job gives it.
        const ScanGrid grid = load_grid(job.scan);
        const LineSet lines = load_line_set(job.lines);
        const GridSurface surface(grid);
        const meshing::RegionMap map = meshing::decompose_regions(lines, &grid, &surface);
        const meshing::Region* r = map.find_region(*region);
        if (r == nullptr) {
          std::string known;
          for (const auto& x : map.regions) {
            if (!x.is_void && x.role != RegionRole::hole) known += (known.empty() ? "" : ", ") + x.name;
          }
          throw ArgumentError(
              fmt::format("no region '{}' in {} (meshed regions: {})", *region, job.lines.string(), known));
        }
        if (r->is_void || r->role == RegionRole::hole)
          throw ArgumentError(
              fmt::format("region '{}' is {}: it is not meshed", r->name, r->is_void ? "a void" : "a hole"));
        meshing::RegionPlan plan =
            job.plans.count(r->name) ? job.plans.at(r->name) : meshing::default_plan(*r, job.options(map));
        if (*seed) plan.seed = **seed;
        if (*edge) plan.target_edge_mm = **edge;
        if (*mode) plan.mode = meshing::parse_construction_mode(**mode);
        job.plans[r->name] = plan;
        ctx.out << fmt::format(
            "remeshing '{}' ({} mode, seed {}, edge {:.2f} mm); every other region stays as it is\n", r->name,
            to_string(plan.mode), plan.seed, plan.target_edge_mm);
        const MeshRunResult res = run_mesh_job(job, *dir, ctx.out);
        ctx.out << fmt::format("\nmesh      {}\nsummary   {}\npicture   {}\n", res.obj.string(),
                               res.summary.string(), res.picture.string());
        if (res.failed > 0)
          throw FileError(job.lines, fmt::format("{} region(s) could not be meshed", res.failed));
      };
    });
  }
}

}  // namespace scanmesh::ui

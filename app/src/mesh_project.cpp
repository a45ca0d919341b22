#include "scanmesh/app/mesh_project.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <mutex>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/base/parallel.hpp"
#include "scanmesh/base/section_file.hpp"
#include "scanmesh/export/mesh_io.hpp"
#include "scanmesh/export/mesh_state.hpp"
#include "scanmesh/grid/grid_file.hpp"
#include "scanmesh/render/grid_pictures.hpp"
#include "scanmesh/render/mesh_picture.hpp"
#include "scanmesh/render/mesh_render.hpp"

namespace scanmesh::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using meshing::RegionMesher;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

constexpr std::uint64_t kMaxTextureBytes = 256u << 20;

}  // namespace

namespace {

// The measures' per-triangle samples in mesh order (regions follow each other in id order there), or none
// when they do not cover the mesh.
std::vector<meshing::TriangleError> flat_errors(const meshing::TriangleMesh& mesh,
                                                const meshing::MeshMeasures& m) {
  std::vector<meshing::TriangleError> out;
  out.reserve(mesh.triangles.size());
  std::map<int, std::size_t> next;
  for (const int region : mesh.triangle_region) {
    const auto it = m.triangle_errors.find(region);
    std::size_t& k = next[region];
    if (it == m.triangle_errors.end() || k >= it->second.size()) return {};
    out.push_back(it->second[k++]);
  }
  return out;
}

// The saved per-triangle samples split by region, when they fit the mesh.
std::map<int, std::vector<meshing::TriangleError>> split_errors(
    const meshing::TriangleMesh& mesh, const std::vector<meshing::TriangleError>& flat) {
  std::map<int, std::vector<meshing::TriangleError>> out;
  if (flat.size() != mesh.triangles.size()) return out;
  for (std::size_t t = 0; t < flat.size(); ++t) out[mesh.triangle_region[t]].push_back(flat[t]);
  return out;
}

}  // namespace

MeshFiles MeshFiles::in(const fs::path& dir) {
  MeshFiles f;
  f.dir = dir;
  f.document = dir / "mesh.json";
  f.state = dir / "mesh.state";
  f.obj = dir / "mesh.obj";
  f.material = dir / "mesh.mtl";
  f.texture = dir / "mesh-texture.png";
  f.ply = dir / "mesh.ply";
  f.glb = dir / "mesh.glb";
  f.picture = dir / "mesh-quality.png";
  for (const auto& view : render::standard_views())
    f.views.push_back(dir / fmt::format("mesh-view-{}.png", view.name));
  return f;
}

std::vector<fs::path> MeshFiles::all() const {
  std::vector<fs::path> files = {document, state, obj, material, texture, ply, glb, picture};
  files.insert(files.end(), views.begin(), views.end());
  return files;
}

struct MeshProject::Parts {
  MeshFiles files;
  // A folder create made: removed again when the project ends and it is still empty (a cancelled or
  // failed run, or a project never saved), so such a run leaves nothing behind. Declared before the lock,
  // so it is removed after the lock is released.
  struct MadeFolder {
    fs::path dir;
    MadeFolder() = default;
    MadeFolder(const MadeFolder&) = delete;
    MadeFolder& operator=(const MadeFolder&) = delete;
    ~MadeFolder() {
      if (dir.empty()) return;
      std::error_code ec;
      if (fs::is_empty(dir, ec) && !ec) fs::remove(dir, ec);
    }
  } made_folder;
  std::optional<FolderLock> lock;  // held from create / open until the project ends
  formats::MeshJob job;
  std::unique_ptr<ScanGrid> grid;
  std::unique_ptr<LineSet> lines;
  std::unique_ptr<GridSurface> surface;
  std::unique_ptr<meshing::RegionMap> map;
  std::unique_ptr<RegionMesher> mesher;  // borrows *map and *surface
  meshing::MeshMeasures measures;
  std::vector<formats::MeshEdit> edits;
  FileFingerprint scan_fp, lines_fp;
  std::map<std::string, double> stage_ms;
  formats::MeshSummary summary;
  std::vector<std::uint8_t> texture_png;  // mesh-texture.png's bytes
  bool texture_saved = false;             // files.texture holds texture_png already
  std::string rebuilt_note;

  void load_inputs(Progress* progress);
  // What the regions come from, for an error to name: the lines file, or the scan when the job has none.
  const fs::path& lines_source() const { return job.lines.empty() ? job.scan : job.lines; }
  meshing::MesherOptions options() const;
  void mesh(Progress* progress);
  void refresh_summary();
  // An edit's measures are taken when they are needed (the summary, a save), so a save makes them beside
  // its pictures; at most one edit waits.
  std::optional<meshing::MeshChange> pending;
  void measure_pending(Progress* progress);
};

void MeshProject::Parts::measure_pending(Progress* progress) {
  if (!pending) return;
  const auto t = Clock::now();
  measures = meshing::update_measures(*mesher, std::move(measures), *pending, progress);
  pending.reset();
  stage_ms["measure"] = ms_since(t);
  refresh_summary();
}

void MeshProject::Parts::load_inputs(Progress* progress) {
  auto t = Clock::now();
  {
    std::optional<Progress::Scope> stage;
    if (progress != nullptr) stage.emplace(progress->stage("load", 1, 4));
    grid = std::make_unique<ScanGrid>(load_grid(job.scan));
    scan_fp = fingerprint_file(job.scan);
    if (job.lines.empty()) {
      // No lines: one region, the whole scan, with its voids as holes.
      lines = std::make_unique<LineSet>();
      lines->n_angle = grid->n_angle();
      lines->n_height = grid->n_height();
    } else {
      lines = std::make_unique<LineSet>(load_line_set(job.lines));
      require_drawn_on(*lines, *grid, job.lines, job.scan);
      lines_fp = fingerprint_file(job.lines);
    }
    surface = std::make_unique<GridSurface>(*grid);
  }
  stage_ms["load"] = ms_since(t);
  t = Clock::now();
  {
    std::optional<Progress::Scope> stage;
    if (progress != nullptr) stage.emplace(progress->stage("regions", 2, 4));
    map = std::make_unique<meshing::RegionMap>(meshing::decompose_regions(*lines, grid.get(), surface.get()));
  }
  stage_ms["regions"] = ms_since(t);
  if (map->has_errors()) throw LineSetErrors(lines_source(), std::make_shared<meshing::RegionMap>(*map));
  if (std::none_of(map->regions.begin(), map->regions.end(),
                   [](const meshing::Region& r) { return r.meshed(); })) {
    const auto holes = std::count_if(map->regions.begin(), map->regions.end(),
                                     [](const meshing::Region& r) { return !r.is_void; });
    if (holes > 0) {
      // The line set made every region of the scan a hole (its labels' or its defaults' role).
      const auto voids = std::ptrdiff_t(map->regions.size()) - holes;
      throw FileError(
          lines_source(),
          fmt::format(
              "nothing to mesh: the line set makes every region a hole ({} hole{}{}); give "
              "a region the role \"mesh\"",
              holes, holes == 1 ? "" : "s",
              voids > 0 ? fmt::format(" and {} void{}", voids, voids == 1 ? "" : "s") : std::string()));
    }
    throw FileError(
        job.scan,
        fmt::format("nothing to mesh: every region is a void or a hole ({:.1f} % of the samples are "
                    "valid; a mesh needs cells of four valid samples off the axis)",
                    100.0 * grid->valid_share()));
  }
}

meshing::MesherOptions MeshProject::Parts::options() const {
  try {
    return job.options(*map);
  } catch (const ArgumentError& e) {
    throw FileError(files.document, e.what());
  }
}

void MeshProject::Parts::mesh(Progress* progress) {
  const meshing::MesherOptions o = options();
  auto t = Clock::now();
  {
    std::optional<Progress::Scope> stage;
    if (progress != nullptr) stage.emplace(progress->stage("mesh", 3, 4));
    try {
      mesher = std::make_unique<RegionMesher>(*map, *surface, o, progress);
    } catch (const ArgumentError& e) {
      // The boundary cannot be placed on this scan (a line through a void): a problem of the inputs.
      throw FileError(lines_source(), fmt::format("{} (on {})", e.what(), job.scan.string()));
    }
  }
  stage_ms["mesh"] = ms_since(t);
  t = Clock::now();
  {
    std::optional<Progress::Scope> stage;
    if (progress != nullptr) stage.emplace(progress->stage("measure", 4, 4));
    measures = meshing::measure_mesh(*mesher, progress);
  }
  stage_ms["measure"] = ms_since(t);
}

void MeshProject::Parts::refresh_summary() {
  const fs::path state_file = summary.state_file;
  const FileFingerprint state_fp = summary.state;
  summary = formats::make_summary(*map, mesher->reports(), measures);
  summary.stages_ms = stage_ms;
  summary.edits = edits;
  summary.scan = scan_fp;
  summary.lines = lines_fp;
  summary.state_file = state_file.string();
  summary.state = state_fp;
}

MeshProject::MeshProject(std::unique_ptr<Parts> parts) : p_(std::move(parts)) {}
MeshProject::MeshProject(MeshProject&&) noexcept = default;
MeshProject& MeshProject::operator=(MeshProject&&) noexcept = default;
MeshProject::~MeshProject() = default;

namespace {

// Makes the folder (so an unusable output is found before any work) and locks it.
FolderLock prepare_folder(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw FileError(dir, "is a file, not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw FileError(dir, "cannot create the output folder: " + ec.message());
  return FolderLock(dir);
}

// An input that is one of the files the folder is written with would be overwritten by the save.
void refuse_overwriting(const fs::path& input, const MeshFiles& files) {
  std::error_code ec;
  const fs::path in = fs::weakly_canonical(input, ec);
  for (const fs::path& out : files.all()) {
    if (fs::weakly_canonical(out, ec) == in)
      throw FileError(
          input, fmt::format("is {}, one of the files the mesh is saved as; choose another output folder",
                             out.string()));
  }
}

}  // namespace

MeshProject MeshProject::create(formats::MeshJob job, const fs::path& dir, Progress* progress) {
  auto p = std::make_unique<Parts>();
  p->files = MeshFiles::in(dir);
  p->job = std::move(job);
  refuse_overwriting(p->job.scan, p->files);
  if (!p->job.lines.empty()) refuse_overwriting(p->job.lines, p->files);
  std::error_code ec;
  const bool existed = fs::exists(dir, ec);
  p->lock.emplace(prepare_folder(dir));
  if (!existed) p->made_folder.dir = dir;
  p->load_inputs(progress);
  p->mesh(progress);
  p->refresh_summary();
  return MeshProject(std::move(p));
}

MeshProject MeshProject::open(const fs::path& dir, Progress* progress,
                              const std::function<void(const std::string& why)>& before_rebuild) {
  auto p = std::make_unique<Parts>();
  p->files = MeshFiles::in(dir);
  const formats::MeshDocument doc = formats::parse_mesh_document(
      read_file_text(p->files.document, formats::MeshJob::kMaxFileBytes), p->files.document);
  p->lock.emplace(dir);
  p->job = doc.job;
  p->load_inputs(progress);
  std::optional<Progress::Scope> stage;
  if (progress != nullptr) stage.emplace(progress->stage("restore", 3, 4));
  const auto t = Clock::now();
  // The saved state, when it is the one mesh.json was saved with, its inputs are unchanged and its job is
  // mesh.json's job. Then the state's own copy of the summary is believed, not mesh.json's.
  const formats::MeshSummary& saved = doc.summary;
  std::string why;
  std::optional<formats::MeshState> state;
  std::error_code ec;
  const fs::path state_path = dir / saved.state_file;
  if (saved.state_file.empty()) {
    why = "the folder holds no saved mesh state (it was made by an earlier version)";
  } else if (!fs::exists(state_path, ec)) {
    why = fmt::format("{} is missing", state_path.string());
  } else {
    try {
      const std::vector<std::uint8_t> bytes = read_file_bytes(state_path, formats::MeshState::kMaxFileBytes);
      if (!(fingerprint_bytes(bytes) == saved.state)) {
        why = fmt::format("{} is not the one mesh.json was saved with", state_path.string());
      } else {
        state = formats::decode_mesh_state(bytes, state_path);
        // The job first: a hand-edited job (lines added or taken away) is what changed, not its files.
        if (formats::mesh_job_json(state->job) != formats::mesh_job_json(p->job)) {
          why = fmt::format("the job in {} was edited since the mesh was saved", p->files.document.string());
        } else if (!(state->scan == p->scan_fp)) {
          why = fmt::format("{} changed since the mesh was saved", p->job.scan.string());
        } else if (!(state->lines == p->lines_fp)) {
          why = fmt::format("{} changed since the mesh was saved", p->job.lines.string());
        }
        if (!why.empty()) state.reset();
      }
    } catch (const FileError& e) {
      why = e.what();
    }
  }
  if (state) {
    try {
      p->mesher = std::make_unique<RegionMesher>(
          RegionMesher::restore(*p->map, *p->surface, p->options(), std::move(state->snapshot)));
      p->measures = state->summary.measures();
      if (state->sample_spacing_mm == p->measures.spacing_mm) {
        p->measures.triangle_errors = split_errors(p->mesher->mesh(), state->triangle_errors);
      }
      p->edits = state->summary.edits;
      p->summary.state_file = saved.state_file;
      p->summary.state = saved.state;
      p->stage_ms["restore"] = ms_since(t);
    } catch (const ArgumentError& e) {
      why = fmt::format("{}: {}", state_path.string(), e.what());
      p->mesher.reset();
    }
  }
  if (!p->mesher) {
    if (before_rebuild) before_rebuild(why);
    p->rebuilt_note = fmt::format("meshed the job again: {}", why);
    std::size_t moves = 0;
    for (const auto& e : saved.edits) {
      if (e.kind == formats::MeshEdit::Kind::remesh) {
        p->edits.push_back(e);  // its plan is in the job's plans
      } else {
        ++moves;
      }
    }
    if (moves > 0)
      p->rebuilt_note += fmt::format("; {} node move{} could not be kept", moves, moves == 1 ? "" : "s");
    stage.reset();
    p->mesh(progress);
  }
  // The texture already saved beside the mesh, when the scan is the one it was made from.
  if (p->rebuilt_note.find(p->job.scan.string()) == std::string::npos && fs::exists(p->files.texture, ec)) {
    try {
      p->texture_png = read_file_bytes(p->files.texture, kMaxTextureBytes);
      p->texture_saved = true;
    } catch (const FileError&) {
      p->texture_png.clear();  // written again on save
    }
  }
  p->refresh_summary();
  return MeshProject(std::move(p));
}

const meshing::RegionMeshReport& MeshProject::remesh(const std::string& name, const PlanChange& change,
                                                     Progress* progress) {
  Parts& p = *p_;
  const meshing::Region* r = p.map->find_region(name);
  if (r == nullptr) {
    std::string known;
    for (const auto& x : p.map->regions) {
      if (x.meshed()) known += (known.empty() ? "" : ", ") + x.name;
    }
    throw ArgumentError(
        fmt::format("no region '{}' in {} (meshed regions: {})", name, p.lines_source().string(), known));
  }
  if (!r->meshed())
    throw ArgumentError(
        fmt::format("region '{}' is {}: it is not meshed", r->name, r->is_void ? "a void" : "a hole"));
  p.measure_pending(progress);
  meshing::RegionPlan plan = p.mesher->plan(r->id);
  if (change.seed) plan.seed = *change.seed;
  if (change.target_edge_mm) plan.target_edge_mm = *change.target_edge_mm;
  if (change.mode) plan.mode = *change.mode;
  auto t = Clock::now();
  const meshing::RegionMeshReport& report = p.mesher->remesh_region(r->id, plan, progress);
  p.stage_ms = {{"load", p.stage_ms["load"]}, {"regions", p.stage_ms["regions"]}};
  p.stage_ms["mesh"] = ms_since(t);
  p.job.plans[r->name] = plan;
  formats::MeshEdit edit;
  edit.kind = formats::MeshEdit::Kind::remesh;
  edit.region = r->name;
  edit.plan = plan;
  p.edits.push_back(edit);
  p.pending = meshing::MeshChange{{r->id}, {}};
  return report;
}

meshing::MoveResult MeshProject::move_node(int node, const Vec2& target_uv) {
  Parts& p = *p_;
  p.measure_pending(nullptr);
  meshing::MoveResult r = p.mesher->move_node(node, target_uv);
  if (!r.moved) return r;
  formats::MeshEdit edit;
  edit.kind = formats::MeshEdit::Kind::move;
  edit.node = node;
  edit.target = target_uv;
  p.edits.push_back(edit);
  p.pending = meshing::MeshChange{{}, {node}};
  return r;
}

void MeshProject::save(Progress* progress) {
  Parts& p = *p_;
  const MeshFiles& f = p.files;
  std::optional<Progress::Scope> stage;
  if (progress != nullptr) stage.emplace(progress->stage("write", 1, 1));
  check_progress(progress);
  const auto t = Clock::now();
  std::error_code ec;
  fs::create_directories(f.dir, ec);
  if (ec) throw FileError(f.dir, "cannot create the output folder: " + ec.message());
  // What a save killed mid-way left (a second Ctrl-C), also beside the files this save keeps as they are.
  {
    std::vector<std::string> own;
    for (const fs::path& file : f.all()) own.push_back(file.filename().string());
    remove_stale_temporaries(f.dir, own);
  }
  const meshing::TriangleMesh& mesh = p.mesher->mesh();
  const std::vector<std::string> names = region_names();
  const std::vector<std::string> ids = line_ids();
  const Image texture = render::texture_image(*p.grid);
  const bool write_texture = !p.texture_saved || p.texture_png.empty();
  if (p.texture_png.empty()) p.texture_png = encode_png_bytes(texture);

  // Every file, made and staged in parallel (each piece is independent and deterministic); the set is
  // committed once all are staged, mesh.json last.
  AtomicFileSet set;
  const auto views = render::standard_views();
  std::once_flag prepared_once;
  render::RenderTriangles prepared;
  FileFingerprint state_fp;
  std::vector<std::function<void()>> tasks = {
      [&] { set.add(f.picture, encode_png_bytes(render::mesh_picture(mesh, &texture, 2))); },
      [&] {
        p.measure_pending(progress);               // beside the pictures, which do not need the measures
        formats::MeshSummary summary = p.summary;  // as mesh.json gets it, but for the state's fingerprint
        summary.state_file.clear();
        summary.state = {};
        const formats::MeshState s{p.mesher->snapshot(),
                                   p.job,
                                   std::move(summary),
                                   ids,
                                   p.scan_fp,
                                   p.lines_fp,
                                   flat_errors(mesh, p.measures),
                                   p.measures.spacing_mm};
        const std::vector<std::uint8_t> state = formats::encode_mesh_state(s);
        state_fp = fingerprint_bytes(state);
        set.add(f.state, state);
      },
      [&] {
        set.add(f.material, formats::mtl_text(f.texture.filename().string()));
        set.add(f.obj, formats::obj_text(mesh, names, f.material.filename().string()));
      },
      [&] { set.add(f.ply, formats::ply_bytes(mesh, names)); },
      [&] { set.add(f.glb, formats::glb_bytes(mesh, names, p.texture_png, ids)); },
  };
  if (write_texture) tasks.emplace_back([&] { set.add(f.texture, p.texture_png); });
  for (std::size_t v = 0; v < views.size(); ++v) {
    tasks.emplace_back([&, v] {
      std::call_once(prepared_once, [&] { prepared = render::prepare_render(mesh); });
      set.add(f.views[v], encode_png_bytes(render::render_mesh(mesh, views[v], prepared)));
    });
  }
  for (auto& task : tasks) {
    task = [task, progress] {
      check_progress(progress);
      task();
    };
  }
  run_tasks(tasks, 2);
  check_progress(progress);

  p.stage_ms["write"] = ms_since(t);
  p.summary.state_file = f.state.filename().string();
  p.summary.state = state_fp;
  p.refresh_summary();
  check_progress(progress);
  set.add(f.document, formats::mesh_document_text({p.job, p.summary}));
  set.commit();
  p.texture_saved = true;
}

const MeshFiles& MeshProject::files() const noexcept { return p_->files; }
const formats::MeshJob& MeshProject::job() const noexcept { return p_->job; }
const formats::MeshSummary& MeshProject::summary() const {
  p_->measure_pending(nullptr);
  return p_->summary;
}
const ScanGrid& MeshProject::grid() const noexcept { return *p_->grid; }
const LineSet& MeshProject::lines() const noexcept { return *p_->lines; }
const Surface& MeshProject::surface() const noexcept { return *p_->surface; }
const meshing::RegionMap& MeshProject::map() const noexcept { return *p_->map; }
const meshing::RegionMesher& MeshProject::mesher() const noexcept { return *p_->mesher; }
const std::string& MeshProject::rebuilt_note() const noexcept { return p_->rebuilt_note; }

std::vector<std::string> MeshProject::region_names() const {
  std::vector<std::string> names;
  for (const auto& r : p_->map->regions) names.push_back(r.name);
  return names;
}

std::vector<std::string> MeshProject::line_ids() const {
  std::vector<std::string> ids;
  for (const auto& line : p_->lines->lines) ids.push_back(line.id);
  return ids;
}

}  // namespace scanmesh::app

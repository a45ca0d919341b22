#pragma once
// A mesh being worked on after the scan: its scan, lines, surface and regions, a live mesher, the measures
// and the edits, kept in a folder (docs/formats.md: mesh.json, mesh.state, the exports and the pictures).
// What `scanmesh mesh`, `remesh` and `export` work through, and what the web server keeps per project.
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/progress.hpp"
#include "scanmesh/export/mesh_document.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_grid.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh_measures.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::app {

/// A line set whose decomposition has errors: nothing can be meshed until they are fixed. Carries the
/// decomposition so a front-end can show the regions and the diagnostics.
class LineSetErrors : public FileError {
 public:
  LineSetErrors(const std::filesystem::path& lines, std::shared_ptr<const meshing::RegionMap> map)
      : FileError(lines, "the line set has errors (listed above)"), map_(std::move(map)) {}
  const meshing::RegionMap& map() const noexcept { return *map_; }

 private:
  std::shared_ptr<const meshing::RegionMap> map_;
};

/// The files of a mesh folder.
struct MeshFiles {
  std::filesystem::path dir;
  std::filesystem::path document, state;         ///< mesh.json, mesh.state
  std::filesystem::path obj, material, texture;  ///< mesh.obj, mesh.mtl, mesh-texture.png
  std::filesystem::path ply, glb;                ///< mesh.ply, mesh.glb
  std::filesystem::path picture;                 ///< mesh-quality.png
  std::vector<std::filesystem::path> views;      ///< mesh-view-<name>.png, render::standard_views()
  static MeshFiles in(const std::filesystem::path& dir);
  /// Every file above, mesh.json first.
  std::vector<std::filesystem::path> all() const;
};

/// What one region was remeshed with, or how a plan changes.
struct PlanChange {
  std::optional<std::uint64_t> seed;
  std::optional<double> target_edge_mm;
  std::optional<meshing::ConstructionMode> mode;
};

/// One mesh and everything it was made from and with.
///
/// Ownership: owns its inputs, the region map, the surface and the mesher (which borrows the map and the
/// surface from it), so a project can be moved but its parts must not outlive it.
/// Thread-safety: none; one thread works on a project at a time (the web server serialises per project).
/// Saving: save() writes the folder's files as one set (base/atomic_file.hpp: AtomicFileSet), mesh.json
/// last; a crash or a cancel leaves the previous files, never a mix of old and new.
class MeshProject {
 public:
  /// Loads the job's scan and lines and meshes them (stages 1-4 of `progress`: load, regions, mesh,
  /// measure); nothing is written until save(). Throws FileError for an unreadable input or lines drawn on
  /// another grid, LineSetErrors when the lines have errors, FileError naming `dir`/mesh.json for a plan of
  /// a region the lines do not make, Cancelled.
  static MeshProject create(formats::MeshJob job, const std::filesystem::path& dir,
                            Progress* progress = nullptr);
  /// Opens a folder save() wrote: mesh.json, its scan and lines, and mesh.state when it belongs to both.
  /// When it does not (missing, damaged, from an earlier build, or the scan or lines changed since), the
  /// job is meshed again with its plans and rebuilt_note() says why; node moves are then lost. Throws as
  /// create(), and FileError for a missing or invalid mesh.json. `before_rebuild`, when given, is called
  /// with the reason before the job is meshed again, and may throw to refuse that (an export that would
  /// not describe the folder's mesh is refused before a minute of meshing, not after it).
  static MeshProject open(const std::filesystem::path& dir, Progress* progress = nullptr,
                          const std::function<void(const std::string& why)>& before_rebuild = {});

  MeshProject(MeshProject&&) noexcept;
  MeshProject& operator=(MeshProject&&) noexcept;
  ~MeshProject();

  /// Meshes the named region again with its plan changed as asked; every other region stays as it is.
  /// Records the edit; what the change shows in the measures is measured by summary() or save(). Throws
  /// ArgumentError naming the region and the meshed regions for an unknown name, or saying why a hole or void
  /// is not meshed; Cancelled (the project unchanged).
  const meshing::RegionMeshReport& remesh(const std::string& region, const PlanChange& change,
                                          Progress* progress = nullptr);
  /// Moves one node (meshing::RegionMesher::move_node) and records the move when it was made.
  meshing::MoveResult move_node(int node, const Vec2& target_uv);

  /// Writes every file of the folder (stage "write" of `progress`). Throws FileError naming the file that
  /// cannot be written, Cancelled; either way the previous files stay as they were.
  void save(Progress* progress = nullptr);

  const MeshFiles& files() const noexcept;
  const formats::MeshJob& job() const noexcept;
  /// The summary as the next save() writes it (stage times included). After an edit its measures are
  /// taken here or by save(), whichever comes first.
  const formats::MeshSummary& summary() const;
  const ScanGrid& grid() const noexcept;
  const LineSet& lines() const noexcept;
  const Surface& surface() const noexcept;
  const meshing::RegionMap& map() const noexcept;
  const meshing::RegionMesher& mesher() const noexcept;
  /// Why open() meshed the job again instead of loading mesh.state; empty when it loaded it.
  const std::string& rebuilt_note() const noexcept;
  /// Region names by id and line ids by index, as exports name them.
  std::vector<std::string> region_names() const;
  std::vector<std::string> line_ids() const;

 private:
  struct Parts;
  explicit MeshProject(std::unique_ptr<Parts> parts);
  std::unique_ptr<Parts> p_;
};

}  // namespace scanmesh::app

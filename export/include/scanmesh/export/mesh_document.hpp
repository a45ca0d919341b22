#pragma once
// mesh.json (docs/formats.md), the one owner of its schema: the job -- what `scanmesh mesh` was asked to do,
// so the same mesh can be made again with one region changed -- and the summary -- what the mesh is, how
// it measures, how it was edited, and which scan, lines and saved state it belongs to.
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/meshing/mesh_measures.hpp"
#include "scanmesh/meshing/mesher.hpp"

namespace scanmesh::formats {

using meshing::ConstructionMode;
using meshing::MesherOptions;
using meshing::RegionMap;
using meshing::RegionPlan;

struct MeshJob {
  static constexpr int kFormatVersion = 1;
  static constexpr std::size_t kMaxFileBytes = 16u << 20;
  static constexpr std::size_t kMaxPlans = 100000;

  std::filesystem::path scan;   ///< the scan the mesh was made from
  std::filesystem::path lines;  ///< its animation lines; empty for none (the scan meshes as one region)
  ConstructionMode mode = ConstructionMode::rotative;
  std::uint64_t seed = 0;
  bool flip_edges = true;
  int smoothing_iterations = 2;
  std::map<std::string, RegionPlan> plans;  ///< by region name: regions meshed with a plan of their own

  /// The mesher options this job stands for, its plans resolved against `map` (a plan for a region the
  /// map does not have is reported by name in an ArgumentError).
  MesherOptions options(const RegionMap& map) const;
};

/// One edit of a saved mesh, in the order made.
struct MeshEdit {
  enum class Kind { remesh, move };
  Kind kind = Kind::remesh;
  std::string region;          ///< remesh: the region's name
  RegionPlan plan;             ///< remesh: what the region was meshed with
  int node = -1;               ///< move: the node's id when it was moved
  Vec2 target = Vec2::Zero();  ///< move: where it was asked to go, grid index space
  friend bool operator==(const MeshEdit& a, const MeshEdit& b) {
    return a.kind == b.kind && a.region == b.region && a.plan == b.plan && a.node == b.node &&
           a.target.x() == b.target.x() && a.target.y() == b.target.y();
  }
};

/// One region as the summary holds it: what the mesher reported (the fields mesh.json keeps; the others
/// stay at their defaults when read back) and how its mesh measures.
struct RegionSummary {
  meshing::RegionMeshReport report;
  std::string role;  ///< Region::role_name()
  meshing::QualitySummary quality;
  meshing::ApproximationError approximation;
  double line_conformance_mm = 0;
};

/// mesh.json's "summary": the mesh as it is saved.
struct MeshSummary {
  std::vector<RegionSummary> regions;  ///< every region of the map, by id
  meshing::QualitySummary total_quality;
  meshing::ApproximationError total_approximation;
  double total_line_conformance_mm = 0;
  double sample_spacing_mm = 0;  ///< the spacing the measures asked for (MeshMeasures::spacing_mm)
  std::map<std::string, double> stages_ms;
  std::vector<MeshEdit> edits;  ///< since `scanmesh mesh` made it
  FileFingerprint scan, lines;  ///< of the inputs it was made from
  std::string state_file;       ///< the saved mesher state beside it (mesh.state), empty if none
  FileFingerprint state;        ///< of that file as saved with this summary

  /// The measures as MeshMeasures, for updating after one region changes.
  meshing::MeshMeasures measures() const;
};

/// The summary of `reports` on `map` with `measures`: one entry per region of the map.
MeshSummary make_summary(const meshing::RegionMap& map, const std::vector<meshing::RegionMeshReport>& reports,
                         const meshing::MeshMeasures& measures);

/// mesh.json as a whole.
struct MeshDocument {
  MeshJob job;
  MeshSummary summary;
};

/// The summary as mesh.json's "summary" object (also what `scanmesh report --json` prints).
nlohmann::json summary_to_json(const MeshSummary& summary);
/// mesh.json's text: format, version, job and summary, as every saver writes it.
std::string mesh_document_text(const MeshDocument& document);
/// Reads mesh.json, summary included. Throws FileError naming `source` and the JSON location of the first
/// problem, as parse_mesh_job does, and for a summary value of the wrong type or missing "regions" and
/// "total" (a document without a summary reads with an empty one). Keys of the summary this build does not
/// know are skipped: the summary is output, and later
/// builds add to it.
MeshDocument parse_mesh_document(std::string_view text, const std::filesystem::path& source);

/// The job and the summary from their JSON objects alone (as mesh.state keeps them), checked as
/// parse_mesh_document checks them; FileError naming `source`.
MeshJob job_from_json(const nlohmann::json& job, const std::filesystem::path& source);
MeshSummary summary_from_json(const nlohmann::json& summary, const std::filesystem::path& source);

/// The job as the "job" object of mesh.json.
std::string mesh_job_json(const MeshJob& job);

/// Reads mesh.json (its "job" object; "summary" is output and not read). Throws FileError naming `source`
/// and the JSON location of the first problem: not JSON, wrong format or version, an unknown or missing key,
/// a value of the wrong type or out of range.
MeshJob parse_mesh_job(std::string_view text, const std::filesystem::path& source);

}  // namespace scanmesh::formats

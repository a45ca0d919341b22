#pragma once
// What `scanmesh mesh` was asked to do, saved beside the mesh (mesh.json, docs/formats.md) so that
// `scanmesh remesh` rebuilds the same mesh with one region changed.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>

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
  std::filesystem::path lines;  ///< its animation lines
  ConstructionMode mode = ConstructionMode::rotative;
  std::uint64_t seed = 0;
  bool flip_edges = true;
  int smoothing_iterations = 2;
  std::map<std::string, RegionPlan> plans;  ///< by region name: regions meshed with a plan of their own

  /// The mesher options this job stands for, its plans resolved against `map` (a plan for a region the
  /// map does not have is reported by name in an ArgumentError).
  MesherOptions options(const RegionMap& map) const;
};

/// The job as the "job" object of mesh.json.
std::string mesh_job_json(const MeshJob& job);

/// Reads mesh.json (its "job" object; "summary" is output and not read). Throws FileError naming `source`
/// and the JSON location of the first problem: not JSON, wrong format or version, an unknown or missing key,
/// a value of the wrong type or out of range.
MeshJob parse_mesh_job(std::string_view text, const std::filesystem::path& source);

}  // namespace scanmesh::formats

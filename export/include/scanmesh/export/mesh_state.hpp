#pragma once
// mesh.state (docs/formats.md): a mesher's whole state saved beside mesh.json, so a mesh folder reloads as
// it was -- remeshed regions and moved nodes included -- without meshing anything again. Binary, in the
// product's section container (base/section_file.hpp); doubles are kept bit for bit.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/export/mesh_document.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/quality.hpp"

namespace scanmesh::formats {

struct MeshState {
  static constexpr std::uint32_t kFormatVersion = 1;
  static constexpr std::uint64_t kMaxFileBytes = 4ULL << 30;
  static constexpr std::size_t kMaxNodes = 50'000'000, kMaxTriangles = 100'000'000;

  meshing::MesherSnapshot snapshot;
  /// The job and the summary as they were saved with the state (the summary without the state's own
  /// fingerprint): what a reopened folder believes, whatever mesh.json says now.
  MeshJob job;
  MeshSummary summary;
  std::vector<std::string> line_ids;  ///< the line set's line ids by index, for exports that name lines
  FileFingerprint scan, lines;        ///< the inputs the mesh was made from
  /// The approximation error's samples per triangle, in mesh order, at `sample_spacing_mm`
  /// (meshing::MeshMeasures::triangle_errors); empty when not measured.
  std::vector<meshing::TriangleError> triangle_errors;
  double sample_spacing_mm = 0;
};

std::vector<std::uint8_t> encode_mesh_state(const MeshState& state);
/// Throws FileError naming `source` and what is wrong: signature, version, a truncated or corrupt section,
/// counts that disagree with the sections, a header value of the wrong type. Allocates only for what the
/// input holds.
MeshState decode_mesh_state(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);
MeshState load_mesh_state(const std::filesystem::path& path);

}  // namespace scanmesh::formats

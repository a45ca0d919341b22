#pragma once
// Writing a mesh for other tools (Blender, MeshLab, animation packages).
#include <filesystem>
#include <string>
#include <vector>

#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::meshing {

/// Writes the mesh as Wavefront OBJ, atomically (the previous file survives a failed save).
/// - `v x y z`: node positions in mm, turntable frame, in node order.
/// - `vt s t`: per node (u / n_angle, v / (n_height - 1)); a triangle across the seam (corner u values
///   more than half a turn apart) uses extra vt entries for the corners below the seam with u one turn up,
///   so s lies in [0, 2) and textures do not smear across the seam.
/// - one `l` polyline per segment chain that carries an animation line (segment_line >= 0), after a
///   comment naming the line index and segment; they come before the first group.
/// - `g <name>` per region that has triangles, in region id order, followed by its faces
///   `f v/vt v/vt v/vt` (1-based). A region's name is region_names[id] with whitespace replaced by '_';
///   an id with no (or an empty) name gets "region-<id>", a negative id "no-region".
/// Throws ArgumentError for an inconsistent mesh (array sizes, node ids out of range, n_angle < 1,
/// n_height < 2), FileError when the file cannot be written.
void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names);

}  // namespace scanmesh::meshing

#pragma once
// Writing a mesh for other tools (Blender, MeshLab, animation packages).
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/base/image.hpp"
#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::formats {

using meshing::TriangleMesh;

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
/// - with a `texture_file` (a path relative to the OBJ's folder, e.g. "mesh-texture.png", which the caller
///   writes), the material file beside it (path with extension .mtl, written first) holds one material,
///   kObjMaterial, with map_Kd texture_file; the OBJ names it by `mtllib` and `usemtl` before the first
///   group. Without one, no material is written or named.
/// Throws ArgumentError for an inconsistent mesh (array sizes, node ids out of range, n_angle < 1,
/// n_height < 2) or a texture name with a line break, FileError when a file cannot be written.
void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names, const std::string& texture_file = {});

/// write_obj's files as bytes, for a caller that saves several files together: the OBJ naming
/// `material_file` (empty: no material; otherwise a file name beside the OBJ) and the material file naming
/// `texture_file`. Throw as write_obj does.
std::string obj_text(const TriangleMesh& mesh, const std::vector<std::string>& region_names,
                     const std::string& material_file);
std::string mtl_text(const std::string& texture_file);

/// The material name write_obj gives the scan's texture.
inline constexpr const char* kObjMaterial = "scan-texture";

/// Writes the mesh as binary little-endian PLY, atomically (docs/formats.md, `mesh.ply`).
/// - vertex `float x y z` (mm, turntable frame) and `float u v` (u / n_angle, v / (n_height - 1)): the nodes
///   in node order, then one copy one turn up (u in [1, 2)) per node below the seam of a triangle across it;
/// - face `list uchar int vertex_indices` (counter-clockwise from outside) and `int region`, in triangle
/// order;
/// - edge `int vertex1 vertex2 line`: every edge of a segment chain that carries an animation line;
/// - a `comment region <id> <name>` line per region that has triangles (names as in write_obj).
/// Throws as write_obj does.
void write_ply(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names);

/// write_ply's bytes.
std::vector<std::uint8_t> ply_bytes(const TriangleMesh& mesh, const std::vector<std::string>& region_names);

/// Writes the mesh as glTF 2.0 binary (.glb), atomically (docs/formats.md, `mesh.glb`): node "surface" with
/// one TRIANGLES primitive per region that has triangles (extras: region id and name), node
/// "animation-lines" with one LINES primitive per segment chain that carries a line (extras: line index,
/// line_ids[line], segment). Positions in metres, glTF's y-up frame: (x, z, -y) of the turntable frame in mm
/// times 0.001. TEXCOORD_0 = (u / n_angle, 1 - v / (n_height - 1)), seam corners one turn up as in write_obj.
/// `texture` (borrowed for the call, may be null) is embedded as PNG, the highest grid row at the top.
/// Throws as write_obj does, and ArgumentError for an empty texture.
void write_glb(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names, const Image* texture,
               const std::vector<std::string>& line_ids);
/// write_glb's bytes, with the texture already encoded as PNG (empty: no texture).
std::string glb_bytes(const TriangleMesh& mesh, const std::vector<std::string>& region_names,
                      std::span<const std::uint8_t> texture_png, const std::vector<std::string>& line_ids);

}  // namespace scanmesh::formats

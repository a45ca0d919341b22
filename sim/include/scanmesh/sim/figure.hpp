#pragma once
// Figures the simulated scanner can scan: coloured triangle meshes in the turntable frame (mm, z up along
// the turntable axis, the axis through x = y = 0, the turntable top at z = 0).
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "scanmesh/grid/image.hpp"
#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::sim {

/// A triangle mesh with colour: per-vertex colours, or a texture image with a UV per triangle corner,
/// or neither (then it is light grey clay).
struct FigureMesh {
  std::vector<Eigen::Vector3f> vertices;                ///< mm
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< counter-clockwise seen from outside
  std::vector<Rgb8> vertex_colors;                      ///< empty, or one per vertex
  std::vector<Eigen::Vector2f> corner_uvs;  ///< empty, or 3 per triangle; (0,0) = image bottom-left
  Image texture;                            ///< used with corner_uvs

  /// Colour at barycentric (b1, b2) of triangle t (weight of corner 0 is 1 - b1 - b2).
  Rgb8 color_at(std::size_t t, float b1, float b2) const;
  /// Axis-aligned bounds {min, max}; throws ArgumentError on an empty mesh.
  std::array<Eigen::Vector3f, 2> bounds() const;
  /// Checks indices and sizes; throws ArgumentError naming the first problem.
  void validate() const;
};

/// How a loaded mesh is put on the turntable: scaled about the origin, then moved by offset (mm).
struct Placement {
  double scale = 1.0;
  Vec3 offset = Vec3::Zero();
};
void place(FigureMesh& mesh, const Placement& placement);

/// Parameters of the procedural cartoon head (all mm).
struct HeadParams {
  double head_radius = 78.0;   ///< cranium half-width
  double head_height = 230.0;  ///< chin to crown
  double nose_length = 34.0;   ///< how far the nose tip stands out of the face
  /// Marching resolution: cell size in mm of the polygonization (smaller = finer mesh).
  double cell_mm = 1.5;
};

/// The procedural cartoon head: cranium, large nose with steep flanks, ears, brow, chin, eye sockets with
/// eyeballs, an open mouth cavity, and a neck standing on the turntable, painted (skin, lips, brows, eyes).
/// Watertight and consistently oriented. The face looks along +x (theta = 0).
FigureMesh make_head_figure(const HeadParams& params = {});

/// Loads an OBJ (v, vt, f, vertex colours as "v x y z r g b", usemtl/mtllib with map_Kd) or PLY (ascii or
/// binary little/big endian; vertex x y z [red green blue], face vertex_indices) mesh. Polygons are fanned
/// into triangles. Throws FileError naming the file, the line or element, and the problem.
FigureMesh load_figure_mesh(const std::filesystem::path& path);

struct FigureInfo {
  std::string name;
  std::string description;
};
/// The built-in figures, by name.
std::vector<FigureInfo> figure_catalog();
/// Builds a built-in figure by name; throws ArgumentError listing the known names for an unknown one.
FigureMesh make_figure(const std::string& name);

}  // namespace scanmesh::sim

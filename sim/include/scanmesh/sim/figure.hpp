#pragma once
// Figures the simulated scanner can scan: coloured triangle meshes in the turntable frame (mm, z up along
// the turntable axis, the axis through x = y = 0, the turntable top at z = 0).
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/base/image.hpp"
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
  std::string name;                         ///< what the figure is, for scan notes; may be empty

  /// Colour at barycentric (b1, b2) of triangle t (weight of corner 0 is 1 - b1 - b2). Textures repeat
  /// outside [0, 1] and are sampled at the nearest texel.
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

/// Parameters of the procedural cartoon head (all mm). The crown is at z = 250; the chin at
/// z = 250 - head_height; a neck and a round pedestal carry it down to the turntable.
struct HeadParams {
  double head_radius = 78.0;   ///< cranium half-width, 50..95
  double head_height = 230.0;  ///< chin to crown, 150..235
  double nose_length = 34.0;   ///< how far the nose tip stands out of the face, 5..40
  /// Marching resolution: cell size in mm of the polygonization (smaller = finer mesh), 0.4..8.
  double cell_mm = 1.5;
};

/// The procedural cartoon head: cranium, large nose with steep flanks, ears, brow, chin, eye sockets with
/// eyeballs, an open mouth cavity (a blind pocket about 4 cm deep), and a neck on a pedestal standing on the
/// turntable (z >= 0), painted (skin, lips, dark mouth, brows, eyes, cheeks). Watertight, consistently
/// oriented, one component of genus 0. The face looks along -x (theta = pi), so the angle seam (theta = 0)
/// runs down the back of the head. The character's left is -y. With the defaults the radius from the
/// axis stays below 130 mm. Throws ArgumentError for parameters outside the ranges above.
FigureMesh make_head_figure(const HeadParams& params = {});

/// Loads an OBJ, PLY or STL mesh, chosen by the extension (.obj / .ply / .stl, any case) or, failing that,
/// by a leading "ply" line. Throws FileError naming the file, the line or element, and the problem.
FigureMesh load_figure_mesh(const std::filesystem::path& path);

/// Upper bounds any loader accepts (vertices, and faces after fanning into triangles).
inline constexpr std::size_t kMaxMeshVertices = 50'000'000;
inline constexpr std::size_t kMaxMeshTriangles = 50'000'000;

/// Parses OBJ text: "v x y z [r g b]" (colours 0..1), "vt u v", "vn", "f" with v, v/vt, v//vn, v/vt/vn and
/// negative (relative) indices, polygons fanned into triangles, "mtllib"/"usemtl" with one PNG "map_Kd"
/// texture (read relative to base_dir). Other statements (o, g, s, l, p, ...) are ignored. `source` names
/// the input in errors. Throws FileError naming source, line and problem.
FigureMesh parse_obj(std::string_view text, const std::filesystem::path& source,
                     const std::filesystem::path& base_dir);

/// Parses PLY 1.0 (ascii, binary_little_endian, binary_big_endian): element "vertex" with x y z and optional
/// red green blue (integer types 0..255) or r g b (float types 0..1), element "face" with a list property
/// vertex_indices (or vertex_index) of any count and index type; other properties and elements are skipped.
/// Throws FileError naming source, element and byte offset (line for ascii) and the problem.
FigureMesh parse_ply(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);

/// Parses STL: binary (when the size is 84 bytes plus 50 per triangle of the header's count) or ASCII
/// ("solid", "facet normal", "outer loop", three "vertex x y z", "endloop", "endfacet", "endsolid").
/// Corners that are bit-identical become one vertex; triangles with two equal corners are dropped. Normals
/// are ignored (the sampler needs none), so is the binary attribute word. Throws FileError naming source,
/// the line (ASCII) or the triangle and byte (binary), and the problem.
FigureMesh parse_stl(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);

/// Which model axis points up. Scans and public meshes often have y up; the turntable frame has z up.
enum class UpAxis { x, y, z };
/// Turns the mesh rigidly so that `up` becomes +z (x up: x -> z, z -> -x; y up: y -> z, z -> -y), keeping
/// its triangles' winding.
void turn_up(FigureMesh& mesh, UpAxis up);

/// The placement that stands the mesh on the turntable inside the scan's working volume: centred on the
/// axis (the middle of its x and y bounds), scaled uniformly so that it spans 90 % of the rows' height
/// range [height_origin_mm, height_origin_mm + (n_height - 1) * height_step_mm] and stays within
/// fit_radius_mm of the axis, its lowest point 5 % of that range above row 0. Throws ArgumentError for a
/// mesh with no extent.
inline constexpr double kFitRadiusMm = 150.0;
Placement fit_placement(const FigureMesh& mesh, double height_origin_mm, double height_range_mm,
                        double fit_radius_mm = kFitRadiusMm);

struct FigureInfo {
  std::string name;
  std::string description;
};
/// The built-in figures, by name: "head" (make_head_figure with defaults), "calibration-cylinder" (radius
/// 60 mm, z in [0, 200], closed, matte grey), "calibration-sphere" (radius 50 mm, centre (0, 0, 120), matte
/// grey).
std::vector<FigureInfo> figure_catalog();
/// Builds a built-in figure by name; throws ArgumentError listing the known names for an unknown one.
FigureMesh make_figure(const std::string& name);

}  // namespace scanmesh::sim

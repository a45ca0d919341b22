#pragma once
// Renders of the 3D mesh from a few viewpoints, where steep areas and the animation lines can be judged.
#include <array>
#include <string>
#include <vector>

#include "scanmesh/base/image.hpp"
#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::render {

using meshing::TriangleMesh;

/// An orthographic camera looking at the mesh from azimuth `azimuth_rad` around the turntable axis z
/// (theta of the direction the camera sits in: 0 looks at the side facing +x) and `elevation_rad` above
/// the horizontal, framing the whole mesh with a small margin. Size in pixels.
struct RenderView {
  std::string name;  ///< used in file names: mesh-view-<name>.png
  double azimuth_rad = 0, elevation_rad = 0;
  int width = 512, height = 512;
};

inline constexpr Rgb8 kMeshRenderBackground{255, 255, 255};
/// The fill of a triangle seen from behind (its normal points away from the camera): inside of the surface.
inline constexpr Rgb8 kMeshRenderBack{70, 110, 200};
inline constexpr Rgb8 kMeshRenderEdge{30, 30, 30};
inline constexpr Rgb8 kMeshRenderLine{255, 0, 255};

/// The brightness factor of a flat-shaded triangle whose unit normal n makes cos = n . view with the
/// direction to the camera: 0.25 + 0.75 |cos|, so a triangle facing the camera has its colour exactly.
double render_shade(double cos_to_camera);

/// The mesh rendered with a z-buffer: front faces flat-shaded in gamma_colour of their 3D gamma times
/// render_shade, back faces in kMeshRenderBack times render_shade, edges 1 px wide in kMeshRenderEdge and
/// animation-line edges (MeshEdge::line >= 0; `edges` as is) 3 px wide in kMeshRenderLine, over
/// kMeshRenderBackground. Triangles with a non-finite corner are left out. Throws ArgumentError for a
/// size below 1 x 1 or above 8192 x 8192, or a node id out of range.
Image render_mesh(const TriangleMesh& mesh, const RenderView& view);

/// What render_mesh works out per triangle whatever the view -- its gamma colour, its unit normal (zero
/// for a triangle left out) and which of its edges lie on an animation line -- so several views of one
/// mesh share it. Throws ArgumentError as render_mesh.
struct RenderTriangles {
  std::vector<Rgb8> fill;
  std::vector<Vec3> normal;
  std::vector<std::array<bool, 3>> line;  ///< edge i is opposite corner i
};
RenderTriangles prepare_render(const TriangleMesh& mesh);
/// render_mesh with the triangles prepared once for the mesh (the same picture, pixel for pixel).
Image render_mesh(const TriangleMesh& mesh, const RenderView& view, const RenderTriangles& prepared);

/// Front (theta = pi, where the head's face looks: sim/figure.hpp), the character's left (theta = 3 pi / 2,
/// -y) and right (theta = pi / 2), back (theta = 0) and three-quarter (front-left, slightly from above),
/// each `size` pixels square.
std::vector<RenderView> standard_views(int size = 512);

}  // namespace scanmesh::render

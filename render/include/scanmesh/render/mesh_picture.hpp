#pragma once
// A picture of a mesh's quality over the grid's index space, for the operator and for reports.
#include "scanmesh/base/image.hpp"
#include "scanmesh/meshing/mesh.hpp"

namespace scanmesh::render {

using meshing::TriangleMesh;

/// The fill of a triangle of quality gamma (DESIGN.md 4.3): red below 0.5, where a triangle is poor;
/// from 0.5 to 1 the shared colour map (viridis: dark purple at 0.5, green near 0.9, yellow at 1).
Rgb8 gamma_colour(double gamma);

/// The picture's background where no triangle lies and no texture is given.
inline constexpr Rgb8 kMeshPictureBackground{200, 200, 200};
/// Edges inside regions and along borders, and edges on an animation line.
inline constexpr Rgb8 kMeshPictureEdge{40, 40, 40};
inline constexpr Rgb8 kMeshPictureLine{255, 0, 255};

/// Height of the legend strip under a mesh picture, pixels.
inline constexpr int kMeshPictureLegendHeight = 30;

/// The mesh at `scale` pixels per grid cell over the grid's index space: grid point (u, v) at pixel
/// ((u + 0.5) scale, (n_height - 0.5 - v) scale), so cell (iu, iv) covers the same pixels as in
/// region_picture and the highest row is at the top, as in every grid picture.
/// Triangles are filled with gamma_colour of their 3D gamma (blended 70/30 over `texture` when one is
/// given, otherwise opaque over kMeshPictureBackground); edges are drawn 1 px wide in kMeshPictureEdge,
/// animation-line edges (MeshEdge::line >= 0) 3 px wide in kMeshPictureLine. A triangle across the seam
/// is drawn on both sides. Uses `edges` as is, or the triangles' edges when it is empty. Triangles and
/// edges at a node with non-finite uv, or uv far outside the index space, are left out.
/// `texture`, if not null, is a picture of the grid (texture_image: highest row at the top), stretched over
/// the grid part of the picture.
/// Size: n_angle * scale wide; n_height * scale high, plus a legend strip of kMeshPictureLegendHeight
/// below it ("GAMMA 0..1" over the colour ramp) when the picture is at least 80 pixels wide, so the
/// legend hides no part of the mesh.
/// Throws ArgumentError for scale < 1, an empty index space or a node id out of range.
Image mesh_picture(const TriangleMesh& mesh, const Image* texture = nullptr, int scale = 2);

}  // namespace scanmesh::render

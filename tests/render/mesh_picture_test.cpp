#include "scanmesh/render/mesh_picture.hpp"
#include "scanmesh/render/draw.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "meshing/test_meshes.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/quality.hpp"

namespace scanmesh::meshing {
using namespace scanmesh::render;  // NOLINT(google-build-using-namespace): the tests name the pictures' API
                                   // unqualified
namespace {

// The pixel that grid point (u, v) falls in, by the header's mapping.
Rgb8 pixel_at(const Image& img, const TriangleMesh& m, int scale, double u, double v) {
  return img.at(int(std::floor((u + 0.5) * scale)), int(std::floor((m.n_height - 0.5 - v) * scale)));
}

const Rgb8 kRightIsoscelesColour = gamma_colour(2 * (std::numbers::sqrt2 - 1));

TEST(MeshPicture, FillsTrianglesByGammaOverTheBackground) {
  const TriangleMesh m = testing::unit_square();  // 8 x 8 grid, square over u, v in [1, 5]
  const Image img = mesh_picture(m, nullptr, 4);
  EXPECT_EQ(img.width, 32);
  EXPECT_EQ(img.height, 32);
  EXPECT_EQ(pixel_at(img, m, 4, 4.2, 1.8), kRightIsoscelesColour);  // triangle 0-1-2, below the diagonal
  EXPECT_EQ(pixel_at(img, m, 4, 1.8, 4.2), kRightIsoscelesColour);  // triangle 0-2-3
  EXPECT_EQ(pixel_at(img, m, 4, 7.0, 7.0), kMeshPictureBackground);
  EXPECT_EQ(pixel_at(img, m, 4, 6.5, 3.0), kMeshPictureBackground);
  EXPECT_EQ(pixel_at(img, m, 4, 3.0, 0.3), kMeshPictureBackground);  // below the square: v up in the picture
  EXPECT_EQ(pixel_at(img, m, 4, 3.0, 1.0), kMeshPictureEdge);        // its bottom edge
}

TEST(MeshPicture, ColoursAreRedForPoorTrianglesAndTheColourMapAbove) {
  EXPECT_EQ(gamma_colour(0.2), (Rgb8{220, 40, 40}));
  EXPECT_EQ(gamma_colour(0.5), colormap(0.0));
  EXPECT_EQ(gamma_colour(1.0), colormap(1.0));
  EXPECT_EQ(gamma_colour(std::nan("")), gamma_colour(0.0));
}

TEST(MeshPicture, TriangleAcrossTheSeamIsDrawnOnBothSides) {
  TriangleMesh m;
  m.n_angle = 8;
  m.n_height = 8;
  m.uv = {Vec2(7, 2), Vec2(1, 2), Vec2(7, 6)};  // unwrapped: (7, 2), (9, 2), (7, 6)
  m.xyz = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  m.node_size_mm.assign(3, 1.0);
  m.node_origin.assign(3, NodeOrigin{});
  m.triangles = {{0, 1, 2}};
  m.triangle_region = {0};
  m.rebuild_edges();
  const Image img = mesh_picture(m, nullptr, 4);
  EXPECT_EQ(pixel_at(img, m, 4, 7.3, 2.4), kRightIsoscelesColour);        // right of the picture
  EXPECT_EQ(pixel_at(img, m, 4, 8.4 - 8.0, 2.4), kRightIsoscelesColour);  // wrapped to its left
  EXPECT_EQ(pixel_at(img, m, 4, 3.5, 3.0), kMeshPictureBackground);
  EXPECT_EQ(pixel_at(img, m, 4, 7.3, 6.5), kMeshPictureBackground);
}

TEST(MeshPicture, LineEdgesAreThickAndOthersThin) {
  const auto band = testing::cylinder_band();  // 64 x 64 grid, bottom ring at v = 10
  const TriangleMesh& m = band.mesh;
  const Image img = mesh_picture(m, nullptr, 2);
  EXPECT_EQ(img.width, 128);
  EXPECT_EQ(img.height, 128 + kMeshPictureLegendHeight);  // wide enough for the legend strip
  // Segment 0 (nodes 0..8, u 0..32) carries a line; segment 1 (u 32..64) does not.
  const int y = int(std::floor((m.n_height - 0.5 - 10.0) * 2));
  EXPECT_EQ(img.at(13, y), kMeshPictureLine);
  EXPECT_EQ(img.at(13, y + 1), kMeshPictureLine);
  EXPECT_EQ(img.at(13, y - 1), kMeshPictureLine);
  EXPECT_EQ(img.at(91, y), kMeshPictureEdge);
  EXPECT_EQ(img.at(91, y + 1), kMeshPictureBackground);
  // The band is equilateral: the fill is gamma 1 (here at the centroid of the triangle on nodes 5, 6, 21).
  EXPECT_EQ(pixel_at(img, m, 2, 22.0, 15.6), gamma_colour(1.0));
  // The legend strip under the grid: its background, the ramp's ends.
  EXPECT_EQ(img.at(100, 128 + 27), (Rgb8{30, 30, 30}));
  EXPECT_EQ(img.at(6, 128 + 18), gamma_colour(0.0));
  EXPECT_EQ(img.at(6 + 59, 128 + 18), gamma_colour(1.0));
}

TEST(MeshPicture, BlendsOverATexture) {
  const TriangleMesh m = testing::unit_square();
  const Rgb8 paper{10, 100, 200};
  const Image texture(8, 8, paper);
  const Image img = mesh_picture(m, &texture, 4);
  EXPECT_EQ(pixel_at(img, m, 4, 7.0, 7.0), paper);
  const Rgb8 f = kRightIsoscelesColour;
  auto mix = [](std::uint8_t a, std::uint8_t b) { return std::uint8_t(std::lround(0.7 * a + 0.3 * b)); };
  EXPECT_EQ(pixel_at(img, m, 4, 4.2, 1.8), (Rgb8{mix(f.r, paper.r), mix(f.g, paper.g), mix(f.b, paper.b)}));
}

TEST(MeshPicture, RejectsBadArguments) {
  const TriangleMesh m = testing::unit_square();
  EXPECT_THROW(mesh_picture(m, nullptr, 0), ArgumentError);
  TriangleMesh bad = m;
  bad.triangles[0][0] = 11;
  EXPECT_THROW(mesh_picture(bad, nullptr, 2), ArgumentError);
  // A node off the index space is left out rather than drawn (or rounded to an int) at any cost.
  bad = m;
  bad.uv[2] = Vec2(std::nan(""), 1e300);
  const Image img = mesh_picture(bad, nullptr, 4);
  EXPECT_EQ(img.width, 32);
  EXPECT_EQ(pixel_at(img, m, 4, 4.2, 1.8), kMeshPictureBackground);
}

}  // namespace
}  // namespace scanmesh::meshing

#include "scanmesh/render/mesh_render.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <set>

#include "meshing/test_meshes.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/render/mesh_picture.hpp"

namespace scanmesh::meshing {
using namespace scanmesh::render;  // NOLINT(google-build-using-namespace): the tests name the pictures' API
                                   // unqualified
namespace {

/// Triangles given by their corners (one node per corner), all region 0; `edges` left empty.
TriangleMesh soup(const std::vector<std::array<Vec3, 3>>& corners) {
  TriangleMesh m;
  m.n_angle = 8;
  m.n_height = 8;
  for (const auto& tri : corners) {
    const int base = int(m.xyz.size());
    for (const Vec3& p : tri) {
      m.xyz.push_back(p);
      m.uv.emplace_back(1, 1);
      m.node_size_mm.push_back(1.0);
      m.node_origin.emplace_back();
    }
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangle_region.push_back(0);
  }
  return m;
}

/// A triangle in the plane x = 0 whose normal points along +x, towards a camera at azimuth 0.
const std::array<Vec3, 3> kBig{Vec3(0, -10, -10), Vec3(0, 10, -10), Vec3(0, 0, 10)};

RenderView camera(double azimuth) { return {"test", azimuth, 0.0, 64, 64}; }

TEST(MeshRender, AFacingTriangleHasItsGammaColourAtTheCentre) {
  const TriangleMesh m = soup({kBig});
  const Image image = render_mesh(m, camera(0.0));
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 64);
  EXPECT_EQ(render_shade(1.0), 1.0);
  EXPECT_EQ(image.at(32, 32), gamma_colour(triangle_gamma(kBig[0], kBig[1], kBig[2])));
  EXPECT_EQ(image.at(0, 0), kMeshRenderBackground);
  EXPECT_EQ(image.at(63, 0), kMeshRenderBackground);
}

TEST(MeshRender, ABackFaceHasTheBackColour) {
  const TriangleMesh m = soup({kBig});
  const Image image = render_mesh(m, camera(std::numbers::pi));
  EXPECT_EQ(image.at(32, 32), kMeshRenderBack);
  EXPECT_EQ(image.at(0, 0), kMeshRenderBackground);
}

TEST(MeshRender, TheNearerOfTwoOverlappingTrianglesWins) {
  // A right isosceles triangle 10 mm in front of kBig (nearer the camera at +x), drawn first and last.
  const std::array<Vec3, 3> near{Vec3(10, -6, -6), Vec3(10, 8, -6), Vec3(10, -6, 8)};
  const Rgb8 near_colour = gamma_colour(triangle_gamma(near[0], near[1], near[2]));
  ASSERT_NE(near_colour, gamma_colour(triangle_gamma(kBig[0], kBig[1], kBig[2])));
  EXPECT_EQ(render_mesh(soup({kBig, near}), camera(0.0)).at(32, 32), near_colour);
  EXPECT_EQ(render_mesh(soup({near, kBig}), camera(0.0)).at(32, 32), near_colour);
}

TEST(MeshRender, EdgesAreDarkAndAnimationLinesMagentaAndThicker) {
  TriangleMesh m = soup({kBig});
  const Rgb8 fill = gamma_colour(triangle_gamma(kBig[0], kBig[1], kBig[2]));
  // The bottom edge (z = -10) maps to y = 32 + 10 * 0.9 * 64 / 20 = 60.8 px.
  m.edges = {{0, 1, -1, -1}, {0, 2, -1, -1}, {1, 2, -1, -1}};
  Image image = render_mesh(m, camera(0.0));
  EXPECT_EQ(image.at(32, 60), kMeshRenderEdge);
  EXPECT_EQ(image.at(32, 59), fill);
  m.edges[0].line = 0;
  image = render_mesh(m, camera(0.0));
  EXPECT_EQ(image.at(32, 60), kMeshRenderLine);
  EXPECT_EQ(image.at(32, 59), kMeshRenderLine);
  EXPECT_EQ(image.at(32, 57), fill);
}

TEST(MeshRender, StandardViewsFaceTheHeadAndHaveDistinctNames) {
  const auto views = standard_views(100);
  ASSERT_GE(views.size(), 5U);
  EXPECT_EQ(views[0].name, "front");
  EXPECT_DOUBLE_EQ(views[0].azimuth_rad, std::numbers::pi);
  std::set<std::string> names;
  for (const auto& v : views) {
    names.insert(v.name);
    EXPECT_EQ(v.width, 100);
    EXPECT_EQ(v.height, 100);
  }
  EXPECT_EQ(names.size(), views.size());
  // The band's outer side faces every horizontal camera: the centre shows a front face, not the back.
  const auto band = testing::cylinder_band();
  const Image front = render_mesh(band.mesh, views[0]);
  EXPECT_NE(front.at(50, 50), kMeshRenderBackground);
  EXPECT_NE(front.at(50, 50), kMeshRenderBack);
}

TEST(MeshRender, RejectsABadSizeOrNode) {
  TriangleMesh m = soup({kBig});
  EXPECT_THROW(render_mesh(m, {"x", 0, 0, 0, 10}), ArgumentError);
  m.triangles[0][2] = 9;
  EXPECT_THROW(render_mesh(m, camera(0.0)), ArgumentError);
}

TEST(MeshRender, AnEmptyMeshIsBackground) {
  const Image image = render_mesh(TriangleMesh{}, camera(0.0));
  EXPECT_EQ(image.at(10, 10), kMeshRenderBackground);
}

}  // namespace
}  // namespace scanmesh::meshing

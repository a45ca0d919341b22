// OBJ, PLY and STL loading on tiny fixtures written by the tests, and the errors for bad input; turning a
// mesh up and fitting it into the scan's rows.
#include <gtest/gtest.h>

#include <unistd.h>
#include <Eigen/Geometry>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {
namespace {

namespace fs = std::filesystem;

class MeshLoader : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("scanmesh-mesh-loader-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& bytes) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }

  // The message of the FileError that loading `path` throws (fails the test if there is none).
  static std::string error_of(const fs::path& path) {
    try {
      load_figure_mesh(path);
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find(path.filename().string()), std::string::npos) << e.what();
      return e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a FileError: " << e.what();
      return {};
    }
    ADD_FAILURE() << "no error for " << path;
    return {};
  }

  fs::path dir_;
};

// The unit cube [0,1]^3, coloured by position: corner i has colour (i&1, i&2, i&4) * 255.
const std::vector<Eigen::Vector3f> kCubeVertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                                    {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
const std::vector<std::array<std::uint32_t, 4>> kCubeQuads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                                              {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
Rgb8 cube_colour(std::size_t i) {
  return {std::uint8_t(i & 1 ? 255 : 0), std::uint8_t(i & 2 ? 255 : 0), std::uint8_t(i & 4 ? 255 : 0)};
}

std::string cube_obj() {
  std::string s = "# a coloured cube\no cube\n";
  for (std::size_t i = 0; i < 8; ++i) {
    const auto& v = kCubeVertices[i];
    const Rgb8 c = cube_colour(i);
    char line[128];
    std::snprintf(line, sizeof line, "v %f %f %f %f %f %f\n", v.x(), v.y(), v.z(), c.r / 255.0, c.g / 255.0,
                  c.b / 255.0);
    s += line;
  }
  for (const auto& q : kCubeQuads) {
    s += "f";
    for (auto i : q) s.append(" ").append(std::to_string(i + 1));
    s += "\n";
  }
  return s;
}

void expect_cube(const FigureMesh& m) {
  ASSERT_EQ(m.vertices.size(), 8u);
  ASSERT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(m.vertices, kCubeVertices);
  ASSERT_EQ(m.vertex_colors.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(m.vertex_colors[i], cube_colour(i)) << i;
  for (std::size_t f = 0; f < 6; ++f) {  // quads fanned from their first corner
    const auto& q = kCubeQuads[f];
    EXPECT_EQ(m.triangles[2 * f], (std::array<std::uint32_t, 3>{q[0], q[1], q[2]}));
    EXPECT_EQ(m.triangles[2 * f + 1], (std::array<std::uint32_t, 3>{q[0], q[2], q[3]}));
  }
  EXPECT_TRUE(m.corner_uvs.empty());
  EXPECT_NO_THROW(m.validate());
}

TEST_F(MeshLoader, ObjCubeWithVertexColours) { expect_cube(load_figure_mesh(write("cube.obj", cube_obj()))); }

TEST_F(MeshLoader, ObjNegativeIndicesAndVertexReferenceForms) {
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
      "f 1 2 3\nf -3 -2 -1\nf 1/1 2/2 3/3\nf 1//1 2//1 3//1\nf 1/1/1 2/2/1 3/3/1\nf -3/-3/-1 -2/-2/-1 "
      "-1/-1/-1\n"
      "v 0 0 1\nf 1 2 -1\n";
  const FigureMesh m = load_figure_mesh(write("forms.OBJ", obj));
  ASSERT_EQ(m.triangles.size(), 7u);
  for (std::size_t t = 0; t < 6; ++t) EXPECT_EQ(m.triangles[t], (std::array<std::uint32_t, 3>{0, 1, 2})) << t;
  EXPECT_EQ(m.triangles[6], (std::array<std::uint32_t, 3>{0, 1, 3}));
  EXPECT_TRUE(m.vertex_colors.empty());
  EXPECT_EQ(m.color_at(0, 0.3f, 0.3f), (Rgb8{200, 200, 200}));  // clay
}

TEST_F(MeshLoader, ObjPentagonIsFanned) {
  const FigureMesh m =
      load_figure_mesh(write("p.obj", "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\n"));
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[2], (std::array<std::uint32_t, 3>{0, 3, 4}));
}

TEST_F(MeshLoader, ObjTextureThroughMtlAndPng) {
  Image tex(2, 2);
  tex.at(0, 0) = {255, 0, 0};    // top left
  tex.at(1, 0) = {0, 255, 0};    // top right
  tex.at(0, 1) = {0, 0, 255};    // bottom left
  tex.at(1, 1) = {255, 255, 0};  // bottom right
  write_png(tex, dir_ / "skin.png");
  write("m.mtl", "newmtl skin\nKd 1 1 1\nmap_Kd -s 1 1 1 skin.png\n");
  const std::string obj =
      "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl skin\n"
      "f 1/1 2/2 3/3 4/4\n";
  const FigureMesh m = load_figure_mesh(write("tex.obj", obj));
  ASSERT_EQ(m.triangles.size(), 2u);
  ASSERT_EQ(m.corner_uvs.size(), 6u);
  EXPECT_EQ(m.texture.width, 2);
  EXPECT_NO_THROW(m.validate());
  // uv (0,0) is the bottom left of the image.
  EXPECT_EQ(m.color_at(0, 0.1f, 0.0f), (Rgb8{0, 0, 255}));    // near corner 0, uv ~ (0.1, 0)
  EXPECT_EQ(m.color_at(0, 0.9f, 0.0f), (Rgb8{255, 255, 0}));  // near corner 1, uv ~ (0.9, 0)
  EXPECT_EQ(m.color_at(0, 0.0f, 0.95f), (Rgb8{0, 255, 0}));   // near corner 2, uv ~ (0.95, 0.95)
  EXPECT_EQ(m.color_at(1, 0.0f, 0.95f), (Rgb8{255, 0, 0}));   // triangle 1 corner 2 is uv (0, 1)
}

TEST_F(MeshLoader, ObjErrorsNameTheFileTheLineAndTheProblem) {
  EXPECT_NE(error_of(write("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"))
                .find("line 4: vertex index 9 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of(write("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")).find("out of range"),
            std::string::npos);
  EXPECT_NE(error_of(write("nan.obj", "v 0 0 0\nv nan 0 0\n")).find("line 2: coordinate 'nan' is not finite"),
            std::string::npos);
  EXPECT_NE(error_of(write("inf.obj", "v 0 0 inf\n")).find("not finite"), std::string::npos);
  EXPECT_NE(error_of(write("huge.obj", "v 0 0 1e300\n")).find("float"), std::string::npos);
  EXPECT_NE(error_of(write("word.obj", "v 0 0 zero\n")).find("not a number"), std::string::npos);
  EXPECT_NE(error_of(write("stmt.obj", "v 0 0 0\nbogus 1 2\n")).find("line 2: unknown statement 'bogus'"),
            std::string::npos);
  EXPECT_NE(error_of(write("two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n")).find("at least 3"), std::string::npos);
  EXPECT_NE(error_of(write("slash.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/ 2 3\n")).find("malformed"),
            std::string::npos);
  EXPECT_NE(error_of(write("vt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n"))
                .find("texture coordinate index 1"),
            std::string::npos);
  EXPECT_NE(error_of(write("nomtl.obj", "mtllib missing.mtl\n")).find("missing.mtl"), std::string::npos);
  write("jpg.mtl", "newmtl a\nmap_Kd skin.jpg\n");
  EXPECT_NE(error_of(write("jpg.obj", "mtllib jpg.mtl\nusemtl a\n")).find("only PNG textures are supported"),
            std::string::npos);
  EXPECT_NE(error_of(write("undef.obj", "usemtl nothing\n")).find("not defined"), std::string::npos);
  EXPECT_NE(error_of(dir_ / "absent.obj").find("cannot"), std::string::npos);
  EXPECT_NE(error_of(write("cube.off", "OFF\n")).find("unknown mesh format"), std::string::npos);
}

// --- PLY

enum class Encoding { Ascii, LittleEndian, BigEndian };

template <typename T>
void put(std::string& out, T value, bool big) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (big == (std::endian::native == std::endian::little)) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

// The cube as PLY, with properties and elements a loader must skip: a vertex "confidence" before the
// colours, a face "flags" before the index list (int count, uint indices), and an "edge" element between.
std::string cube_ply(Encoding enc) {
  const char* format = enc == Encoding::Ascii          ? "ascii"
                       : enc == Encoding::LittleEndian ? "binary_little_endian"
                                                       : "binary_big_endian";
  std::string s =
      std::string("ply\nformat ") + format +
      " 1.0\ncomment made by the test\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property double z\nproperty float confidence\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nelement edge 2\nproperty list uchar int vertex_indices\nproperty short "
      "weight\nelement face 6\nproperty uchar flags\nproperty list int uint vertex_indices\nend_header\n";
  const bool big = enc == Encoding::BigEndian;
  for (std::size_t i = 0; i < 8; ++i) {
    const auto& v = kCubeVertices[i];
    const Rgb8 c = cube_colour(i);
    if (enc == Encoding::Ascii) {
      char line[128];
      std::snprintf(line, sizeof line, "%f %f %f 0.5 %d %d %d\n", v.x(), v.y(), v.z(), c.r, c.g, c.b);
      s += line;
    } else {
      put(s, v.x(), big), put(s, v.y(), big), put(s, double(v.z()), big), put(s, 0.5f, big);
      put(s, c.r, big), put(s, c.g, big), put(s, c.b, big);
    }
  }
  for (int e = 0; e < 2; ++e) {
    if (enc == Encoding::Ascii) {
      char line[32];
      std::snprintf(line, sizeof line, "2 0 %d -7\n", e + 1);
      s += line;
    } else {
      put(s, std::uint8_t(2), big), put(s, std::int32_t(0), big), put(s, std::int32_t(e + 1), big);
      put(s, std::int16_t(-7), big);
    }
  }
  for (const auto& q : kCubeQuads) {
    if (enc == Encoding::Ascii) {
      s += "3 4";
      for (auto i : q) s.append(" ").append(std::to_string(i));
      s += "\n";
    } else {
      put(s, std::uint8_t(3), big), put(s, std::int32_t(4), big);
      for (auto i : q) put(s, std::uint32_t(i), big);
    }
  }
  return s;
}

TEST_F(MeshLoader, PlyAsciiLittleAndBigEndianGiveTheSameCube) {
  const FigureMesh a = load_figure_mesh(write("a.ply", cube_ply(Encoding::Ascii)));
  const FigureMesh le = load_figure_mesh(write("le.ply", cube_ply(Encoding::LittleEndian)));
  const FigureMesh be = load_figure_mesh(write("be.PLY", cube_ply(Encoding::BigEndian)));
  expect_cube(a);
  expect_cube(le);
  expect_cube(be);
  EXPECT_EQ(a.vertices, le.vertices);
  EXPECT_EQ(a.vertices, be.vertices);
  EXPECT_EQ(a.triangles, be.triangles);
  EXPECT_EQ(a.vertex_colors, be.vertex_colors);
  // The same cube as OBJ.
  const FigureMesh obj = load_figure_mesh(write("cube.obj", cube_obj()));
  EXPECT_EQ(obj.vertices, be.vertices);
  EXPECT_EQ(obj.triangles, be.triangles);
  EXPECT_EQ(obj.vertex_colors, be.vertex_colors);
}

TEST_F(MeshLoader, PlyFloatColoursAndSniffedFormat) {
  const std::string ply =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\nproperty float "
      "z\r\n"
      "property float r\r\nproperty float g\r\nproperty float b\r\nelement face 1\r\n"
      "property list uchar int vertex_index\r\nend_header\r\n0 0 0 1 0 0\r\n1 0 0 0 1 0\r\n0 1 0 0 0 "
      "0.5\r\n3 0 1 2\r\n";
  const FigureMesh m = load_figure_mesh(write("no-extension", ply));
  ASSERT_EQ(m.vertex_colors.size(), 3u);
  EXPECT_EQ(m.vertex_colors[0], (Rgb8{255, 0, 0}));
  EXPECT_EQ(m.vertex_colors[2], (Rgb8{0, 0, 128}));
  EXPECT_EQ(m.color_at(0, 1.0f, 0.0f), (Rgb8{0, 255, 0}));
  EXPECT_EQ(m.color_at(0, 0.5f, 0.0f), (Rgb8{128, 128, 0}));
}

TEST_F(MeshLoader, PlyErrorsNameTheFileTheElementAndTheProblem) {
  const std::string le = cube_ply(Encoding::LittleEndian);
  const std::string truncated = error_of(write("trunc.ply", le.substr(0, le.size() - 5)));
  EXPECT_NE(truncated.find("element 'face' 5"), std::string::npos) << truncated;
  EXPECT_NE(truncated.find("truncated"), std::string::npos) << truncated;
  EXPECT_NE(truncated.find("byte offset"), std::string::npos) << truncated;

  std::string range = cube_ply(Encoding::Ascii);
  range.replace(range.rfind("3 4 1 3 7 5"), 11, "3 4 1 3 7 8");
  const std::string range_msg = error_of(write("range.ply", range));
  EXPECT_NE(range_msg.find("vertex index 8 is out of range"), std::string::npos) << range_msg;
  EXPECT_NE(range_msg.find("element 'face' 5"), std::string::npos) << range_msg;

  std::string big = le;
  big.replace(big.find("element vertex 8"), 16, "element vertex 80000000");
  EXPECT_NE(error_of(write("count.ply", big)).find("count 80000000 is larger than the file"),
            std::string::npos);

  std::string unknown = le;
  unknown.replace(unknown.find("binary_little_endian"), 20, "binary_middle_endian");
  EXPECT_NE(
      error_of(write("format.ply", unknown)).find("header line 2: unknown format 'binary_middle_endian'"),
      std::string::npos);

  std::string nan_ascii = cube_ply(Encoding::Ascii);
  nan_ascii.replace(nan_ascii.find("end_header\n") + 11, 8, "     nan");
  const std::string nan_msg = error_of(write("nan.ply", nan_ascii));
  EXPECT_NE(nan_msg.find("not finite"), std::string::npos) << nan_msg;
  EXPECT_NE(nan_msg.find("element 'vertex' 0"), std::string::npos) << nan_msg;

  std::string nan_binary = le;
  const float nan = std::nanf("");
  std::memcpy(&nan_binary[nan_binary.find("end_header\n") + 11 + 23 + 4], &nan, 4);  // vertex 1, y
  EXPECT_NE(error_of(write("nanb.ply", nan_binary)).find("element 'vertex' 1 (byte offset"),
            std::string::npos);

  EXPECT_NE(error_of(write("magic.ply", "plx\n")).find("not a PLY file"), std::string::npos);
  EXPECT_NE(error_of(write("noend.ply", "ply\nformat ascii 1.0\nelement vertex 0\n")).find("end_header"),
            std::string::npos);
  EXPECT_NE(
      error_of(write("prop.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n"))
          .find("unknown property type"),
      std::string::npos);
  EXPECT_NE(error_of(write("noxyz.ply",
                           "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n"))
                .find("needs properties x, y and z"),
            std::string::npos);
  std::string extra = le + "junk";
  EXPECT_NE(error_of(write("extra.ply", extra)).find("after the last element"), std::string::npos);
  std::string list = le;  // a face list count that claims more indices than the file holds
  list[list.size() - 4 * 4 - 4] = char(200);
  EXPECT_NE(error_of(write("list.ply", list)).find("runs past the end"), std::string::npos);
}

TEST_F(MeshLoader, BytesLevelEntryPointsNameTheirSource) {
  try {
    parse_obj("f 1 2 3\n", "<memory>", dir_);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()), "<memory>: line 1: vertex index 1 is out of range (there are 0 so far)");
  }
  const std::string ply = cube_ply(Encoding::BigEndian);
  const FigureMesh m = parse_ply({reinterpret_cast<const std::uint8_t*>(ply.data()), ply.size()}, "<memory>");
  expect_cube(m);
}

// --- placement, catalog, mesh helpers

// The cube's 12 triangles as STL writes them: every corner repeated per facet, normals that nobody checks.
std::string cube_stl_ascii() {
  std::string s = "solid cube\n";
  for (const auto& q : kCubeQuads) {
    for (const auto& t :
         {std::array<std::uint32_t, 3>{q[0], q[1], q[2]}, std::array<std::uint32_t, 3>{q[0], q[2], q[3]}}) {
      s += "  facet normal 0 0 0\n    outer loop\n";
      for (auto i : t) {
        char line[96];
        std::snprintf(line, sizeof line, "      vertex %g %g %g\n", kCubeVertices[i].x(),
                      kCubeVertices[i].y(), kCubeVertices[i].z());
        s += line;
      }
      s += "    endloop\n  endfacet\n";
    }
  }
  return s + "endsolid cube\n";
}

std::string cube_stl_binary(const std::string& header = "solid but binary") {
  std::string s = header;
  s.resize(80, ' ');
  auto put32 = [&](std::uint32_t x) {
    for (int b = 0; b < 4; ++b) s.push_back(char((x >> (8 * b)) & 0xFFU));
  };
  put32(12);
  for (const auto& q : kCubeQuads) {
    for (const auto& t :
         {std::array<std::uint32_t, 3>{q[0], q[1], q[2]}, std::array<std::uint32_t, 3>{q[0], q[2], q[3]}}) {
      for (int k = 0; k < 3; ++k) put32(0);  // the normal
      for (auto i : t) {
        for (int k = 0; k < 3; ++k) put32(std::bit_cast<std::uint32_t>(kCubeVertices[i][k]));
      }
      s.push_back('\0');
      s.push_back('\0');
    }
  }
  return s;
}

// Welding gives 8 vertices in first-seen order; every triangle keeps its corners' positions and winding.
void expect_stl_cube(const FigureMesh& m) {
  ASSERT_EQ(m.vertices.size(), 8u);
  ASSERT_EQ(m.triangles.size(), 12u);
  std::size_t t = 0;
  for (const auto& q : kCubeQuads) {
    for (const auto& want :
         {std::array<std::uint32_t, 3>{q[0], q[1], q[2]}, std::array<std::uint32_t, 3>{q[0], q[2], q[3]}}) {
      for (int k = 0; k < 3; ++k)
        EXPECT_EQ(m.vertices[m.triangles[t][std::size_t(k)]], kCubeVertices[want[std::size_t(k)]]) << t;
      ++t;
    }
  }
  EXPECT_TRUE(m.vertex_colors.empty());
  EXPECT_NO_THROW(m.validate());
}

TEST_F(MeshLoader, StlAsciiAndBinaryGiveTheSameWeldedCube) {
  expect_stl_cube(load_figure_mesh(write("cube.stl", cube_stl_ascii())));
  // A binary file whose header begins with "solid" is still binary: its size says so.
  expect_stl_cube(load_figure_mesh(write("cube-binary.STL", cube_stl_binary())));
}

TEST_F(MeshLoader, StlDropsTrianglesWithTwoEqualCorners) {
  std::string s = cube_stl_ascii();
  s.insert(s.rfind("endsolid"),
           "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\n");
  const FigureMesh m = load_figure_mesh(write("degenerate.stl", s));
  EXPECT_EQ(m.triangles.size(), 12u);
}

TEST_F(MeshLoader, StlErrorsNameTheFileTheLineOrTriangleAndTheProblem) {
  const std::string good = cube_stl_ascii();
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  EXPECT_NE(error_of(write("nan.stl", with("vertex 0 0 0", "vertex nan 0 0")))
                .find("line 4: 'nan' is not a finite number"),
            std::string::npos);
  EXPECT_NE(error_of(write("four.stl", with("    endloop", "      vertex 1 1 1\n    endloop")))
                .find("line 7: a facet with more than 3 vertices"),
            std::string::npos);
  EXPECT_NE(error_of(write("words.stl", with("vertex 0 0 0", "vertex 0 0")))
                .find("line 4: 'vertex' takes three numbers"),
            std::string::npos);
  EXPECT_NE(
      error_of(write("open.stl", good.substr(0, good.find("endloop")))).find("the file ends inside a facet"),
      std::string::npos);
  EXPECT_NE(
      error_of(write("noend.stl", good.substr(0, good.rfind("endsolid")))).find("ends before 'endsolid'"),
      std::string::npos);
  EXPECT_NE(error_of(write("word.stl", with("outer loop", "outer loop\nbogus")))
                .find("line 4: unknown statement 'bogus'"),
            std::string::npos);
  EXPECT_NE(
      error_of(write("empty.stl", "solid nothing\nendsolid nothing\n")).find("no triangle with an area"),
      std::string::npos);
  // Binary: a size that does not match the count, and a corner that is not a number.
  std::string bin = cube_stl_binary("binary");
  EXPECT_NE(error_of(write("short.stl", bin.substr(0, bin.size() - 1))).find("nor binary STL"),
            std::string::npos);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(bin.data() + 84 + 50 * 3 + 12 + 12 + 4, &nan, 4);  // triangle 3, corner 2, y
  EXPECT_NE(
      error_of(write("nan-binary.stl", bin)).find("triangle 3 (byte 258): corner 2 is not a finite number"),
      std::string::npos);
  EXPECT_NE(error_of(write("tiny.stl", "abc")).find("too short for binary STL"), std::string::npos);
}

TEST(Figure, TurnUpMakesTheGivenAxisZAndKeepsTheWinding) {
  FigureMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.triangles = {{0, 2, 1}};
  auto normal = [&] {
    const Eigen::Vector3f a = m.vertices[m.triangles[0][1]] - m.vertices[m.triangles[0][0]];
    const Eigen::Vector3f b = m.vertices[m.triangles[0][2]] - m.vertices[m.triangles[0][0]];
    return Eigen::Vector3f(a.cross(b).normalized());
  };
  const Eigen::Vector3f before = normal();  // -z
  FigureMesh y_up = m;
  turn_up(y_up, UpAxis::y);
  EXPECT_EQ(y_up.vertices[2], Eigen::Vector3f(0, 0, 1));   // y -> z
  EXPECT_EQ(y_up.vertices[3], Eigen::Vector3f(0, -1, 0));  // z -> -y
  EXPECT_EQ(y_up.vertices[1], Eigen::Vector3f(1, 0, 0));
  FigureMesh x_up = m;
  turn_up(x_up, UpAxis::x);
  EXPECT_EQ(x_up.vertices[1], Eigen::Vector3f(0, 0, 1));   // x -> z
  EXPECT_EQ(x_up.vertices[3], Eigen::Vector3f(-1, 0, 0));  // z -> -x
  FigureMesh z_up = m;
  turn_up(z_up, UpAxis::z);
  EXPECT_EQ(z_up.vertices, m.vertices);
  // A rotation: lengths and the winding (the normal turned with the mesh) are kept.
  m = y_up;
  EXPECT_NEAR((normal() - Eigen::Vector3f(before.x(), -before.z(), before.y())).norm(), 0.0f, 1e-6f);
}

TEST(Figure, FitCentresOnTheAxisAndScalesIntoTheRows) {
  FigureMesh m;
  // A box 100 wide (x 10..110), 40 deep (y -20..20), 1000 tall (z 5..1005): its height decides.
  m.vertices = {{10, -20, 5}, {110, 20, 1005}, {110, -20, 5}};
  m.triangles = {{0, 1, 2}};
  Placement p = fit_placement(m, 0.0, 255.5);
  EXPECT_NEAR(p.scale, 0.9 * 255.5 / 1000.0, 1e-12);
  place(m, p);
  const auto [lo, hi] = m.bounds();
  EXPECT_NEAR(0.5 * (lo.x() + hi.x()), 0.0, 1e-4);
  EXPECT_NEAR(0.5 * (lo.y() + hi.y()), 0.0, 1e-4);
  EXPECT_NEAR(lo.z(), 0.05 * 255.5, 1e-3);
  EXPECT_NEAR(hi.z(), 0.95 * 255.5, 1e-3);
  // A flat, wide disc: its radius decides, and the rows' origin moves it up with them.
  FigureMesh disc;
  disc.vertices = {{-1000, 0, 0}, {1000, 0, 10}, {0, 500, 0}};
  disc.triangles = {{0, 1, 2}};
  p = fit_placement(disc, 40.0, 255.5);
  place(disc, p);
  double radius = 0;
  for (const auto& v : disc.vertices) radius = std::max(radius, std::hypot(double(v.x()), double(v.y())));
  EXPECT_NEAR(radius, kFitRadiusMm, 1e-3);
  EXPECT_NEAR(disc.bounds()[0].z(), 40.0 + 0.05 * 255.5, 1e-3);
  FigureMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  flat.triangles = {{0, 1, 2}};
  EXPECT_THROW(fit_placement(flat, 0.0, 255.5), ArgumentError);
}

TEST(Figure, PlaceScalesAboutTheOriginThenOffsets) {
  FigureMesh m;
  m.vertices = {{1, 2, 3}};
  place(m, {2.0, Vec3(10, 0, -1)});
  EXPECT_EQ(m.vertices[0], Eigen::Vector3f(12, 4, 5));
  EXPECT_THROW(place(m, {0.0, Vec3::Zero()}), ArgumentError);
  EXPECT_THROW(place(m, {1.0, Vec3(std::nan(""), 0, 0)}), ArgumentError);
}

TEST(Figure, CatalogNamesBuildAndUnknownNamesAreListed) {
  const auto catalog = figure_catalog();
  std::vector<std::string> names;
  for (const auto& f : catalog) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"head", "calibration-cylinder", "calibration-sphere"}));
  for (const auto& f : catalog) EXPECT_FALSE(f.description.empty());
  try {
    make_figure("teapot");
    FAIL() << "no error";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("teapot"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("head, calibration-cylinder, calibration-sphere"),
              std::string::npos);
  }
  const FigureMesh cyl = make_figure("calibration-cylinder");
  const auto [lo, hi] = cyl.bounds();
  EXPECT_FLOAT_EQ(lo.z(), 0.0f);
  EXPECT_FLOAT_EQ(hi.z(), 200.0f);
  EXPECT_NEAR(hi.x(), 60.0f, 1e-4);
  const FigureMesh sph = make_figure("calibration-sphere");
  for (const auto& v : sph.vertices) ASSERT_NEAR((v.cast<double>() - Vec3(0, 0, 120)).norm(), 50.0, 1e-4);
}

TEST(Figure, CalibrationFiguresAreClosedAndOutward) {
  for (const char* name : {"calibration-cylinder", "calibration-sphere"}) {
    const FigureMesh m = make_figure(name);
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
    double volume = 0;
    for (const auto& t : m.triangles) {
      for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
      const Vec3 a = m.vertices[t[0]].cast<double>(), b = m.vertices[t[1]].cast<double>(),
                 c = m.vertices[t[2]].cast<double>();
      volume += a.dot(b.cross(c)) / 6.0;
    }
    for (const auto& [e, n] : directed) {
      ASSERT_EQ(n, 1) << name;
      ASSERT_TRUE(directed.count({e.second, e.first})) << name;
    }
    const double expected = std::string(name) == "calibration-cylinder"
                                ? std::numbers::pi * 60 * 60 * 200
                                : 4.0 / 3.0 * std::numbers::pi * 50 * 50 * 50;
    EXPECT_NEAR(volume, expected, 0.002 * expected) << name;
  }
}

TEST(Figure, ValidateAndBoundsReportProblems) {
  FigureMesh m;
  EXPECT_THROW(m.bounds(), ArgumentError);
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 3}};
  EXPECT_THROW(m.validate(), ArgumentError);
  m.triangles = {{0, 1, 2}};
  m.vertex_colors = {{1, 2, 3}};
  EXPECT_THROW(m.validate(), ArgumentError);
  m.vertex_colors.clear();
  m.corner_uvs = {{0, 0}, {1, 0}, {0, 1}};
  EXPECT_THROW(m.validate(), ArgumentError);  // no texture image
}

}  // namespace
}  // namespace scanmesh::sim

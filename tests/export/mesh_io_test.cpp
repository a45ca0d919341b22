#include "scanmesh/export/mesh_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "grid/test_grids.hpp"
#include "meshing/test_meshes.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {
using namespace scanmesh::formats;  // NOLINT(google-build-using-namespace): the tests name the formats' API
                                    // unqualified
namespace {

namespace fs = std::filesystem;

// The subset of OBJ that write_obj produces, read strictly: any other statement, a malformed number, an extra
// or missing field, or an index that does not refer to an element already read is an error.
struct ObjFile {
  struct Face {
    std::array<int, 3> v{}, vt{};  // 1-based, as written
    std::string group;
  };
  std::vector<std::string> comments;
  std::vector<Vec3> v;
  std::vector<Vec2> vt;
  std::vector<Face> faces;
  std::vector<std::string> groups;  // in file order
  std::vector<std::vector<int>> lines;
  std::vector<std::string> line_comments;  // the comment just before each `l`
  std::string mtllib, usemtl;              // at most one of each, before the first group
};

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = s.find(' ', start);
    out.push_back(s.substr(start, end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return out;
}

template <typename T>
T number(std::string_view token, std::size_t line) {
  T value{};
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec != std::errc() || end != token.data() + token.size() || token.empty()) {
    throw std::runtime_error(fmt::format("line {}: \"{}\" is not a number", line, token));
  }
  return value;
}

int index(std::string_view token, std::size_t count, std::size_t line) {
  const int i = number<int>(token, line);
  if (i < 1 || std::size_t(i) > count) {
    throw std::runtime_error(fmt::format("line {}: index {} outside 1..{}", line, i, count));
  }
  return i;
}

ObjFile read_obj_strict(const fs::path& path) {
  const std::string text = read_file_text(path, 64u << 20);
  if (text.empty() || text.back() != '\n') throw std::runtime_error("file does not end with a newline");
  ObjFile obj;
  std::string last_comment;
  std::size_t line_no = 0, start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    const std::string_view line(text.data() + start, end - start);
    start = end + 1;
    ++line_no;
    if (line.find('\r') != std::string_view::npos || line.empty()) {
      throw std::runtime_error(fmt::format("line {}: empty or carriage return", line_no));
    }
    if (line[0] == '#') {
      obj.comments.emplace_back(line);
      last_comment = line;
      continue;
    }
    const auto f = split(line);
    const std::string_view kind = f[0];
    if (kind == "v" && f.size() == 4) {
      obj.v.emplace_back(number<double>(f[1], line_no), number<double>(f[2], line_no),
                         number<double>(f[3], line_no));
    } else if (kind == "vt" && f.size() == 3) {
      obj.vt.emplace_back(number<double>(f[1], line_no), number<double>(f[2], line_no));
    } else if (kind == "mtllib" && f.size() == 2 && !f[1].empty() && obj.mtllib.empty() &&
               obj.groups.empty()) {
      obj.mtllib = f[1];
    } else if (kind == "usemtl" && f.size() == 2 && !f[1].empty() && !obj.mtllib.empty() &&
               obj.usemtl.empty() && obj.groups.empty()) {
      obj.usemtl = f[1];
    } else if (kind == "g" && f.size() == 2 && !f[1].empty()) {
      obj.groups.emplace_back(f[1]);
    } else if (kind == "f" && f.size() == 4) {
      if (obj.groups.empty())
        throw std::runtime_error(fmt::format("line {}: face before any group", line_no));
      ObjFile::Face face;
      face.group = obj.groups.back();
      for (std::size_t k = 0; k < 3; ++k) {
        const std::size_t slash = f[k + 1].find('/');
        if (slash == std::string_view::npos) throw std::runtime_error(fmt::format("line {}: no vt", line_no));
        face.v[k] = index(f[k + 1].substr(0, slash), obj.v.size(), line_no);
        face.vt[k] = index(f[k + 1].substr(slash + 1), obj.vt.size(), line_no);
      }
      obj.faces.push_back(face);
    } else if (kind == "l" && f.size() >= 3) {
      std::vector<int> chain;
      for (std::size_t k = 1; k < f.size(); ++k) chain.push_back(index(f[k], obj.v.size(), line_no));
      obj.lines.push_back(chain);
      obj.line_comments.push_back(last_comment);
    } else {
      throw std::runtime_error(fmt::format("line {}: unexpected \"{}\"", line_no, line));
    }
    last_comment.clear();
  }
  return obj;
}

class MeshIo : public ::testing::Test {
 protected:
  fs::path dir_ = scanmesh::testing::temp_dir("mesh-io");
  void TearDown() override { fs::remove_all(dir_); }
};

TEST_F(MeshIo, BandAcrossTheSeamReadsBackStrictly) {
  const auto band = testing::cylinder_band();
  const TriangleMesh& m = band.mesh;
  const fs::path path = dir_ / "band.obj";
  write_obj(path, m, {"chin", "left cheek"});
  const ObjFile obj = read_obj_strict(path);

  ASSERT_FALSE(obj.comments.empty());
  EXPECT_EQ(obj.comments[0].rfind("# scanmesh mesh: 32 nodes, 32 triangles", 0), 0u) << obj.comments[0];
  ASSERT_EQ(obj.v.size(), 32u);
  // Two corners below the seam get a copy one turn up: node 0 (in triangles 15 and 31) and node 16 (in 31).
  EXPECT_EQ(obj.vt.size(), 34u);
  ASSERT_EQ(obj.faces.size(), 32u);
  EXPECT_EQ(obj.groups, (std::vector<std::string>{"chin", "left_cheek"}));
  ASSERT_EQ(obj.lines.size(), 1u);
  EXPECT_EQ(obj.lines[0], (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_NE(obj.line_comments[0].find("line 3"), std::string::npos) << obj.line_comments[0];

  for (std::size_t i = 0; i < obj.v.size(); ++i) EXPECT_EQ(obj.v[i], m.xyz[i]) << i;  // shortest round trip
  for (const Vec2& t : obj.vt) {
    EXPECT_GE(t.x(), 0.0);
    EXPECT_LT(t.x(), 2.0);
    EXPECT_GE(t.y(), 0.0);
    EXPECT_LE(t.y(), 1.0);
  }
  // Faces in region order with the mesh's corners; texture u is the node's u unwrapped by whole turns, and no
  // face spans more than half a turn of texture.
  for (std::size_t i = 0; i < obj.faces.size(); ++i) {
    const auto& face = obj.faces[i];
    EXPECT_EQ(face.group, i < 16 ? "chin" : "left_cheek");
    double lo = 10, hi = -10;
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(face.v[k] - 1, m.triangles[i][k]) << i;
      const Vec2 t = obj.vt[std::size_t(face.vt[k] - 1)];
      const Vec2 uv = m.uv[std::size_t(face.v[k] - 1)];
      const double turns = t.x() - uv.x() / m.n_angle;
      EXPECT_NEAR(turns, std::round(turns), 1e-12) << i;
      EXPECT_NEAR(t.y(), uv.y() / (m.n_height - 1), 1e-12) << i;
      lo = std::min(lo, t.x());
      hi = std::max(hi, t.x());
    }
    EXPECT_LT(hi - lo, 0.5) << "face " << i;
  }
  // Triangle 15 (nodes 15, 0, 16+15) spans u 60 .. 64 in texture: node 0 at s = 1.
  EXPECT_DOUBLE_EQ(obj.vt[std::size_t(obj.faces[15].vt[1] - 1)].x(), 1.0);
  EXPECT_GT(obj.vt[std::size_t(obj.faces[31].vt[2] - 1)].x(), 1.0);
}

TEST_F(MeshIo, GroupsFollowRegionIdsWithDefaultNames) {
  TriangleMesh m = testing::unit_square();
  m.triangle_region = {1, 0};
  const fs::path path = dir_ / "square.obj";
  write_obj(path, m, {"mouth"});
  const ObjFile obj = read_obj_strict(path);
  EXPECT_EQ(obj.groups, (std::vector<std::string>{"mouth", "region-1"}));
  ASSERT_EQ(obj.faces.size(), 2u);
  EXPECT_EQ(obj.faces[0].v, (std::array<int, 3>{1, 3, 4}));  // triangle 1, region 0, comes first
  EXPECT_EQ(obj.faces[0].vt, obj.faces[0].v);                // no seam: vt index = node index
  EXPECT_EQ(obj.vt.size(), 4u);
  EXPECT_TRUE(obj.lines.empty());
  // Writing again replaces the file.
  m.triangle_region = {0, 0};
  write_obj(path, m, {"mouth"});
  EXPECT_EQ(read_obj_strict(path).groups, (std::vector<std::string>{"mouth"}));
}

TEST_F(MeshIo, TextureGivesAMaterialFileBesideTheObj) {
  const auto band = testing::cylinder_band();
  const fs::path path = dir_ / "band.obj";
  write_obj(path, band.mesh, {"chin", "left cheek"}, "band-texture.png");
  const ObjFile obj = read_obj_strict(path);
  EXPECT_EQ(obj.mtllib, "band.mtl");
  EXPECT_EQ(obj.usemtl, kObjMaterial);
  EXPECT_EQ(obj.faces.size(), 32u);
  // The material file, read strictly: every statement known, one material, the texture as its map.
  const std::string mtl = read_file_text(dir_ / "band.mtl", 1u << 16);
  std::vector<std::string> statements;
  std::size_t start = 0;
  while (start < mtl.size()) {
    const std::size_t end = mtl.find('\n', start);
    ASSERT_NE(end, std::string::npos) << "the material file ends without a newline";
    const std::string line = mtl.substr(start, end - start);
    start = end + 1;
    if (line[0] == '#') continue;
    const auto f = split(line);
    const std::set<std::string_view> known = {"newmtl", "Ka", "Kd", "Ks", "d", "illum", "map_Kd"};
    EXPECT_TRUE(known.count(f[0])) << line;
    statements.push_back(line);
  }
  EXPECT_EQ(statements.front(), fmt::format("newmtl {}", kObjMaterial));
  EXPECT_EQ(statements.back(), "map_Kd band-texture.png");
  EXPECT_EQ(std::count_if(statements.begin(), statements.end(),
                          [](const std::string& l) { return l.rfind("newmtl", 0) == 0; }),
            1);
  // Without a texture, no material is named and none written.
  write_obj(dir_ / "plain.obj", band.mesh, {});
  EXPECT_TRUE(read_obj_strict(dir_ / "plain.obj").mtllib.empty());
  EXPECT_FALSE(fs::exists(dir_ / "plain.mtl"));
  EXPECT_THROW(write_obj(dir_ / "bad.obj", band.mesh, {}, "a\nb.png"), ArgumentError);
  EXPECT_FALSE(fs::exists(dir_ / "bad.obj"));
}

TEST_F(MeshIo, RejectsAnInconsistentMesh) {
  TriangleMesh m = testing::unit_square();
  m.triangles[0][1] = 9;
  EXPECT_THROW(write_obj(dir_ / "bad.obj", m, {}), ArgumentError);
  m = testing::unit_square();
  m.triangle_region.clear();
  EXPECT_THROW(write_obj(dir_ / "bad.obj", m, {}), ArgumentError);
  m = testing::unit_square();
  m.n_height = 1;
  EXPECT_THROW(write_obj(dir_ / "bad.obj", m, {}), ArgumentError);
  EXPECT_FALSE(fs::exists(dir_ / "bad.obj"));
}

TEST_F(MeshIo, UnwritableFolderIsAFileError) {
  EXPECT_THROW(write_obj(dir_ / "missing" / "x.obj", testing::unit_square(), {}), FileError);
}

}  // namespace
}  // namespace scanmesh::meshing

// write_ply and write_glb, read back by readers that share no code with the writers: a strict binary PLY
// parser written here, and tinygltf's loader (whose PNG decoding is stb's, not ours).
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "grid/test_grids.hpp"
#include "meshing/test_meshes.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/export/mesh_io.hpp"

namespace scanmesh::meshing {
using namespace scanmesh::formats;  // NOLINT(google-build-using-namespace): the tests name the formats' API
                                    // unqualified
namespace {

namespace fs = std::filesystem;
using Position = std::array<float, 3>;
using testing::cylinder_band;
using testing::CylinderBand;

// ----- a strict reader of the PLY layout docs/formats.md describes ------------------------------------

struct PlyFile {
  std::vector<std::string> header;  // every line up to and including end_header
  std::vector<Position> xyz;
  std::vector<std::array<float, 2>> uv;
  std::vector<std::array<int, 3>> faces;
  std::vector<int> face_region;
  std::vector<std::array<int, 3>> edges;  // vertex1, vertex2, line
};

struct ByteReader {
  const std::vector<std::uint8_t>& bytes;
  std::size_t pos;
  std::uint32_t u32() {
    if (pos + 4 > bytes.size()) throw std::runtime_error("PLY body truncated");
    std::uint32_t x = 0;
    for (int k = 0; k < 4; ++k) x |= std::uint32_t(bytes[pos++]) << (8 * k);
    return x;
  }
  int i32() { return std::bit_cast<int>(u32()); }
  float f32() { return std::bit_cast<float>(u32()); }
  std::uint8_t u8() {
    if (pos >= bytes.size()) throw std::runtime_error("PLY body truncated");
    return bytes[pos++];
  }
};

std::size_t count_after(const std::string& line, const std::string& prefix) {
  if (line.rfind(prefix, 0) != 0)
    throw std::runtime_error(fmt::format("expected \"{}N\", got \"{}\"", prefix, line));
  return std::stoul(line.substr(prefix.size()));
}

// `expected_comments` are the comment lines exactly; everything else in the header must be the fixed layout.
PlyFile read_ply(const fs::path& path, const std::vector<std::string>& expected_comments) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path, 1U << 26);
  const std::string text(bytes.begin(), bytes.end());
  const std::string end = "end_header\n";
  const std::size_t header_end = text.find(end);
  if (header_end == std::string::npos) throw std::runtime_error("no end_header");
  PlyFile ply;
  std::size_t start = 0;
  while (start < header_end + end.size()) {
    const std::size_t nl = text.find('\n', start);
    ply.header.push_back(text.substr(start, nl - start));
    start = nl + 1;
  }
  std::vector<std::string> fixed = {"ply", "format binary_little_endian 1.0"};
  fixed.insert(fixed.end(), expected_comments.begin(), expected_comments.end());
  const std::size_t c = fixed.size();
  if (ply.header.size() != c + 14)
    throw std::runtime_error(fmt::format("{} header lines", ply.header.size()));
  for (std::size_t i = 0; i < c; ++i) {
    if (ply.header[i] != fixed[i])
      throw std::runtime_error(fmt::format("header line {}: {}", i, ply.header[i]));
  }
  const std::size_t n_vertex = count_after(ply.header[c], "element vertex ");
  const std::size_t n_face = count_after(ply.header[c + 6], "element face ");
  const std::size_t n_edge = count_after(ply.header[c + 9], "element edge ");
  const std::vector<std::string> properties = {"property float x",
                                               "property float y",
                                               "property float z",
                                               "property float u",
                                               "property float v",
                                               "",
                                               "property list uchar int vertex_indices",
                                               "property int region",
                                               "",
                                               "property int vertex1",
                                               "property int vertex2",
                                               "property int line",
                                               "end_header"};
  for (std::size_t i = 0; i < properties.size(); ++i) {
    if (!properties[i].empty() && ply.header[c + 1 + i] != properties[i]) {
      throw std::runtime_error(fmt::format("header line {}: {}", c + 1 + i, ply.header[c + 1 + i]));
    }
  }
  const std::size_t body = header_end + end.size();
  if (bytes.size() - body != n_vertex * 20 + n_face * 17 + n_edge * 12) {
    throw std::runtime_error(fmt::format("body is {} bytes", bytes.size() - body));
  }
  ByteReader in{bytes, body};
  for (std::size_t i = 0; i < n_vertex; ++i) {
    const float x = in.f32(), y = in.f32(), z = in.f32(), u = in.f32(), v = in.f32();
    ply.xyz.push_back({x, y, z});
    ply.uv.push_back({u, v});
  }
  auto vertex_index = [&](int i) {
    if (i < 0 || std::size_t(i) >= n_vertex) throw std::runtime_error(fmt::format("vertex index {}", i));
    return i;
  };
  for (std::size_t i = 0; i < n_face; ++i) {
    if (in.u8() != 3) throw std::runtime_error(fmt::format("face {} is not a triangle", i));
    std::array<int, 3> f{};
    for (int& k : f) k = vertex_index(in.i32());
    ply.faces.push_back(f);
    ply.face_region.push_back(in.i32());
  }
  for (std::size_t i = 0; i < n_edge; ++i) {
    const int a = vertex_index(in.i32()), b = vertex_index(in.i32());
    ply.edges.push_back({a, b, in.i32()});
  }
  return ply;
}

// ----- checks on read-back triangles ------------------------------------------------------------------

// Welds vertices with equal positions and counts each undirected edge's uses, and each directed one's.
struct EdgeUse {
  std::map<std::pair<int, int>, int> undirected, directed;
};

EdgeUse edge_use(const std::vector<Position>& xyz, const std::vector<std::array<int, 3>>& faces) {
  std::map<Position, int> weld;
  std::vector<int> id(xyz.size());
  for (std::size_t i = 0; i < xyz.size(); ++i) id[i] = weld.emplace(xyz[i], int(weld.size())).first->second;
  EdgeUse use;
  for (const auto& f : faces) {
    for (std::size_t k = 0; k < 3; ++k) {
      const int a = id[std::size_t(f[k])], b = id[std::size_t(f[(k + 1) % 3])];
      ++use.directed[{a, b}];
      ++use.undirected[{std::min(a, b), std::max(a, b)}];
    }
  }
  return use;
}

// The band is open at its two rings (32 edges used once) and closed around the seam: every other edge is
// used twice, once in each direction (consistent winding).
void expect_band_watertight(const std::vector<Position>& xyz, const std::vector<std::array<int, 3>>& faces) {
  const EdgeUse use = edge_use(xyz, faces);
  int once = 0, twice = 0;
  for (const auto& [e, count] : use.undirected) {
    if (count == 1) ++once;
    if (count == 2) {
      ++twice;
      EXPECT_EQ(use.directed.count({e.second, e.first}), 1U) << e.first << "-" << e.second;
    }
    EXPECT_LE(count, 2) << e.first << "-" << e.second;
  }
  EXPECT_EQ(once, 2 * CylinderBand::kRing);
  EXPECT_EQ(twice, 2 * CylinderBand::kRing);
}

TEST(MeshExport, PlyOfTheBandReadsBackStrictly) {
  const CylinderBand band = cylinder_band();
  const TriangleMesh& mesh = band.mesh;
  const fs::path path = scanmesh::testing::temp_dir("export-ply") / "band.ply";
  write_ply(path, mesh, {"lower", "upper band"});
  // Nodes 0 and 16 are corners below the seam of triangles 15 and 31: one copy each, in that order.
  const PlyFile ply = read_ply(
      path, {"comment scanmesh mesh: 32 nodes, 32 triangles, 1 animation line chains",
             "comment x y z: turntable frame, mm. u v: grid index space (u / 64, v / 63), u periodic",
             "comment vertices 32..33 repeat seam nodes one turn up for the triangles across the seam",
             "comment region 0 lower", "comment region 1 upper_band"});
  ASSERT_EQ(ply.xyz.size(), mesh.node_count() + 2);
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    EXPECT_NEAR(ply.xyz[i][0], mesh.xyz[i].x(), 1e-4);
    EXPECT_NEAR(ply.xyz[i][2], mesh.xyz[i].z(), 1e-4);
    EXPECT_FLOAT_EQ(ply.uv[i][0], float(mesh.uv[i].x() / 64));
    EXPECT_FLOAT_EQ(ply.uv[i][1], float(mesh.uv[i].y() / 63));
  }
  EXPECT_EQ(ply.xyz[32], ply.xyz[0]);
  EXPECT_EQ(ply.xyz[33], ply.xyz[16]);
  EXPECT_FLOAT_EQ(ply.uv[32][0], 1.0F);
  EXPECT_FLOAT_EQ(ply.uv[33][0], float(66.0 / 64));
  ASSERT_EQ(ply.faces.size(), mesh.triangle_count());
  EXPECT_EQ(ply.face_region, mesh.triangle_region);
  for (std::size_t t = 0; t < ply.faces.size(); ++t) {
    float lo = 2, hi = -1;
    for (const int v : ply.faces[t]) {
      lo = std::min(lo, ply.uv[std::size_t(v)][0]);
      hi = std::max(hi, ply.uv[std::size_t(v)][0]);
      EXPECT_GE(ply.uv[std::size_t(v)][1], 0.0F);
      EXPECT_LE(ply.uv[std::size_t(v)][1], 1.0F);
    }
    EXPECT_GE(lo, 0.0F) << t;
    EXPECT_LT(hi, 2.0F) << t;
    EXPECT_LT(hi - lo, 0.1F) << "triangle " << t << " smears across the seam";
  }
  EXPECT_EQ(ply.faces[15], (std::array<int, 3>{15, 32, 31}));
  ASSERT_EQ(ply.edges.size(), 8U);
  for (std::size_t k = 0; k < 8; ++k) {
    EXPECT_EQ(ply.edges[k], (std::array<int, 3>{int(k), int(k) + 1, 3}));
  }
  expect_band_watertight(ply.xyz, ply.faces);
}

TEST(MeshExport, PlyRefusesAnInconsistentMesh) {
  TriangleMesh mesh = testing::unit_square();
  mesh.triangles[1][2] = 7;
  const fs::path path = scanmesh::testing::temp_dir("export-ply-bad") / "bad.ply";
  try {
    write_ply(path, mesh, {});
    FAIL() << "no error";
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(e.what(), "write_ply: triangle 1 uses node 7, the mesh has 4 nodes");
  }
  EXPECT_FALSE(fs::exists(path));
}

// ----- glTF through tinygltf ---------------------------------------------------------------------------

tinygltf::Model load_glb(const fs::path& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  if (!loader.LoadBinaryFromFile(&model, &err, &warn, path.string())) {
    throw std::runtime_error(fmt::format("tinygltf: {}", err));
  }
  if (!warn.empty()) throw std::runtime_error(fmt::format("tinygltf warns: {}", warn));
  return model;
}

template <typename T, std::size_t N>
std::vector<std::array<T, N>> read_accessor(const tinygltf::Model& model, int index) {
  const tinygltf::Accessor& a = model.accessors.at(std::size_t(index));
  const tinygltf::BufferView& view = model.bufferViews.at(std::size_t(a.bufferView));
  const auto& data = model.buffers.at(std::size_t(view.buffer)).data;
  const std::size_t stride = view.byteStride != 0 ? view.byteStride : sizeof(T) * N;
  std::vector<std::array<T, N>> out(a.count);
  for (std::size_t i = 0; i < a.count; ++i) {
    const std::size_t at = view.byteOffset + a.byteOffset + i * stride;
    if (at + sizeof(T) * N > view.byteOffset + view.byteLength)
      throw std::runtime_error("accessor overruns its view");
    std::memcpy(out[i].data(), data.data() + at, sizeof(T) * N);
  }
  return out;
}

const tinygltf::Mesh& mesh_named(const tinygltf::Model& model, const std::string& name) {
  for (const auto& m : model.meshes) {
    if (m.name == name) return m;
  }
  throw std::runtime_error(fmt::format("no mesh '{}'", name));
}

TEST(MeshExport, GlbOfTheBandReadsBackWithTinygltf) {
  const CylinderBand band = cylinder_band();
  const TriangleMesh& mesh = band.mesh;
  const Image texture(64, 32, Rgb8{200, 150, 100});
  const fs::path path = scanmesh::testing::temp_dir("export-glb") / "band.glb";
  write_glb(path, mesh, {"lower", "upper band"}, &texture, {"brow", "lid", "lip", "jaw"});
  const tinygltf::Model model = load_glb(path);
  EXPECT_EQ(model.asset.version, "2.0");
  ASSERT_EQ(model.scenes.size(), 1U);
  EXPECT_EQ(model.scenes[0].nodes.size(), 2U);

  const tinygltf::Mesh& surface = mesh_named(model, "surface");
  ASSERT_EQ(surface.primitives.size(), 2U);
  std::vector<Position> xyz;  // every primitive's vertices, for the welded watertight check
  std::vector<std::array<int, 3>> faces;
  std::size_t indices = 0;
  for (std::size_t r = 0; r < 2; ++r) {
    const tinygltf::Primitive& prim = surface.primitives[r];
    EXPECT_EQ(prim.mode, TINYGLTF_MODE_TRIANGLES);
    ASSERT_TRUE(prim.extras.Has("region"));
    EXPECT_EQ(prim.extras.Get("region").Get<int>(), int(r));
    EXPECT_EQ(prim.extras.Get("name").Get<std::string>(), r == 0 ? "lower" : "upper_band");
    const auto pos = read_accessor<float, 3>(model, prim.attributes.at("POSITION"));
    const auto uv = read_accessor<float, 2>(model, prim.attributes.at("TEXCOORD_0"));
    const auto nrm = read_accessor<float, 3>(model, prim.attributes.at("NORMAL"));
    const auto idx = read_accessor<std::uint32_t, 1>(model, prim.indices);
    ASSERT_EQ(uv.size(), pos.size());
    ASSERT_EQ(nrm.size(), pos.size());
    // Region 0: the 32 nodes and the copy of node 0. Region 1 uses node 0 only through its copy, and node 16
    // both as it is and through its copy: 31 + 2.
    EXPECT_EQ(pos.size(), 33U);
    EXPECT_EQ(idx.size(), 3U * 16);
    indices += idx.size();
    for (std::size_t i = 0; i < pos.size(); ++i) {
      // Metres, y up: the band's radius 0.1 m lies in the x-z plane, its height (mm 20..) along y.
      EXPECT_NEAR(std::hypot(pos[i][0], pos[i][2]), 1e-3 * CylinderBand::kRadius, 1e-6);
      EXPECT_GT(pos[i][1], 0.015F);
      // Unit length, outward, nearly horizontal (the band's triangles lean a little).
      EXPECT_NEAR(std::hypot(nrm[i][0], nrm[i][1], nrm[i][2]), 1.0, 1e-5);
      EXPECT_GT(std::hypot(nrm[i][0], nrm[i][2]), 0.99);
      EXPECT_GT(nrm[i][0] * pos[i][0] + nrm[i][2] * pos[i][2], 0.0F);
      EXPECT_GE(uv[i][0], 0.0F);
      EXPECT_LE(uv[i][0], 2.0F);
      EXPECT_GE(uv[i][1], 0.0F);
      EXPECT_LE(uv[i][1], 1.0F);
    }
    for (std::size_t t = 0; t < idx.size(); t += 3) {
      std::array<int, 3> f{};
      float lo = 2, hi = -1;
      for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_LT(idx[t + k][0], pos.size());
        f[k] = int(xyz.size() + idx[t + k][0]);
        lo = std::min(lo, uv[idx[t + k][0]][0]);
        hi = std::max(hi, uv[idx[t + k][0]][0]);
      }
      EXPECT_LT(hi - lo, 0.1F) << "triangle smears across the seam";
      faces.push_back(f);
    }
    xyz.insert(xyz.end(), pos.begin(), pos.end());
  }
  EXPECT_EQ(indices, 3 * mesh.triangle_count());
  expect_band_watertight(xyz, faces);

  ASSERT_EQ(model.images.size(), 1U);
  EXPECT_EQ(model.images[0].width, 64);
  EXPECT_EQ(model.images[0].height, 32);
  ASSERT_GE(model.images[0].image.size(), 3U);
  EXPECT_EQ(model.images[0].image[0], 200);
  ASSERT_EQ(model.materials.size(), 1U);
  EXPECT_EQ(model.materials[0].pbrMetallicRoughness.baseColorTexture.index, 0);
  EXPECT_EQ(model.textures.at(0).source, 0);

  const tinygltf::Mesh& lines = mesh_named(model, "animation-lines");
  ASSERT_EQ(lines.primitives.size(), 1U);  // segment 0 carries line 3; segment 1 carries none
  const tinygltf::Primitive& line = lines.primitives[0];
  EXPECT_EQ(line.mode, TINYGLTF_MODE_LINE);
  EXPECT_EQ(line.extras.Get("line").Get<int>(), 3);
  EXPECT_EQ(line.extras.Get("line_id").Get<std::string>(), "jaw");
  EXPECT_EQ(line.extras.Get("segment").Get<int>(), 0);
  const auto line_positions = read_accessor<float, 3>(model, line.attributes.at("POSITION"));
  const auto line_indices = read_accessor<std::uint32_t, 1>(model, line.indices);
  EXPECT_EQ(line_positions.size(), 9U);
  EXPECT_EQ(line_indices.size(), 16U);
}

TEST(MeshExport, GlbWithoutTextureOrLinesHasOnlyTheSurface) {
  const TriangleMesh mesh = testing::unit_square();
  const fs::path path = scanmesh::testing::temp_dir("export-glb-plain") / "square.glb";
  write_glb(path, mesh, {"a"}, nullptr, {});
  const tinygltf::Model model = load_glb(path);
  EXPECT_TRUE(model.images.empty());
  ASSERT_EQ(model.meshes.size(), 1U);
  ASSERT_EQ(model.meshes[0].primitives.size(), 2U);
  EXPECT_EQ(model.meshes[0].primitives[0].extras.Get("name").Get<std::string>(), "a");
  EXPECT_EQ(model.meshes[0].primitives[1].extras.Get("name").Get<std::string>(), "region-1");
  const auto uv = read_accessor<float, 2>(model, model.meshes[0].primitives[0].attributes.at("TEXCOORD_0"));
  ASSERT_EQ(uv.size(), 3U);
  // v flipped: node 0 at grid v = 1 of 0..7 has t = 1 - 1/7.
  EXPECT_FLOAT_EQ(uv[0][0], 1.0F / 8);
  EXPECT_FLOAT_EQ(uv[0][1], float(1.0 - 1.0 / 7));
}

}  // namespace
}  // namespace scanmesh::meshing

#include "scanmesh/export/mesh_io.hpp"

#include <fmt/format.h>

#include <tiny_gltf.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <map>
#include <numeric>
#include <sstream>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/seam.hpp"

namespace scanmesh::formats {

using meshing::seam_copies;
using meshing::seam_corner_vertices;
using meshing::SeamCopies;
namespace {

std::string group_name(int region, const std::vector<std::string>& names) {
  if (region < 0) return "no-region";
  std::string name = std::size_t(region) < names.size() ? names[std::size_t(region)] : std::string();
  if (name.empty()) return fmt::format("region-{}", region);
  for (char& ch : name) {
    if (std::isspace(static_cast<unsigned char>(ch))) ch = '_';
  }
  return name;
}

// Little-endian binary output, independent of the host's byte order.
struct LittleEndianWriter {
  std::vector<std::uint8_t> bytes;
  void u8(std::uint8_t x) { bytes.push_back(x); }
  void u32(std::uint32_t x) {
    for (int k = 0; k < 4; ++k) bytes.push_back(std::uint8_t(x >> (8 * k)));
  }
  void i32(int x) { u32(std::bit_cast<std::uint32_t>(x)); }
  void f32(double x) { u32(std::bit_cast<std::uint32_t>(float(x))); }
  void text(std::string_view t) { bytes.insert(bytes.end(), t.begin(), t.end()); }
};

// Segment chains that carry an animation line: (segment, line).
std::vector<std::pair<std::size_t, int>> line_chains(const TriangleMesh& mesh) {
  std::vector<std::pair<std::size_t, int>> out;
  for (std::size_t s = 0; s < mesh.segment_nodes.size(); ++s) {
    if (s < mesh.segment_line.size() && mesh.segment_line[s] >= 0 && mesh.segment_nodes[s].size() >= 2) {
      out.emplace_back(s, mesh.segment_line[s]);
    }
  }
  return out;
}

std::vector<int> regions_with_triangles(const TriangleMesh& mesh) {
  std::vector<int> ids = mesh.triangle_region;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

}  // namespace

std::string mtl_text(const std::string& texture_file) {
  if (texture_file.find_first_of("\n\r") != std::string::npos) {
    throw ArgumentError("write_obj: the texture file name holds a line break");
  }
  return fmt::format(
      "# scanmesh material: the scan's texture\nnewmtl {}\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nd 1\nillum "
      "1\nmap_Kd "
      "{}\n",
      kObjMaterial, texture_file);
}

std::string obj_text(const TriangleMesh& mesh, const std::vector<std::string>& region_names,
                     const std::string& material_file) {
  mesh.validate("write_obj");
  if (material_file.find_first_of("\n\r") != std::string::npos) {
    throw ArgumentError("write_obj: the material file name holds a line break");
  }
  const std::size_t n = mesh.node_count();
  const double turn = mesh.n_angle, top = mesh.n_height - 1;

  // Corners below the seam of a triangle across it get one extra vt per node, one turn up.
  const SeamCopies seam = seam_copies(mesh);
  const std::vector<int>& shifted_order = seam.copied;

  std::vector<int> order(mesh.triangles.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return mesh.triangle_region[std::size_t(a)] < mesh.triangle_region[std::size_t(b)];
  });
  const std::size_t chain_count = line_chains(mesh).size();

  fmt::memory_buffer out;
  auto put = std::back_inserter(out);
  fmt::format_to(put, "# scanmesh mesh: {} nodes, {} triangles, {} animation line chains\n", n,
                 mesh.triangle_count(), chain_count);
  fmt::format_to(put, "# v: turntable frame, mm. vt: grid index space (u / {}, v / {}), u periodic;\n",
                 mesh.n_angle, mesh.n_height - 1);
  if (!shifted_order.empty()) {
    fmt::format_to(put, "# vt {}..{} repeat seam nodes one turn up for the triangles across the seam.\n",
                   n + 1, n + shifted_order.size());
  }
  if (!material_file.empty()) fmt::format_to(put, "mtllib {}\n", material_file);
  for (const Vec3& p : mesh.xyz) fmt::format_to(put, "v {} {} {}\n", p.x(), p.y(), p.z());
  for (const Vec2& p : mesh.uv) fmt::format_to(put, "vt {} {}\n", p.x() / turn, p.y() / top);
  for (const int node : shifted_order) {
    const Vec2& p = mesh.uv[std::size_t(node)];
    fmt::format_to(put, "vt {} {}\n", (p.x() + turn) / turn, p.y() / top);
  }

  for (std::size_t s = 0; s < mesh.segment_nodes.size(); ++s) {
    const auto& chain = mesh.segment_nodes[s];
    if (s >= mesh.segment_line.size() || mesh.segment_line[s] < 0 || chain.size() < 2) continue;
    fmt::format_to(put, "# animation line {} (segment {})\nl", mesh.segment_line[s], s);
    for (const int node : chain) fmt::format_to(put, " {}", node + 1);
    fmt::format_to(put, "\n");
  }

  bool first = true;
  int group = 0;
  for (const int t : order) {
    const int region = mesh.triangle_region[std::size_t(t)];
    if (first && !material_file.empty()) fmt::format_to(put, "usemtl {}\n", kObjMaterial);
    if (first || region != group) {
      fmt::format_to(put, "g {}\n", group_name(region, region_names));
      group = region;
      first = false;
    }
    const auto& tri = mesh.triangles[std::size_t(t)];
    const auto vt = seam_corner_vertices(mesh, seam, tri);
    fmt::format_to(put, "f");
    for (std::size_t k = 0; k < 3; ++k) fmt::format_to(put, " {}/{}", tri[k] + 1, vt[k] + 1);
    fmt::format_to(put, "\n");
  }
  return {out.data(), out.size()};
}

void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names, const std::string& texture_file) {
  std::filesystem::path mtl = path;
  mtl.replace_extension(".mtl");
  const std::string text = obj_text(mesh, region_names, texture_file.empty() ? "" : mtl.filename().string());
  // The material first, so an OBJ that names it never exists without it.
  if (!texture_file.empty()) atomic_write_file(mtl, mtl_text(texture_file));
  atomic_write_file(path, text);
}

std::vector<std::uint8_t> ply_bytes(const TriangleMesh& mesh, const std::vector<std::string>& region_names) {
  mesh.validate("write_ply");
  const std::size_t n = mesh.node_count();
  const double turn = mesh.n_angle, top = mesh.n_height - 1;
  const SeamCopies seam = seam_copies(mesh);
  const auto chains = line_chains(mesh);
  std::size_t edge_count = 0;
  for (const auto& [s, line] : chains) edge_count += mesh.segment_nodes[s].size() - 1;

  LittleEndianWriter out;
  out.text("ply\nformat binary_little_endian 1.0\n");
  out.text(fmt::format("comment scanmesh mesh: {} nodes, {} triangles, {} animation line chains\n", n,
                       mesh.triangle_count(), chains.size()));
  out.text(
      fmt::format("comment x y z: turntable frame, mm. u v: grid index space (u / {}, v / {}), u periodic\n",
                  mesh.n_angle, mesh.n_height - 1));
  if (!seam.copied.empty()) {
    out.text(fmt::format(
        "comment vertices {}..{} repeat seam nodes one turn up for the triangles across the seam\n", n,
        n + seam.copied.size() - 1));
  }
  for (const int region : regions_with_triangles(mesh)) {
    out.text(fmt::format("comment region {} {}\n", region, group_name(region, region_names)));
  }
  out.text(fmt::format("element vertex {}\n", n + seam.copied.size()));
  out.text("property float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\n");
  out.text(fmt::format("element face {}\n", mesh.triangle_count()));
  out.text("property list uchar int vertex_indices\nproperty int region\n");
  out.text(fmt::format("element edge {}\n", edge_count));
  out.text("property int vertex1\nproperty int vertex2\nproperty int line\nend_header\n");

  auto vertex = [&](int node, double shift) {
    const Vec3& p = mesh.xyz[std::size_t(node)];
    const Vec2& q = mesh.uv[std::size_t(node)];
    out.f32(p.x());
    out.f32(p.y());
    out.f32(p.z());
    out.f32((q.x() + shift) / turn);
    out.f32(q.y() / top);
  };
  for (std::size_t v = 0; v < n; ++v) vertex(int(v), 0.0);
  for (const int node : seam.copied) vertex(node, turn);
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    out.u8(3);
    for (const int v : seam_corner_vertices(mesh, seam, mesh.triangles[t])) out.i32(v);
    out.i32(mesh.triangle_region[t]);
  }
  for (const auto& [s, line] : chains) {
    const auto& chain = mesh.segment_nodes[s];
    for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
      out.i32(chain[k]);
      out.i32(chain[k + 1]);
      out.i32(line);
    }
  }
  return std::move(out.bytes);
}

void write_ply(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names) {
  atomic_write_file(path, ply_bytes(mesh, region_names));
}

namespace {

// glTF's frame is y up, metres; the turntable frame is z up, mm. A rotation, so windings stay.
std::array<float, 3> gltf_position(const Vec3& p) {
  return {float(1e-3 * p.x()), float(1e-3 * p.z()), float(-1e-3 * p.y())};
}
std::array<float, 3> gltf_direction(const Vec3& d) { return {float(d.x()), float(d.z()), float(-d.y())}; }

// Builds the one buffer and its views and accessors.
struct GltfBuilder {
  tinygltf::Model model;

  int view(const void* data, std::size_t bytes, int target) {
    auto& buf = model.buffers[0].data;
    while (buf.size() % 4 != 0) buf.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buf.size();
    v.byteLength = bytes;
    v.target = target;
    const auto* p = static_cast<const std::uint8_t*>(data);
    buf.insert(buf.end(), p, p + bytes);
    model.bufferViews.push_back(v);
    return int(model.bufferViews.size() - 1);
  }
  int floats(const std::vector<float>& data, int components, bool bounds) {
    tinygltf::Accessor a;
    a.bufferView = view(data.data(), data.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = data.size() / std::size_t(components);
    a.type = components == 3 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC2;
    if (bounds) {
      a.minValues.assign(std::size_t(components), std::numeric_limits<double>::max());
      a.maxValues.assign(std::size_t(components), std::numeric_limits<double>::lowest());
      for (std::size_t i = 0; i < data.size(); ++i) {
        const std::size_t c = i % std::size_t(components);
        a.minValues[c] = std::min(a.minValues[c], double(data[i]));
        a.maxValues[c] = std::max(a.maxValues[c], double(data[i]));
      }
    }
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }
  int indices(const std::vector<std::uint32_t>& data) {
    tinygltf::Accessor a;
    a.bufferView =
        view(data.data(), data.size() * sizeof(std::uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.count = data.size();
    a.type = TINYGLTF_TYPE_SCALAR;
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }
};

// Area-weighted node normals over the whole mesh (continuous across region borders), turntable frame.
std::vector<Vec3> node_normals(const TriangleMesh& mesh) {
  std::vector<Vec3> normal(mesh.node_count(), Vec3::Zero());
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = mesh.xyz[std::size_t(tri[0])];
    const Vec3 face = (mesh.xyz[std::size_t(tri[1])] - a).cross(mesh.xyz[std::size_t(tri[2])] - a);
    for (const int node : tri) normal[std::size_t(node)] += face;
  }
  for (Vec3& v : normal) {
    const double len = v.norm();
    v = len > 0 ? Vec3(v / len) : Vec3(0, 0, 1);
  }
  return normal;
}

}  // namespace

std::string glb_bytes(const TriangleMesh& mesh, const std::vector<std::string>& region_names,
                      std::span<const std::uint8_t> texture_png, const std::vector<std::string>& line_ids) {
  mesh.validate("write_glb");
  const double turn = mesh.n_angle, top = mesh.n_height - 1;
  const SeamCopies seam = seam_copies(mesh);
  const std::vector<Vec3> normals = node_normals(mesh);
  GltfBuilder b;
  tinygltf::Model& model = b.model;
  model.asset.version = "2.0";
  model.asset.generator = "scanmesh";
  model.buffers.emplace_back();

  tinygltf::Material material;
  material.name = "scan";
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 1.0;
  material.doubleSided = false;
  if (!texture_png.empty()) {
    tinygltf::Image image;  // no name and no uri: tinygltf then writes it as a buffer view, untouched
    image.mimeType = "image/png";
    image.bufferView = b.view(texture_png.data(), texture_png.size(), 0);
    model.bufferViews.back().target = 0;
    model.images.push_back(image);
    tinygltf::Sampler sampler;
    sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
    sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
    sampler.wrapS = TINYGLTF_TEXTURE_WRAP_REPEAT;  // seam copies have s in [1, 2)
    sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
    model.samplers.push_back(sampler);
    tinygltf::Texture tex;
    tex.source = 0;
    tex.sampler = 0;
    model.textures.push_back(tex);
    material.pbrMetallicRoughness.baseColorTexture.index = 0;
  }
  model.materials.push_back(material);

  tinygltf::Value::Array region_list;
  tinygltf::Mesh surface;
  surface.name = "surface";
  const std::size_t n = mesh.node_count();
  for (const int region : regions_with_triangles(mesh)) {
    // The region's own vertices: each (node or seam copy) it uses, once, in first-use order.
    std::vector<int> local(n + seam.copied.size(), -1);
    std::vector<float> pos, nrm, tex;
    std::vector<std::uint32_t> idx;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
      if (mesh.triangle_region[t] != region) continue;
      for (const int v : seam_corner_vertices(mesh, seam, mesh.triangles[t])) {
        if (local[std::size_t(v)] < 0) {
          local[std::size_t(v)] = int(pos.size() / 3);
          const bool copy = std::size_t(v) >= n;
          const auto node = std::size_t(copy ? seam.copied[std::size_t(v) - n] : v);
          for (const float c : gltf_position(mesh.xyz[node])) pos.push_back(c);
          for (const float c : gltf_direction(normals[node])) nrm.push_back(c);
          tex.push_back(float((mesh.uv[node].x() + (copy ? turn : 0.0)) / turn));
          tex.push_back(float(1.0 - mesh.uv[node].y() / top));
        }
        idx.push_back(std::uint32_t(local[std::size_t(v)]));
      }
    }
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = 0;
    prim.attributes["POSITION"] = b.floats(pos, 3, true);
    prim.attributes["NORMAL"] = b.floats(nrm, 3, false);
    prim.attributes["TEXCOORD_0"] = b.floats(tex, 2, false);
    prim.indices = b.indices(idx);
    const std::string name = group_name(region, region_names);
    prim.extras = tinygltf::Value(
        tinygltf::Value::Object{{"region", tinygltf::Value(region)}, {"name", tinygltf::Value(name)}});
    region_list.push_back(prim.extras);
    surface.primitives.push_back(prim);
  }

  tinygltf::Mesh lines;
  lines.name = "animation-lines";
  for (const auto& [s, line] : line_chains(mesh)) {
    const auto& chain = mesh.segment_nodes[s];
    std::vector<float> pos;
    std::vector<std::uint32_t> idx;
    for (std::size_t k = 0; k < chain.size(); ++k) {
      for (const float c : gltf_position(mesh.xyz[std::size_t(chain[k])])) pos.push_back(c);
      if (k > 0) {
        idx.push_back(std::uint32_t(k - 1));
        idx.push_back(std::uint32_t(k));
      }
    }
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_LINE;
    prim.attributes["POSITION"] = b.floats(pos, 3, true);
    prim.indices = b.indices(idx);
    const std::string id = std::size_t(line) < line_ids.size() ? line_ids[std::size_t(line)] : std::string();
    prim.extras = tinygltf::Value(tinygltf::Value::Object{{"line", tinygltf::Value(line)},
                                                          {"line_id", tinygltf::Value(id)},
                                                          {"segment", tinygltf::Value(int(s))}});
    lines.primitives.push_back(prim);
  }

  tinygltf::Scene scene;
  for (tinygltf::Mesh* m : {&surface, &lines}) {
    if (m->primitives.empty()) continue;
    model.meshes.push_back(*m);
    tinygltf::Node node;
    node.name = m->name;
    node.mesh = int(model.meshes.size() - 1);
    model.nodes.push_back(node);
    scene.nodes.push_back(int(model.nodes.size() - 1));
  }
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  model.asset.extras = tinygltf::Value(tinygltf::Value::Object{
      {"scanmesh_regions", tinygltf::Value(region_list)},
      {"units",
       tinygltf::Value(std::string("metres, y up: (x, z, -y) of the turntable frame in mm / 1000"))}});
  auto& buf = model.buffers[0].data;
  while (buf.size() % 4 != 0) buf.push_back(0);

  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, stream, false, true)) {
    throw Error("write_glb: tinygltf could not serialise the model");
  }
  return std::move(stream).str();
}

void write_glb(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names, const Image* texture,
               const std::vector<std::string>& line_ids) {
  if (texture != nullptr && (texture->width <= 0 || texture->height <= 0)) {
    throw ArgumentError(fmt::format("write_glb: the texture is {} x {}", texture->width, texture->height));
  }
  const std::vector<std::uint8_t> png =
      texture != nullptr ? encode_png_bytes(*texture) : std::vector<std::uint8_t>{};
  atomic_write_file(path, glb_bytes(mesh, region_names, png, line_ids));
}

}  // namespace scanmesh::formats

#include "scanmesh/meshing/mesh_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <numeric>

#include "scanmesh/grid/atomic_file.hpp"
#include "scanmesh/grid/error.hpp"
#include "seam.hpp"

namespace scanmesh::meshing {
namespace {

void check_mesh(const TriangleMesh& mesh) {
  const std::size_t n = mesh.uv.size();
  if (mesh.n_angle < 1 || mesh.n_height < 2) {
    throw ArgumentError(
        fmt::format("write_obj: the mesh's index space {} x {} is empty", mesh.n_angle, mesh.n_height));
  }
  if (mesh.xyz.size() != n) {
    throw ArgumentError(
        fmt::format("write_obj: the mesh has {} node parameters but {} node positions", n, mesh.xyz.size()));
  }
  if (mesh.triangle_region.size() != mesh.triangles.size()) {
    throw ArgumentError(fmt::format("write_obj: the mesh has {} triangles but {} triangle regions",
                                    mesh.triangles.size(), mesh.triangle_region.size()));
  }
  auto check_node = [&](int node, const char* what, std::size_t index) {
    if (node < 0 || std::size_t(node) >= n) {
      throw ArgumentError(
          fmt::format("write_obj: {} {} uses node {}, the mesh has {} nodes", what, index, node, n));
    }
  };
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (const int node : mesh.triangles[t]) check_node(node, "triangle", t);
  }
  for (std::size_t s = 0; s < mesh.segment_nodes.size(); ++s) {
    for (const int node : mesh.segment_nodes[s]) check_node(node, "segment", s);
  }
}

std::string group_name(int region, const std::vector<std::string>& names) {
  if (region < 0) return "no-region";
  std::string name = std::size_t(region) < names.size() ? names[std::size_t(region)] : std::string();
  if (name.empty()) return fmt::format("region-{}", region);
  for (char& ch : name) {
    if (std::isspace(static_cast<unsigned char>(ch))) ch = '_';
  }
  return name;
}

}  // namespace

void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh,
               const std::vector<std::string>& region_names) {
  check_mesh(mesh);
  const std::size_t n = mesh.node_count();
  const double turn = mesh.n_angle, top = mesh.n_height - 1;

  // Corners below the seam of a triangle across it get one extra vt per node, one turn up.
  std::vector<int> shifted_vt(n, -1);  // 0-based vt index of node's shifted copy
  std::vector<int> shifted_order;      // nodes in the order their shifted vt is written
  for (const auto& tri : mesh.triangles) {
    const auto corners = unwrapped_corners(mesh, tri);
    for (std::size_t k = 0; k < 3; ++k) {
      const int node = tri[k];
      if (corners[k].x() > mesh.uv[std::size_t(node)].x() && shifted_vt[std::size_t(node)] < 0) {
        shifted_vt[std::size_t(node)] = int(n + shifted_order.size());
        shifted_order.push_back(node);
      }
    }
  }

  std::vector<int> order(mesh.triangles.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return mesh.triangle_region[std::size_t(a)] < mesh.triangle_region[std::size_t(b)];
  });
  std::size_t line_chains = 0;
  for (std::size_t s = 0; s < mesh.segment_nodes.size(); ++s) {
    if (s < mesh.segment_line.size() && mesh.segment_line[s] >= 0 && mesh.segment_nodes[s].size() >= 2) {
      ++line_chains;
    }
  }

  fmt::memory_buffer out;
  auto put = std::back_inserter(out);
  fmt::format_to(put, "# scanmesh mesh: {} nodes, {} triangles, {} animation line chains\n", n,
                 mesh.triangle_count(), line_chains);
  fmt::format_to(put, "# v: turntable frame, mm. vt: grid index space (u / {}, v / {}), u periodic;\n",
                 mesh.n_angle, mesh.n_height - 1);
  if (!shifted_order.empty()) {
    fmt::format_to(put, "# vt {}..{} repeat seam nodes one turn up for the triangles across the seam.\n",
                   n + 1, n + shifted_order.size());
  }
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
    if (first || region != group) {
      fmt::format_to(put, "g {}\n", group_name(region, region_names));
      group = region;
      first = false;
    }
    const auto& tri = mesh.triangles[std::size_t(t)];
    const auto corners = unwrapped_corners(mesh, tri);
    fmt::format_to(put, "f");
    for (std::size_t k = 0; k < 3; ++k) {
      const int node = tri[k];
      const bool up = corners[k].x() > mesh.uv[std::size_t(node)].x();
      fmt::format_to(put, " {}/{}", node + 1, (up ? shifted_vt[std::size_t(node)] : node) + 1);
    }
    fmt::format_to(put, "\n");
  }
  atomic_write_file(path, std::string_view(out.data(), out.size()));
}

}  // namespace scanmesh::meshing

// `scanmesh export`: a saved mesh, rebuilt from its job, written for other tools (OBJ, PLY, glTF binary).
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/export/mesh_io.hpp"
#include "scanmesh/render/grid_pictures.hpp"

namespace scanmesh::ui {
namespace {

namespace fs = std::filesystem;

void export_mesh(const fs::path& dir, const std::string& format, const fs::path& file, std::ostream& out) {
  const formats::MeshJob job = read_mesh_job(dir);
  const LoadedMesh loaded = load_mesh(job, dir / "mesh.json", out);
  const meshing::TriangleMesh& mesh = loaded.mesher->mesh();
  std::vector<std::string> region_names;
  for (const auto& r : loaded.map->regions) region_names.push_back(r.name);
  const fs::path path = file.empty() ? dir / fmt::format("mesh.{}", format) : file;
  if (format == "obj") {
    // The texture beside the OBJ, named after it, so the export is complete wherever it is written.
    fs::path texture = path;
    texture.replace_extension();
    texture += "-texture.png";
    write_png(render::texture_image(*loaded.grid), texture);
    formats::write_obj(path, mesh, region_names, texture.filename().string());
  } else if (format == "ply") {
    formats::write_ply(path, mesh, region_names);
  } else {
    std::vector<std::string> line_ids;
    for (const auto& line : loaded.lines->lines) line_ids.push_back(line.id);
    const Image texture = render::texture_image(*loaded.grid);
    formats::write_glb(path, mesh, region_names, &texture, line_ids);
  }
  std::vector<int> regions = mesh.triangle_region;
  std::sort(regions.begin(), regions.end());
  regions.erase(std::unique(regions.begin(), regions.end()), regions.end());
  std::size_t chains = 0;
  for (std::size_t s = 0; s < mesh.segment_nodes.size() && s < mesh.segment_line.size(); ++s) {
    chains += mesh.segment_line[s] >= 0 && mesh.segment_nodes[s].size() >= 2;
  }
  out << fmt::format("{}\n{} nodes, {} triangles, {} regions, {} animation line chains\n", path.string(),
                     mesh.node_count(), mesh.triangle_count(), regions.size(), chains);
  for (const auto& rep : loaded.mesher->reports()) {
    if (!rep.failure.empty()) {
      out << fmt::format("note: {}; the export has a hole there\n", rep.failure);
    }
  }
}

}  // namespace

void add_export_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "export", "Write a saved mesh for other tools: OBJ, binary PLY with region ids, or glTF binary (.glb)");
  auto dir = std::make_shared<std::string>(), format = std::make_shared<std::string>();
  auto file = std::make_shared<std::string>();
  cmd->add_option("OUT_DIR", *dir, "A folder written by `scanmesh mesh`")->required();
  cmd->add_option("--format", *format, "obj, ply or glb (docs/formats.md)")
      ->required()
      ->check(CLI::IsMember({"obj", "ply", "glb"}));
  cmd->add_option("-o,--output", *file, "The file to write (default: OUT_DIR/mesh.<format>)");
  cmd->callback([&action, dir, format, file] {
    action = [dir, format, file](CommandContext& ctx) { export_mesh(*dir, *format, *file, ctx.out); };
  });
}

}  // namespace scanmesh::ui

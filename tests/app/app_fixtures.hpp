#pragma once
// Inputs for the app tests, written to a scratch folder: a cylinder with a square drawn on it (the square's
// inside, "patch", and the band around it), as the CLI tests use.
#include <filesystem>
#include <map>
#include <string>

#include "base/test_files.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/grid/surface.hpp"

namespace scanmesh::testing {

struct SquareOnCylinder {
  std::filesystem::path dir, scan, lines, out;
  explicit SquareOnCylinder(const std::string& name, double patch_edge_mm = 4.0)
      : dir(temp_dir(name)), scan(dir / "c.scan"), lines(dir / "l.json"), out(dir / "out") {
    GridMetadata meta;
    meta.height_step_mm = 2 * 3.141592653589793 * 100.0 / 64;
    save_scan(AnalyticSurface::cylinder(100.0, 64, 48, meta).sample(), scan);
    LineSet set;
    set.n_angle = 64;
    set.n_height = 48;
    set.lines.push_back({"square", "", true, {{20, 14}, {40, 14}, {40, 34}, {20, 34}}, {}});
    set.regions.push_back({Vec2(30, 24), "patch", patch_edge_mm, std::nullopt, std::nullopt, std::nullopt});
    set.regions.push_back({Vec2(5, 5), "band", 8.0, std::nullopt, std::nullopt, std::nullopt});
    save_line_set(set, lines);
  }
};

/// Every file of a folder with its bytes.
inline std::map<std::string, std::string> folder_contents(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.is_regular_file()) files[e.path().filename().string()] = read_text(e.path());
  }
  return files;
}

}  // namespace scanmesh::testing

// The head's mesh, as `scanmesh mesh` writes it, is the one the product wrote before its operations moved
// into app/: every file byte for byte (tests/app/golden/head-mesh-files.txt), every summary value
// (golden/head-summary.json; only the times may differ, and the summary may hold keys added since).
// A change to the mesher or the writers that is meant to change the mesh regenerates both files with
// SCANMESH_UPDATE_GOLDEN=1 (the test then writes them and checks against what it wrote); its commit says
// why the mesh changed.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/test_files.hpp"
#include "scanmesh/app/operations.hpp"
#include "scanmesh/base/section_file.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/sim/head_lines.hpp"

namespace scanmesh::app {
namespace {

namespace fs = std::filesystem;

const fs::path kGolden = fs::path(SCANMESH_SOURCE_DIR) / "tests/app/golden";

// Every value of `want` is in `have` and equal; numbers to 1e-12 relative (the summary is printed with
// %.17g, so equal doubles print equal; this only forgives nothing but the last bit).
void expect_contains(const nlohmann::json& want, const nlohmann::json& have, const std::string& where) {
  if (want.is_object()) {
    ASSERT_TRUE(have.is_object()) << where;
    for (auto it = want.begin(); it != want.end(); ++it) {
      ASSERT_TRUE(have.contains(it.key())) << where << "." << it.key();
      expect_contains(it.value(), have[it.key()], where + "." + it.key());
    }
  } else if (want.is_array()) {
    ASSERT_TRUE(have.is_array()) << where;
    ASSERT_EQ(want.size(), have.size()) << where;
    for (std::size_t i = 0; i < want.size(); ++i)
      expect_contains(want[i], have[i], where + "[" + std::to_string(i) + "]");
  } else if (want.is_number_float()) {
    const double a = want.get<double>(), b = have.get<double>();
    EXPECT_NEAR(a, b, 1e-12 * std::max(1.0, std::abs(a))) << where;
  } else {
    EXPECT_EQ(want, have) << where;
  }
}

std::string crc_hex(const std::string& bytes) {
  const std::vector<std::uint8_t> data(bytes.begin(), bytes.end());
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08x", crc32_of(data));
  return hex;
}

// Rewrites the golden files from the mesh folder just written, keeping the list's comment and its files.
void write_golden(const fs::path& mesh) {
  std::ifstream list(kGolden / "head-mesh-files.txt");
  std::ostringstream out;
  std::string line;
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') {
      out << line << "\n";
      continue;
    }
    std::istringstream in(line);
    std::string name;
    in >> name;
    const std::string got = testing::read_text(mesh / name);
    out << name << " " << got.size() << " " << crc_hex(got) << "\n";
  }
  list.close();
  std::ofstream(kGolden / "head-mesh-files.txt") << out.str();
  // The values the golden summary holds, taken from the new one (keys added since stay out of it, as do
  // the times).
  const nlohmann::json have = nlohmann::json::parse(testing::read_text(mesh / "mesh.json"))["summary"];
  const std::function<nlohmann::json(const nlohmann::json&, const nlohmann::json&)> project =
      [&](const nlohmann::json& shape, const nlohmann::json& value) -> nlohmann::json {
    if (shape.is_object() && value.is_object()) {
      nlohmann::json o = nlohmann::json::object();
      for (auto it = shape.begin(); it != shape.end(); ++it) {
        if (value.contains(it.key())) o[it.key()] = project(it.value(), value[it.key()]);
      }
      return o;
    }
    if (shape.is_array() && value.is_array() && !shape.empty()) {
      nlohmann::json a = nlohmann::json::array();
      // Element by element where the counts agree (holes hold fewer values than meshed regions).
      for (std::size_t i = 0; i < value.size(); ++i)
        a.push_back(project(shape.size() == value.size() ? shape[i] : shape[0], value[i]));
      return a;
    }
    return value;
  };
  const nlohmann::json shape = nlohmann::json::parse(testing::read_text(kGolden / "head-summary.json"));
  std::ofstream(kGolden / "head-summary.json") << project(shape, have).dump(1) << "\n";
}

TEST(HeadGolden, TheHeadsMeshIsTheOneMadeBeforeTheOperationsMoved) {
  const fs::path dir = testing::temp_dir("head-golden");
  const ScanGrid grid = sim::ideal_scan(sim::make_head_figure());
  save_scan(grid, dir / "head.scan");
  save_line_set(sim::head_default_lines({}, grid.metadata(), grid.n_angle(), grid.n_height()),
                dir / "head.lines.json");
  Progress quiet;
  const MeshResult r = mesh_scan({dir / "head.scan", dir / "head.lines.json", dir / "mesh"}, quiet);
  EXPECT_EQ(r.failed, 0U);
  if (const char* update = std::getenv("SCANMESH_UPDATE_GOLDEN"); update != nullptr && *update == '1')
    write_golden(dir / "mesh");

  std::ifstream list(kGolden / "head-mesh-files.txt");
  std::string line;
  std::size_t files = 0;
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    std::string name, crc;
    std::size_t bytes = 0;
    in >> name >> bytes >> crc;
    const std::string got = testing::read_text(dir / "mesh" / name);
    EXPECT_EQ(got.size(), bytes) << name;
    EXPECT_EQ(crc_hex(got), crc) << name << " differs from the mesh written before";
    ++files;
  }
  EXPECT_EQ(files, 11U);

  const nlohmann::json want = nlohmann::json::parse(testing::read_text(kGolden / "head-summary.json"));
  const nlohmann::json have =
      nlohmann::json::parse(testing::read_text(dir / "mesh" / "mesh.json"))["summary"];
  expect_contains(want, have, "summary");
}

}  // namespace
}  // namespace scanmesh::app

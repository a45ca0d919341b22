// The head's mesh, as `scanmesh mesh` writes it, is the one the product wrote before its operations moved
// into app/: every file byte for byte (tests/app/golden/head-mesh-files.txt), every summary value
// (golden/head-summary.json; only the times may differ, and the summary may hold keys added since).
#include <gtest/gtest.h>

#include <fstream>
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

TEST(HeadGolden, TheHeadsMeshIsTheOneMadeBeforeTheOperationsMoved) {
  const fs::path dir = testing::temp_dir("head-golden");
  const ScanGrid grid = sim::ideal_scan(sim::make_head_figure());
  save_scan(grid, dir / "head.scan");
  save_line_set(sim::head_default_lines({}, grid.metadata(), grid.n_angle(), grid.n_height()),
                dir / "head.lines.json");
  Progress quiet;
  const MeshResult r = mesh_scan({dir / "head.scan", dir / "head.lines.json", dir / "mesh"}, quiet);
  EXPECT_EQ(r.failed, 0U);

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
    const std::vector<std::uint8_t> data(got.begin(), got.end());
    EXPECT_EQ(got.size(), bytes) << name;
    char hex[9];
    std::snprintf(hex, sizeof hex, "%08x", crc32_of(data));
    EXPECT_EQ(std::string(hex), crc) << name << " differs from the mesh written before";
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

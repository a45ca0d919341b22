// The head's mesh, as `scanmesh mesh` writes it, is the one the product wrote before its operations moved
// into app/: every file byte for byte (tests/app/golden/head-mesh-files.txt), every summary value
// (golden/head-summary.json; only the times may differ, and the summary may hold keys added since).
// A change to the mesher or the writers that is meant to change the mesh regenerates both files with
// SCANMESH_UPDATE_GOLDEN=1 (the test then writes them and checks against what it wrote); its commit says
// why the mesh changed.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>

#include <Eigen/Geometry>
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

// The head's scan and default lines, as `scanmesh sim ideal-scan --lines` writes them, in `dir`.
void write_head_inputs(const fs::path& dir) {
  const ScanGrid grid = sim::ideal_scan(sim::make_head_figure());
  save_scan(grid, dir / "head.scan");
  save_line_set(sim::head_default_lines({}, grid.metadata(), grid.n_angle(), grid.n_height()),
                dir / "head.lines.json");
}

TEST(HeadGolden, TheHeadsMeshIsTheOneMadeBeforeTheOperationsMoved) {
  const fs::path dir = testing::temp_dir("head-golden");
  write_head_inputs(dir);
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

// The qualities of the head's mesh as `scanmesh mesh` writes it, measured from mesh.obj itself (3D gamma
// and angles per OBJ group, as ../shared/tools/meshq.py measures them), not from the mesher's own report.
// The regions the scan gives no occluded step (docs/meshing.md, "Refinement to the error bound") hold the
// per-region targets: gamma mean >= 0.93, share gamma > 0.9 >= 85 %, smallest angle >= 15 degrees. The
// whole mesh, whose nose, ears, cheeks, throat and neck hold the scan's steps, holds the floors it holds
// today; every region is within its error bound or its summary says why not.
struct GroupQuality {
  std::size_t triangles = 0, above = 0;
  double gamma_sum = 0, min_angle_deg = 180;
};

std::map<std::string, GroupQuality> obj_quality(const fs::path& obj) {
  std::vector<Vec3> v;
  std::map<std::string, GroupQuality> q;
  std::ifstream in(obj);
  std::string line, group;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Vec3 p;
      ls >> p.x() >> p.y() >> p.z();
      v.push_back(p);
    } else if (tag == "g") {
      ls >> group;
    } else if (tag == "f") {
      std::array<Vec3, 3> c;
      for (Vec3& p : c) {
        std::string ref;
        ls >> ref;
        p = v.at(std::size_t(std::stoi(ref.substr(0, ref.find('/'))) - 1));
      }
      const double a = (c[1] - c[2]).norm(), b = (c[2] - c[0]).norm(), e = (c[0] - c[1]).norm();
      const double area = 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
      const double gamma = 4 * std::sqrt(3.0) * area / (a * a + b * b + e * e);
      for (GroupQuality* g : {&q[group], &q["(whole)"]}) {
        ++g->triangles;
        g->gamma_sum += gamma;
        g->above += gamma > 0.9;
        for (const auto& [x, y, z] : {std::array{a, b, e}, std::array{b, e, a}, std::array{e, a, b}}) {
          const double cosine = std::clamp((y * y + z * z - x * x) / (2 * y * z), -1.0, 1.0);
          g->min_angle_deg = std::min(g->min_angle_deg, std::acos(cosine) * 180 / std::numbers::pi);
        }
      }
    }
  }
  return q;
}

TEST(HeadQuality, TheMeshAsWrittenHoldsItsTargetsWhereTheScanHasNoStep) {
  const fs::path dir = testing::temp_dir("head-quality");
  write_head_inputs(dir);
  Progress quiet;
  ASSERT_EQ(mesh_scan({dir / "head.scan", dir / "head.lines.json", dir / "mesh"}, quiet).failed, 0U);
  const auto q = obj_quality(dir / "mesh" / "mesh.obj");
  for (const char* name :
       {"back", "crown", "forehead", "chin", "jaw-left", "jaw-right", "lower-lip-left", "lower-lip-right"}) {
    ASSERT_TRUE(q.contains(name)) << name;
    const GroupQuality& g = q.at(name);
    EXPECT_GE(g.gamma_sum / double(g.triangles), 0.93) << name;
    EXPECT_GE(double(g.above) / double(g.triangles), 0.85) << name;
    EXPECT_GE(g.min_angle_deg, 15.0) << name;
  }
  const GroupQuality& whole = q.at("(whole)");
  EXPECT_GE(whole.gamma_sum / double(whole.triangles), 0.925);
  EXPECT_GE(double(whole.above) / double(whole.triangles), 0.8);
  // The neck's ledge at the base, which the arc chart holds (docs/meshing.md, "The arc chart"): 0.83 in
  // the scaled chart, 0.886 before the clean-up collapsed the front's short edges, 0.905 now.
  EXPECT_GE(q.at("neck").gamma_sum / double(q.at("neck").triangles), 0.90);

  const nlohmann::json summary =
      nlohmann::json::parse(testing::read_text(dir / "mesh" / "mesh.json"))["summary"];
  std::size_t holding = 0;
  for (const auto& region : summary["regions"]) {
    if (!region.contains("error_bound")) continue;
    const auto& bound = region["error_bound"];
    if (bound["holds"].get<bool>()) {
      ++holding;
      EXPECT_LE(region["approximation_error"]["hausdorff_mm"].get<double>(),
                bound["max_error_mm"].get<double>() * (1 + 1e-9))
          << region["name"];
    } else {
      EXPECT_NE(bound.value("note", std::string()).find("still above its bound"), std::string::npos)
          << region["name"];
    }
  }
  EXPECT_GE(holding, 9U);
}

}  // namespace
}  // namespace scanmesh::app

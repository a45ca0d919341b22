#include "scanmesh/ui/cli.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "acquisition/true_geometry.hpp"
#include "grid/test_grids.hpp"
#include "scanmesh/app/scan_operation.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/grid/echo_file.hpp"
#include "scanmesh/grid/line_set.hpp"
#include "scanmesh/grid/scan_file.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/render/mesh_render.hpp"
#include "scanmesh/sim/scanner_sim.hpp"
#include "ui/cli_run.hpp"

namespace scanmesh::ui {
namespace {

using testing::Result;
using testing::run;

// Exactly one line on stderr, naming what is wrong.
void expect_one_line_error(const Result& r, int code, const std::string& words) {
  EXPECT_EQ(r.code, code) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("scanmesh: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(words), std::string::npos) << r.err;
}

TEST(Cli, EveryVerbHasHelp) {
  for (const auto& verb : std::vector<std::vector<std::string>>{{"figure", "list"},
                                                                {"sim", "ideal-scan"},
                                                                {"scan-info"},
                                                                {"convert"},
                                                                {"preview"},
                                                                {"demo"},
                                                                {"regions"},
                                                                {"mesh"},
                                                                {"remesh"},
                                                                {"export"},
                                                                {"report"},
                                                                {"device", "status"},
                                                                {"sim", "serve"},
                                                                {"peaks"},
                                                                {"calibrate", "intrinsics"}}) {
    auto args = verb;
    args.push_back("--help");
    const Result r = run(args);
    EXPECT_EQ(r.code, kExitOk) << verb.back();
    EXPECT_NE(r.out.find(verb.back()), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << r.out;
  }
  const Result top = run({"--help"});
  for (const char* verb : {"figure", "sim", "scan-info", "convert", "preview", "demo", "regions", "mesh",
                           "remesh", "export", "report", "device", "peaks", "calibrate"}) {
    EXPECT_NE(top.out.find(verb), std::string::npos) << verb;
  }
}

TEST(Cli, UsageErrorsExitTwo) {
  expect_one_line_error(run({}), kExitUsage, "subcommand");
  expect_one_line_error(run({"mesh-it"}), kExitUsage, "mesh-it");
  expect_one_line_error(run({"scan-info"}), kExitUsage, "FILE");
  expect_one_line_error(run({"sim", "ideal-scan", "-o", "x.scan", "--n-angle", "2"}), kExitUsage,
                        "--n-angle");
  expect_one_line_error(run({"sim", "ideal-scan", "-o", "x.scan", "--figure", "teapot"}), kExitUsage,
                        "teapot");
}

TEST(Cli, ScanInfoTableAndJson) {
  const auto dir = testing::temp_dir("cli-info");
  save_scan(testing::varied_grid(), dir / "g.scan");
  const Result table = run({"scan-info", (dir / "g.scan").string()});
  ASSERT_EQ(table.code, kExitOk) << table.err;
  EXPECT_NE(table.out.find("64 angles x 48 heights"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("cal-2026-12-01"), std::string::npos);
  const Result json = run({"scan-info", (dir / "g.scan").string(), "--json"});
  ASSERT_EQ(json.code, kExitOk);
  const auto j = nlohmann::json::parse(json.out);
  EXPECT_EQ(j["n_angle"], 64);
  EXPECT_EQ(j["format"], "scan");
  EXPECT_NEAR(j["valid_share"].get<double>(), 1.0 - 9.0 * 6.0 / (64 * 48), 1e-12);
  EXPECT_GE(j["radius_min_mm"].get<double>(), 40.0);
  EXPECT_LE(j["radius_max_mm"].get<double>(), 140.0);
}

TEST(Cli, BadFilesExitThreeNamingTheFile) {
  const auto dir = testing::temp_dir("cli-bad");
  expect_one_line_error(run({"scan-info", (dir / "none.scan").string()}), kExitInput, "none.scan");
  std::ofstream(dir / "junk.scan") << "junk";
  expect_one_line_error(run({"scan-info", (dir / "junk.scan").string()}), kExitInput,
                        "is neither a .scan file nor a Cyberware Echo file");
  save_scan(testing::varied_grid(), dir / "g.scan");
  expect_one_line_error(run({"convert", (dir / "g.scan").string(), (dir / "g.obj").string()}), kExitInput,
                        "unknown extension \".obj\"");
}

TEST(Cli, ConvertBothWaysWarnsAboutLosses) {
  const auto dir = testing::temp_dir("cli-convert");
  const ScanGrid g = testing::varied_grid();
  save_scan(g, dir / "g.scan");
  const Result to_echo = run({"convert", (dir / "g.scan").string(), (dir / "g.echo").string()});
  ASSERT_EQ(to_echo.code, kExitOk) << to_echo.err;
  EXPECT_NE(to_echo.err.find("scanmesh: warning: not kept: texture"), std::string::npos) << to_echo.err;
  const Result back = run({"convert", (dir / "g.echo").string(), (dir / "back.scan").string()});
  ASSERT_EQ(back.code, kExitOk) << back.err;
  EXPECT_TRUE(back.err.empty());
  const ScanGrid b = load_scan(dir / "back.scan");
  EXPECT_EQ(b.n_angle(), g.n_angle());
  EXPECT_EQ(b.mask().size(), g.mask().size());
  EXPECT_TRUE(std::equal(b.mask().begin(), b.mask().end(), g.mask().begin()));
  // Never over its input, by its own name or through a link.
  const auto before = std::filesystem::file_size(dir / "g.scan");
  std::filesystem::create_symlink("g.scan", dir / "link.scan");
  for (const char* out : {"g.scan", "link.scan"}) {
    const Result over = run({"convert", (dir / "g.scan").string(), (dir / out).string()});
    EXPECT_EQ(over.code, kExitUsage) << over.err;
    EXPECT_NE(over.err.find("is the input: it would be overwritten; give another file"), std::string::npos)
        << over.err;
  }
  EXPECT_EQ(std::filesystem::file_size(dir / "g.scan"), before);
}

TEST(Cli, PreviewIsDepthBesideTexture) {
  const auto dir = testing::temp_dir("cli-preview");
  save_scan(testing::varied_grid(), dir / "g.scan");
  const Result r = run({"preview", (dir / "g.scan").string(), "-o", (dir / "p.png").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const Image img = read_png(dir / "p.png");
  EXPECT_EQ(img.width, 64 + 8 + 64);
  EXPECT_EQ(img.height, 48);
  // The texture half holds the grid's texture, top row = highest grid row.
  EXPECT_EQ(img.at(72 + 5, 0), (Rgb8{20, 47 * 5, 5 ^ 47}));
  const auto before = std::filesystem::file_size(dir / "g.scan");
  const Result over = run({"preview", (dir / "g.scan").string(), "-o", (dir / "g.scan").string()});
  EXPECT_EQ(over.code, kExitUsage) << over.err;
  EXPECT_NE(over.err.find("is the scan: it would be overwritten"), std::string::npos) << over.err;
  EXPECT_EQ(std::filesystem::file_size(dir / "g.scan"), before);
}

TEST(Cli, FigureListAndIdealScan) {
  const Result list = run({"figure", "list", "--json"});
  ASSERT_EQ(list.code, kExitOk);
  const auto j = nlohmann::json::parse(list.out);
  bool has_head = false;
  for (const auto& f : j) has_head = has_head || f["name"] == "head";
  EXPECT_TRUE(has_head);

  const auto dir = testing::temp_dir("cli-sim");
  const Result scan = run({"sim", "ideal-scan", "--figure", "calibration-cylinder", "--n-angle", "64",
                           "--n-height", "64", "--height-step", "4", "-o", (dir / "c.scan").string()});
  ASSERT_EQ(scan.code, kExitOk) << scan.err;
  const ScanGrid g = load_scan(dir / "c.scan");
  EXPECT_EQ(g.n_angle(), 64);
  EXPECT_NE(g.metadata().notes.find("calibration-cylinder"), std::string::npos);
  const auto [lo, hi] = g.radius_range();
  EXPECT_NEAR(lo, 60.0, 0.05);
  EXPECT_NEAR(hi, 60.0, 0.05);
}

TEST(Cli, IdealScanOfAnStlTurnsItUpAndFitsIt) {
  const auto dir = testing::temp_dir("cli-stl");
  // A box lying along its y axis, as many public scans have their up: 400 x 2000 x 400 model units.
  const std::array<std::array<int, 4>, 6> quads = {
      {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}}};
  auto corner = [](int i) {
    return fmt::format("{} {} {}", (i & 1) != 0 ? 200 : -200, (i & 2) != 0 ? 2000 : 0,
                       (i & 4) != 0 ? 200 : -200);
  };
  std::string stl = "solid box\n";
  for (const auto& q : quads) {
    for (const auto& t : {std::array<int, 3>{q[0], q[1], q[2]}, std::array<int, 3>{q[0], q[2], q[3]}}) {
      stl += "facet normal 0 0 0\nouter loop\n";
      for (int i : t) stl += "vertex " + corner(i) + "\n";
      stl += "endloop\nendfacet\n";
    }
  }
  stl += "endsolid box\n";
  std::ofstream(dir / "box.stl") << stl;
  const std::vector<std::string> base = {
      "sim",           "ideal-scan", "--figure-file", (dir / "box.stl").string(),
      "--n-angle",     "64",         "--n-height",    "64",
      "--height-step", "4"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return run(a);
  };
  // Fitted: its 2000 units of height fill 90 % of the rows' 252 mm, so the scale is 0.1134.
  const Result r = with({"--up", "y", "--fit", "-o", (dir / "box.scan").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("fitted: scale 0.1134, then offset (0.0, 0.0, 12.6) mm"), std::string::npos) << r.out;
  const ScanGrid g = load_scan(dir / "box.scan");
  const auto [lo, hi] = g.radius_range();
  const double half = 200 * 0.9 * 252 / 2000;  // half the box's width, mm
  EXPECT_NEAR(lo, half, 0.1);                  // the middle of a face
  EXPECT_LE(hi, half * std::sqrt(2.0) + 0.1);  // a corner
  // Rows 3 to 60 hold the box (z from 12.6 to 239.4 mm), the rest is void.
  for (int iv : {2, 61}) EXPECT_FALSE(g.valid(0, iv)) << iv;
  for (int iv : {4, 59}) EXPECT_TRUE(g.valid(0, iv)) << iv;
  // Not turned up, the same box lies on its side: 2000 units long, far beyond the sampler's reach.
  EXPECT_EQ(with({"-o", (dir / "flat.scan").string()}).code, kExitUsage);
  expect_one_line_error(with({"--fit", "--scale", "2", "-o", (dir / "x.scan").string()}), kExitUsage,
                        "--fit excludes --scale");
  expect_one_line_error(run({"sim", "ideal-scan", "--up", "y", "-o", (dir / "x.scan").string()}), kExitUsage,
                        "--up requires --figure-file");
  expect_one_line_error(with({"--up", "w", "-o", (dir / "x.scan").string()}), kExitUsage, "--up");
}

TEST(Cli, IdealScanOfTheHeadWritesItsLines) {
  const auto dir = testing::temp_dir("cli-head");
  const Result r =
      run({"sim", "ideal-scan", "-o", (dir / "h.scan").string(), "--lines", (dir / "h.json").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const LineSet lines = load_line_set(dir / "h.json");
  EXPECT_NE(lines.find("mouth"), nullptr);
  EXPECT_EQ(lines.n_angle, 512);
}

TEST(Cli, AFigureWithoutLinesGetsNoneAndMeshesAsOneRegionWithItsVoidsAsHoles) {
  const auto dir = testing::temp_dir("cli-no-lines");
  const Result r = run({"sim", "ideal-scan", "--figure", "calibration-sphere", "-o",
                        (dir / "s.scan").string(), "--lines", (dir / "s.json").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("s.json (no lines: the whole scan meshes as one region)"), std::string::npos) << r.out;
  const LineSet lines = load_line_set(dir / "s.json");
  EXPECT_TRUE(lines.lines.empty());
  EXPECT_EQ(lines.n_angle, 512);
  // The sphere's scan has a void above and below it: one meshed region between two voids.
  const Result m =
      run({"mesh", (dir / "s.scan").string(), (dir / "s.json").string(), "-o", (dir / "m").string()});
  ASSERT_EQ(m.code, kExitOk) << m.err;
  EXPECT_NE(m.out.find("error bounds: 1 of 1 regions hold their max_error_mm"), std::string::npos) << m.out;
  // The regions are counted by role, so the voids do not read as meshes.
  EXPECT_NE(m.out.find("[1/3] 3 regions (1 to mesh, 2 voids) from 0 lines"), std::string::npos) << m.out;
  // A scan too coarse to hold one cell of four valid samples has nothing to mesh, and says so.
  ASSERT_EQ(
      run({"sim", "ideal-scan", "--figure", "calibration-sphere", "--n-angle", "3", "--n-height", "3",
           "--height-step", "40", "-o", (dir / "c.scan").string(), "--lines", (dir / "c.json").string()})
          .code,
      kExitOk);
  expect_one_line_error(
      run({"mesh", (dir / "c.scan").string(), (dir / "c.json").string(), "-o", (dir / "c").string()}),
      kExitInput,
      "c.scan: nothing to mesh: every region is a void or a hole (33.3 % of the samples are valid");
  // A line set whose defaults make the whole scan a hole: the line set is named, not the scan.
  {
    LineSet holes;
    holes.n_angle = 64;
    holes.n_height = 48;
    holes.defaults.role = RegionRole::hole;
    save_line_set(holes, dir / "holes.json");
    save_scan(AnalyticSurface::cylinder(100.0, 64, 48, GridMetadata{}).sample(), dir / "cyl.scan");
    expect_one_line_error(
        run({"mesh", (dir / "cyl.scan").string(), (dir / "holes.json").string(), "-o", (dir / "h").string()}),
        kExitInput,
        "holes.json: nothing to mesh: the line set makes every region a hole (1 hole); give a region "
        "the role \"mesh\"");
  }
  // A negative seed is refused, not wrapped round to 2^64 - 1.
  expect_one_line_error(
      run({"mesh", (dir / "cyl.scan").string(), "-o", (dir / "n").string(), "--seed", "-1"}), kExitUsage,
      "--seed");
}

// Without LINES the scan meshes as one region, exactly as with a line set that has none; the folder
// records a job with no lines and reloads, reports and remeshes from it.
TEST(Cli, MeshWithoutLinesMeshesTheWholeScanAndTheFolderWorksAsAnyOther) {
  const auto dir = testing::temp_dir("cli-mesh-no-lines");
  ASSERT_EQ(
      run({"sim", "ideal-scan", "--figure", "calibration-sphere", "--n-angle", "128", "--n-height", "128",
           "--height-step", "2", "-o", (dir / "s.scan").string(), "--lines", (dir / "s.json").string()})
          .code,
      kExitOk);
  const Result with =
      run({"mesh", (dir / "s.scan").string(), (dir / "s.json").string(), "-o", (dir / "with").string()});
  ASSERT_EQ(with.code, kExitOk) << with.err;
  const Result without = run({"mesh", (dir / "s.scan").string(), "-o", (dir / "without").string()});
  ASSERT_EQ(without.code, kExitOk) << without.err;
  EXPECT_NE(without.out.find("from 0 lines"), std::string::npos) << without.out;
  // An empty LINES (an unset variable in a script) is refused, not read as "no lines".
  expect_one_line_error(run({"mesh", (dir / "s.scan").string(), "", "-o", (dir / "empty").string()}),
                        kExitUsage, "LINES is an empty path; leave it out to mesh the scan without lines");
  EXPECT_FALSE(std::filesystem::exists(dir / "empty"));
  expect_one_line_error(run({"regions", (dir / "s.scan").string(), ""}), kExitUsage,
                        "LINES is an empty path");
  const Result regions = run({"regions", (dir / "s.scan").string()});
  ASSERT_EQ(regions.code, kExitOk) << regions.err;
  EXPECT_NE(regions.out.find("3 regions"), std::string::npos) << regions.out;
  EXPECT_EQ(read_file_text(dir / "with" / "mesh.obj", 1u << 26),
            read_file_text(dir / "without" / "mesh.obj", 1u << 26));
  const auto doc = nlohmann::json::parse(read_file_text(dir / "without" / "mesh.json", 1u << 26));
  EXPECT_TRUE(doc["job"]["lines"].is_null()) << doc["job"].dump();
  EXPECT_FALSE(doc["summary"]["inputs"].contains("lines")) << doc["summary"]["inputs"].dump();
  const Result report = run({"report", (dir / "without").string()});
  ASSERT_EQ(report.code, kExitOk) << report.err;
  EXPECT_NE(report.out.find("s.scan with no lines (rotative mode, seed 0)"), std::string::npos) << report.out;
  const Result remesh = run({"remesh", (dir / "without").string(), "--region", "region-1", "--seed", "7"});
  ASSERT_EQ(remesh.code, kExitOk) << remesh.err;
  // A region the scan does not make is named against the scan, the regions' source.
  expect_one_line_error(run({"remesh", (dir / "without").string(), "--region", "nose"}), kExitUsage,
                        "no region 'nose' in " + (dir / "s.scan").string());
}

TEST(Cli, RegionsTableJsonAndPicture) {
  const auto dir = testing::temp_dir("cli-regions");
  GridMetadata meta;
  meta.height_step_mm = 1.0;
  const ScanGrid g = AnalyticSurface::cylinder(100.0, 64, 64, meta).sample();
  save_scan(g, dir / "c.scan");
  LineSet lines;
  lines.n_angle = lines.n_height = 64;
  lines.lines.push_back({"eye", "", true, {{20, 30}, {30, 30}, {30, 40}, {20, 40}}, {}});
  lines.lines.push_back({"band", "", false, {{0, 10}, {32, 10}, {64, 10}}, {}});
  lines.regions.push_back({Vec2(25, 35), "eye", std::nullopt, std::nullopt, RegionRole::hole, std::nullopt});
  save_line_set(lines, dir / "l.json");
  const Result table =
      run({"regions", (dir / "c.scan").string(), (dir / "l.json").string(), "-o", (dir / "r.png").string()});
  ASSERT_EQ(table.code, kExitOk) << table.err;
  EXPECT_NE(table.out.find("3 regions"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("eye"), std::string::npos);
  EXPECT_NE(table.out.find("hole"), std::string::npos);
  const Image picture = read_png(dir / "r.png");
  EXPECT_EQ(picture.width, 128);
  EXPECT_EQ(picture.height, 128);
  const Result json = run({"regions", (dir / "c.scan").string(), (dir / "l.json").string(), "--json"});
  ASSERT_EQ(json.code, kExitOk) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  ASSERT_EQ(j["regions"].size(), 3u);
  int holes = 0;
  double area = 0.0;
  for (const auto& r : j["regions"]) {
    holes += r["role"] == "hole";
    area += r["area_mm2"].get<double>();
  }
  EXPECT_EQ(holes, 1);
  EXPECT_NEAR(area, 64 * 64 * (100.0 * 2 * 3.141592653589793 / 64) * 1.0, 1e-6);
  EXPECT_TRUE(j["diagnostics"].empty());
}

TEST(Cli, MeshShowsTheWarningsTheRegionsCommandShows) {
  // Two lines of different regions closer than their edge lengths allow: `regions` warns of it, and so does
  // `mesh`, in its table and in its JSON.
  const auto dir = testing::temp_dir("cli-mesh-warnings");
  GridMetadata meta;
  meta.height_step_mm = 1.0;
  save_scan(AnalyticSurface::cylinder(100.0, 64, 64, meta).sample(), dir / "c.scan");
  LineSet lines;
  lines.n_angle = lines.n_height = 64;
  lines.defaults.target_edge_mm = 6.0;
  lines.lines.push_back({"low", "", false, {{0, 30}, {32, 30}, {64, 30}}, {}});
  lines.lines.push_back({"near", "", false, {{10, 31}, {20, 31}, {20, 40}, {10, 40}, {10, 31}}, {}});
  save_line_set(lines, dir / "l.json");
  const Result regions = run({"regions", (dir / "c.scan").string(), (dir / "l.json").string()});
  ASSERT_EQ(regions.code, kExitOk) << regions.err;
  const auto warning = regions.out.find("warning: ");
  ASSERT_NE(warning, std::string::npos) << regions.out;
  const std::string line = regions.out.substr(warning, regions.out.find('\n', warning) - warning);
  const Result mesh =
      run({"mesh", (dir / "c.scan").string(), (dir / "l.json").string(), "-o", (dir / "m").string()});
  ASSERT_EQ(mesh.code, kExitOk) << mesh.err;
  EXPECT_NE(mesh.out.find(line), std::string::npos) << line << "\n" << mesh.out;
  const Result json = run(
      {"mesh", (dir / "c.scan").string(), (dir / "l.json").string(), "-o", (dir / "j").string(), "--json"});
  ASSERT_EQ(json.code, kExitOk) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  ASSERT_FALSE(j["diagnostics"].empty());
  EXPECT_EQ(j["diagnostics"][0]["severity"], "warning");
  EXPECT_NE(line.find(j["diagnostics"][0]["message"].get<std::string>()), std::string::npos) << line;
}

TEST(Cli, RegionsRefusesBadLineSets) {
  const auto dir = testing::temp_dir("cli-regions-bad");
  save_scan(AnalyticSurface::cylinder(100.0, 64, 64, GridMetadata{}).sample(), dir / "c.scan");
  LineSet other;
  other.n_angle = 128;
  other.n_height = 64;
  save_line_set(other, dir / "other.json");
  expect_one_line_error(run({"regions", (dir / "c.scan").string(), (dir / "other.json").string()}),
                        kExitInput, "drawn on a 128 x 64 grid");
  std::ofstream(dir / "broken.json")
      << R"({"format":"scanmesh-lines","version":2,"grid":{"n_angle":64,"n_height":64},"lines":[{"id":"a","points":[[1,2]]}]})";
  expect_one_line_error(run({"regions", (dir / "c.scan").string(), (dir / "broken.json").string()}),
                        kExitInput, "lines[0].points: an open line needs at least 2 points, has 1");
}

TEST(Cli, DemoWritesEveryResult) {
  const auto dir = testing::temp_dir("cli-demo");
  // The demo as scripts/demo runs it calibrates first and scans 512 columns (minutes under the
  // sanitizers); here it scans 128 with the simulated appliance's true geometry as its calibration.
  const auto calibration = dir / "calibration.json";
  {
    const auto probe = app::ScannerSession::open_simulator(
        std::make_unique<sim::ScannerSim>(sim::appliance_options("head")), drivers::DeviceConfig{});
    const acquisition::CalibrationFile cal =
        acquisition::testing::true_calibration(app::head_identity_text(probe->head().identity()));
    acquisition::save_calibration(cal, calibration);
  }
  const Result r =
      run({"demo", "-o", dir.string(), "--columns", "128", "--calibration", calibration.string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  for (const char* f : {"head.scan", "head.echo", "head.lines.json", "head-preview.png", "head-lines.png",
                        "head-regions.png", "mesh/mesh.obj", "mesh/mesh.mtl", "mesh/mesh-texture.png",
                        "mesh/mesh.ply", "mesh/mesh.glb", "mesh/mesh.json", "mesh/mesh-quality.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
    EXPECT_NE(r.out.find(f), std::string::npos) << f;
  }
  const ScanGrid g = load_scan(dir / "head.scan");
  EXPECT_GT(g.valid_share(), 0.3);
  EXPECT_NE(r.out.find("whole mesh"), std::string::npos);
  const auto summary = nlohmann::json::parse(std::ifstream(dir / "mesh" / "mesh.json"));
  EXPECT_GT(summary["summary"]["total"]["triangles"].get<int>(), 5000);
}

// A cylinder with a square drawn on it: the square's inside and the band around it.
struct MeshFixture {
  std::filesystem::path dir;
  explicit MeshFixture(const std::string& name) : dir(testing::temp_dir(name)) {
    GridMetadata meta;
    meta.height_step_mm = 2 * 3.141592653589793 * 100.0 / 64;
    save_scan(AnalyticSurface::cylinder(100.0, 64, 48, meta).sample(), dir / "c.scan");
    LineSet lines;
    lines.n_angle = 64;
    lines.n_height = 48;
    lines.lines.push_back({"square", "", true, {{20, 14}, {40, 14}, {40, 34}, {20, 34}}, {}});
    lines.regions.push_back({Vec2(30, 24), "patch", 4.0, std::nullopt, std::nullopt, std::nullopt});
    lines.regions.push_back({Vec2(5, 5), "band", 8.0, std::nullopt, std::nullopt, std::nullopt});
    save_line_set(lines, dir / "l.json");
  }
  std::string scan() const { return (dir / "c.scan").string(); }
  std::string lines() const { return (dir / "l.json").string(); }
  std::string out() const { return (dir / "out").string(); }
};

std::map<std::string, int> groups_of(const std::filesystem::path& obj) {
  std::map<std::string, int> faces;
  std::ifstream in(obj);
  std::string line, group;
  while (std::getline(in, line)) {
    if (line.rfind("g ", 0) == 0) group = line.substr(2);
    if (line.rfind("f ", 0) == 0) ++faces[group];
  }
  return faces;
}

TEST(Cli, MeshWritesObjSummaryAndPicture) {
  const MeshFixture f("cli-mesh");
  const Result r = run({"mesh", f.scan(), f.lines(), "-o", f.out(), "--seed", "3"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  for (const char* name : {"mesh.obj", "mesh.mtl", "mesh-texture.png", "mesh.ply", "mesh.glb", "mesh.json",
                           "mesh-quality.png"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(f.out()) / name)) << name;
  }
  EXPECT_NE(r.out.find("patch"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("band"), std::string::npos) << r.out;
  const auto doc = nlohmann::json::parse(std::ifstream(std::filesystem::path(f.out()) / "mesh.json"));
  EXPECT_EQ(doc["job"]["seed"], 3);
  EXPECT_EQ(doc["job"]["mode"], "rotative");
  int triangles = 0;
  for (const auto& region : doc["summary"]["regions"]) {
    EXPECT_TRUE(region["meshed"].get<bool>()) << region["name"];
    triangles += region["quality"]["triangles"].get<int>();
    EXPECT_GT(region["quality"]["gamma_mean"].get<double>(), 0.9) << region["name"];
  }
  EXPECT_EQ(triangles, doc["summary"]["total"]["triangles"].get<int>());
  const auto groups = groups_of(std::filesystem::path(f.out()) / "mesh.obj");
  EXPECT_EQ(groups.size(), 2U);
  EXPECT_EQ(groups.at("patch") + groups.at("band"), triangles);
  // The same command again gives the same file, byte for byte.
  const std::string first = testing::read_text(std::filesystem::path(f.out()) / "mesh.obj");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out(), "--seed", "3"}).code, kExitOk);
  EXPECT_EQ(testing::read_text(std::filesystem::path(f.out()) / "mesh.obj"), first);
}

TEST(Cli, ReportPrintsTheQualityTableAndJson) {
  const MeshFixture f("cli-report");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  const std::filesystem::path out(f.out());
  for (const auto& view : render::standard_views()) {
    const auto png = out / fmt::format("mesh-view-{}.png", view.name);
    ASSERT_TRUE(std::filesystem::exists(png)) << png;
    const Image image = read_png(png);
    EXPECT_EQ(image.width, view.width) << png;
    EXPECT_EQ(image.height, view.height) << png;
  }
  const auto saved = nlohmann::json::parse(std::ifstream(out / "mesh.json"));
  for (const auto& region : saved["summary"]["regions"]) {
    EXPECT_TRUE(region.contains("approximation_error")) << region["name"];
    EXPECT_TRUE(region.contains("line_conformance_mm")) << region["name"];
  }

  const Result table = run({"report", f.out()});
  ASSERT_EQ(table.code, kExitOk) << table.err;
  EXPECT_NE(table.out.find("patch"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("band"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("hausdorff"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("whole mesh"), std::string::npos) << table.out;

  const Result json = run({"report", f.out(), "--json"});
  ASSERT_EQ(json.code, kExitOk) << json.err;
  const auto doc = nlohmann::json::parse(json.out);
  ASSERT_EQ(doc["regions"].size(), 2U);
  for (const auto& region : doc["regions"]) {
    const auto& e = region["approximation_error"];
    for (const char* key : {"mesh_to_surface_max_mm", "mesh_to_surface_rms_mm", "surface_to_mesh_max_mm",
                            "surface_to_mesh_rms_mm", "hausdorff_mm"}) {
      ASSERT_TRUE(e.contains(key)) << key;
      EXPECT_GE(e[key].get<double>(), 0.0) << key;
    }
    // Chords of a 100 mm cylinder no longer than twice the largest target (8 mm) stay within their
    // sagitta, 16^2 / (8 * 100) = 0.32 mm.
    EXPECT_GT(e["hausdorff_mm"].get<double>(), 0.0) << region["name"];
    EXPECT_LT(e["hausdorff_mm"].get<double>(), 0.32) << region["name"];
    EXPECT_GE(region["line_conformance_mm"].get<double>(), 0.0) << region["name"];
    // The table and the saved summary describe the same mesh.
    for (const auto& same : saved["summary"]["regions"]) {
      if (same["name"] == region["name"]) {
        EXPECT_EQ(region["quality"], same["quality"]);
        EXPECT_EQ(region["approximation_error"], same["approximation_error"]);
      }
    }
  }
  EXPECT_TRUE(doc["total"].contains("approximation_error"));
  EXPECT_TRUE(doc["total"].contains("line_conformance_mm"));
  // The square's corners are not mesh nodes, so its chain cuts them: by about h / (2 sqrt 2) = 1.4 mm for
  // the patch's h = 4 mm, and by less than half an edge in any case.
  EXPECT_GT(doc["total"]["line_conformance_mm"].get<double>(), 0.0);
  EXPECT_LT(doc["total"]["line_conformance_mm"].get<double>(), 2.0);
}

TEST(Cli, ReportRefusesAFolderWithoutAMesh) {
  const auto dir = testing::temp_dir("cli-report-empty");
  expect_one_line_error(run({"report", dir.string()}), kExitInput, "mesh.json");
}

TEST(Cli, RemeshAfterTheLinesChangedSaysEveryRegionWasMeshedAgain) {
  const MeshFixture f("cli-remesh-changed");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  LineSet lines = load_line_set(f.lines());
  lines.lines[0].points[1] = Vec2(42, 14);
  save_line_set(lines, f.lines());
  const Result r = run({"remesh", f.out(), "--region", "patch", "--seed", "4"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("edge 4.00 mm); every other region was meshed again too\n"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("note: meshed the job again: " + f.lines() + " changed since the mesh was saved"),
            std::string::npos)
      << r.out;
}

TEST(Cli, RemeshChangesOnlyTheNamedRegion) {
  const MeshFixture f("cli-remesh");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  const auto before = groups_of(std::filesystem::path(f.out()) / "mesh.obj");
  auto region_lines = [&](const std::string& group) {
    // The group's faces as coordinate triples: what must stay identical.
    std::vector<std::string> v, faces;
    std::ifstream in(std::filesystem::path(f.out()) / "mesh.obj");
    std::string line, g;
    while (std::getline(in, line)) {
      if (line.rfind("v ", 0) == 0) v.push_back(line);
      if (line.rfind("g ", 0) == 0) g = line.substr(2);
      if (line.rfind("f ", 0) == 0 && g == group) {
        std::istringstream ss(line.substr(2));
        std::string corner, face;
        while (ss >> corner) face += v[std::size_t(std::stoi(corner.substr(0, corner.find('/'))) - 1)] + ";";
        faces.push_back(face);
      }
    }
    return faces;
  };
  const auto band_before = region_lines("band");
  const Result r = run({"remesh", f.out(), "--region", "patch", "--edge", "2"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("remeshing 'patch' (rotative mode, seed "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("edge 2.00 mm); every other region stays as it is\n"), std::string::npos) << r.out;
  const auto after = groups_of(std::filesystem::path(f.out()) / "mesh.obj");
  EXPECT_GT(after.at("patch"), 3 * before.at("patch"));
  EXPECT_EQ(region_lines("band"), band_before);
  const auto doc = nlohmann::json::parse(std::ifstream(std::filesystem::path(f.out()) / "mesh.json"));
  EXPECT_EQ(doc["job"]["plans"]["patch"]["target_edge_mm"], 2.0);
  // The saved plan is kept: another remesh of the band leaves the patch at 2 mm.
  ASSERT_EQ(run({"remesh", f.out(), "--region", "band", "--seed", "9"}).code, kExitOk);
  EXPECT_EQ(groups_of(std::filesystem::path(f.out()) / "mesh.obj").at("patch"), after.at("patch"));
}

TEST(Cli, MeshAndRemeshErrorsNameWhatIsWrong) {
  const MeshFixture f("cli-mesh-bad");
  expect_one_line_error(run({"mesh", f.scan(), f.lines(), "-o", f.out(), "--mode", "3d"}), kExitUsage,
                        "--mode");
  expect_one_line_error(run({"remesh", f.out(), "--region", "patch"}), kExitInput, "mesh.json");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  expect_one_line_error(run({"remesh", f.out(), "--region", "patc"}), kExitUsage,
                        "no region 'patc' in " + f.lines() + " (meshed regions: ");
  expect_one_line_error(run({"remesh", f.out(), "--region", "patch", "--edge", "-1"}), kExitUsage, "--edge");
  std::ofstream(std::filesystem::path(f.out()) / "mesh.json")
      << R"({"format":"scanmesh-mesh","version":1,"job":{}})";
  expect_one_line_error(run({"remesh", f.out(), "--region", "patch"}), kExitInput,
                        "job: missing key \"scan\"");
}

// A mesh with a region that could not be meshed has a hole. `mesh` says so with its exit code, and so do
// `report` and `export`, which still print and write what there is.
TEST(Cli, ReportAndExportOfAMeshWithHolesSayItByTheExitCode) {
  const MeshFixture f("cli-holes");
  LineSet lines = load_line_set(f.lines());
  lines.regions[0].target_edge_mm = 0.01;  // the patch: far past the triangle budget
  save_line_set(lines, f.lines());
  const Result m = run({"mesh", f.scan(), f.lines(), "-o", f.out()});
  ASSERT_EQ(m.code, kExitInput) << m.err;
  const Result report = run({"report", f.out()});
  expect_one_line_error(report, kExitInput, "1 region(s) could not be meshed: the mesh has holes there");
  EXPECT_NE(report.out.find("patch"), std::string::npos) << report.out;
  const Result json = run({"report", f.out(), "--json"});
  EXPECT_EQ(json.code, kExitInput);
  EXPECT_TRUE(nlohmann::json::accept(json.out)) << json.out;
  const Result glb = run({"export", f.out(), "--format", "glb"});
  expect_one_line_error(glb, kExitInput, "written with 1 region(s) not meshed: the mesh has holes there");
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(f.out()) / "mesh.glb"));
  // Meshed whole again, both are quiet.
  lines.regions[0].target_edge_mm = 4.0;
  save_line_set(lines, f.lines());
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  EXPECT_EQ(run({"report", f.out()}).code, kExitOk);
  EXPECT_EQ(run({"export", f.out(), "--format", "glb"}).code, kExitOk);
}

TEST(Cli, ExportWritesGlbAndPlyOfTheSavedMesh) {
  const MeshFixture f("cli-export");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  const auto doc = nlohmann::json::parse(std::ifstream(std::filesystem::path(f.out()) / "mesh.json"));
  const int triangles = doc["summary"]["total"]["triangles"].get<int>();
  std::map<std::string, int> region_ids;
  for (const auto& region : doc["summary"]["regions"]) {
    region_ids[region["name"].get<std::string>()] = region["id"].get<int>();
  }

  const std::filesystem::path glb = std::filesystem::path(f.out()) / "mesh.glb";
  const Result r = run({"export", f.out(), "--format", "glb"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find(glb.string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(fmt::format("{} triangles, 2 regions", triangles)), std::string::npos) << r.out;
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &error, &warning, glb.string())) << error;
  EXPECT_TRUE(warning.empty()) << warning;
  ASSERT_EQ(model.meshes.size(), 2U);  // the surface and the square's line
  std::size_t indices = 0;
  for (const auto& prim : model.meshes[0].primitives) {
    const std::string name = prim.extras.Get("name").Get<std::string>();
    ASSERT_EQ(region_ids.count(name), 1U) << name;
    EXPECT_EQ(prim.extras.Get("region").Get<int>(), region_ids.at(name));
    indices += model.accessors.at(std::size_t(prim.indices)).count;
  }
  EXPECT_EQ(model.meshes[0].primitives.size(), 2U);
  EXPECT_EQ(indices, 3U * std::size_t(triangles));
  ASSERT_FALSE(model.meshes[1].primitives.empty());
  for (const auto& prim : model.meshes[1].primitives) {
    EXPECT_EQ(prim.mode, TINYGLTF_MODE_LINE);
    EXPECT_EQ(prim.extras.Get("line_id").Get<std::string>(), "square");
  }
  ASSERT_EQ(model.images.size(), 1U);  // the scan's texture, one pixel per grid sample
  EXPECT_EQ(model.images[0].width, 64);
  EXPECT_EQ(model.images[0].height, 48);

  const std::filesystem::path ply = std::filesystem::path(f.out()) / "band-and-patch.ply";
  const Result p = run({"export", f.out(), "--format", "ply", "-o", ply.string()});
  ASSERT_EQ(p.code, kExitOk) << p.err;
  const std::string text = testing::read_text(ply);
  const std::string header = text.substr(0, text.find("end_header\n"));
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0U) << header;
  EXPECT_NE(header.find(fmt::format("\nelement face {}\n", triangles)), std::string::npos) << header;
  for (const auto& [name, id] : region_ids) {
    EXPECT_NE(header.find(fmt::format("\ncomment region {} {}\n", id, name)), std::string::npos) << header;
  }
}

/// An export never lands on what the mesh was made from or on the folder's other files, named by a link
/// or not; an export through a link writes the file it names, with an OBJ's set beside that file.
TEST(Cli, ExportThroughALinkWritesWhereItLeadsAndNeverOverAnInput) {
  namespace fs = std::filesystem;
  const MeshFixture f("cli-export-link");
  ASSERT_EQ(run({"mesh", f.scan(), f.lines(), "-o", f.out()}).code, kExitOk);
  const fs::path dir = fs::path(f.out()).parent_path() / "exports";
  fs::create_directories(dir / "real");
  const auto scan_bytes = fs::file_size(f.scan());
  fs::create_symlink(fs::absolute(f.scan()), dir / "kill.obj");
  Result r = run({"export", f.out(), "--format", "obj", "-o", (dir / "kill.obj").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("kill.obj: " + (dir / "kill.obj").string() + " is the scan"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("which the mesh was made from"), std::string::npos) << r.err;
  EXPECT_EQ(fs::file_size(f.scan()), scan_bytes);
  fs::create_symlink(fs::absolute(fs::path(f.out()) / "mesh.state"), dir / "state.ply");
  r = run({"export", f.out(), "--format", "ply", "-o", (dir / "state.ply").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("is the mesh folder's mesh.state"), std::string::npos) << r.err;
  // Nor through the OBJ's material, nor through the folder's own file when it is a link.
  fs::create_symlink(fs::absolute(f.scan()), dir / "m.mtl");
  r = run({"export", f.out(), "--format", "obj", "-o", (dir / "m.obj").string()});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("m.mtl is the scan"), std::string::npos) << r.err;
  EXPECT_EQ(fs::file_size(f.scan()), scan_bytes);
  const auto state_bytes = fs::file_size(fs::path(f.out()) / "mesh.state");
  fs::remove(fs::path(f.out()) / "mesh.ply");
  fs::create_symlink("mesh.state", fs::path(f.out()) / "mesh.ply");
  r = run({"export", f.out(), "--format", "ply"});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("is the mesh folder's mesh.state"), std::string::npos) << r.err;
  EXPECT_EQ(fs::file_size(fs::path(f.out()) / "mesh.state"), state_bytes);
  fs::remove(fs::path(f.out()) / "mesh.ply");
  fs::create_symlink("real/b.obj", dir / "b.obj");
  r = run({"export", f.out(), "--format", "obj", "-o", (dir / "b.obj").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir / "b.obj"));
  EXPECT_TRUE(fs::exists(dir / "real" / "b.mtl")) << "the material is beside the OBJ it belongs to";
  EXPECT_TRUE(fs::exists(dir / "real" / "b-texture.png"));
  EXPECT_FALSE(fs::exists(dir / "b.mtl"));
  EXPECT_NE(testing::read_text(dir / "real" / "b.obj").find("mtllib b.mtl"), std::string::npos);
  // Two of a mesh folder's own files one file through a link: named, exit 3, and nothing half-saved.
  fs::create_symlink("mesh.obj", fs::path(f.out()) / "mesh.ply");
  r = run({"mesh", f.scan(), f.lines(), "-o", f.out()});
  EXPECT_EQ(r.code, kExitInput) << r.err;
  EXPECT_NE(r.err.find("mesh.ply: leads to"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("which this save also writes: remove the link or write elsewhere"), std::string::npos)
      << r.err;
}

TEST(Cli, ExportErrorsNameWhatIsWrong) {
  const MeshFixture f("cli-export-bad");
  expect_one_line_error(run({"export", f.out(), "--format", "glb"}), kExitInput, "mesh.json");
  expect_one_line_error(run({"export", f.out(), "--format", "stl"}), kExitUsage, "--format");
  expect_one_line_error(run({"export", f.out()}), kExitUsage, "--format");
}

}  // namespace
TEST(Cli, JsonOutputIsJsonAndEdgesBeyondTheFormatAreRefused) {
  const MeshFixture f("cli-json");
  const Result made = run({"mesh", f.scan(), f.lines(), "-o", f.out(), "--json"});
  ASSERT_EQ(made.code, kExitOk) << made.err;
  const auto j = nlohmann::json::parse(made.out);  // nothing but the JSON on stdout
  EXPECT_EQ(j["summary"]["regions"].size(), 2U);
  EXPECT_EQ(j["files"]["state"], (std::filesystem::path(f.out()) / "mesh.state").string());
  const Result again = run({"remesh", f.out(), "--region", "patch", "--seed", "4", "--json"});
  ASSERT_EQ(again.code, kExitOk) << again.err;
  EXPECT_EQ(nlohmann::json::parse(again.out)["remeshed"]["seed"], 4);
  expect_one_line_error(run({"remesh", f.out(), "--region", "patch", "--edge", "200000"}), kExitUsage,
                        "--edge");
  expect_one_line_error(run({"export", f.out(), "--format", "obj", "-o", f.out() + "/x.mtl"}), kExitUsage,
                        "needs a file name ending in .obj");
}

}  // namespace scanmesh::ui

// The mesh project and the mesh operations, run as the CLI and the web server run them: saved folders that
// reload as they were saved, edits kept, cancellation that leaves nothing half-written.
#include "scanmesh/app/mesh_project.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "acquisition/true_geometry.hpp"
#include "app/app_fixtures.hpp"
#include "scanmesh/app/operations.hpp"
#include "scanmesh/app/views.hpp"
#include "scanmesh/export/mesh_state.hpp"
#include "scanmesh/meshing/mesh_measures.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::app {
namespace {

namespace fs = std::filesystem;
using testing::folder_contents;
using testing::SquareOnCylinder;

formats::MeshJob job_of(const SquareOnCylinder& f) {
  formats::MeshJob job;
  job.scan = f.scan;
  job.lines = f.lines;
  return job;
}

int interior_node_of(const MeshProject& p, const std::string& region) {
  const int id = p.map().find_region(region)->id;
  const auto& mesh = p.mesher().mesh();
  for (std::size_t i = 0; i < mesh.node_count(); ++i) {
    if (mesh.node_origin[i].kind == meshing::NodeOrigin::Kind::interior && mesh.node_origin[i].id == id)
      return int(i);
  }
  return -1;
}

void expect_measures_near(const formats::MeshSummary& a, const meshing::MeshMeasures& b) {
  for (const auto& r : a.regions) {
    if (!r.report.meshed) continue;
    const auto& want = b.approximation.at(r.report.region);
    EXPECT_NEAR(r.approximation.hausdorff_mm, want.hausdorff_mm, 1e-12) << r.report.name;
    EXPECT_NEAR(r.approximation.mesh_to_surface_rms_mm, want.mesh_to_surface_rms_mm, 1e-12) << r.report.name;
    EXPECT_NEAR(r.approximation.surface_to_mesh_rms_mm, want.surface_to_mesh_rms_mm, 1e-12) << r.report.name;
    EXPECT_EQ(r.approximation.samples, want.samples) << r.report.name;
    EXPECT_EQ(r.quality.triangles, b.quality.at(r.report.region).triangles);
    EXPECT_DOUBLE_EQ(r.quality.gamma_mean, b.quality.at(r.report.region).gamma_mean);
  }
  EXPECT_NEAR(a.total_approximation.mesh_to_surface_rms_mm, b.total_approximation.mesh_to_surface_rms_mm,
              1e-12);
  EXPECT_NEAR(a.total_approximation.surface_to_mesh_rms_mm, b.total_approximation.surface_to_mesh_rms_mm,
              1e-12);
  EXPECT_DOUBLE_EQ(a.total_approximation.hausdorff_mm, b.total_approximation.hausdorff_mm);
  EXPECT_EQ(a.total_approximation.samples, b.total_approximation.samples);
  EXPECT_DOUBLE_EQ(a.total_line_conformance_mm, b.total_line_conformance_mm);
}

TEST(MeshProject, AnEditedMeshReloadsAsEdited) {
  const SquareOnCylinder f("project-edit");
  meshing::TriangleMesh edited;
  int node = -1;
  meshing::MoveResult moved;
  {
    MeshProject p = MeshProject::create(job_of(f), f.out);
    p.save();
    node = interior_node_of(p, "band");
    ASSERT_GE(node, 0);
    const Vec2 to = p.mesher().mesh().uv[std::size_t(node)] + Vec2(0.2, 0.1);
    moved = p.move_node(node, to);
    ASSERT_TRUE(moved.moved) << moved.reason;
    p.remesh("patch", {std::uint64_t(11), 3.0, std::nullopt});
    p.save();
    edited = p.mesher().mesh();
  }

  const MeshProject again = MeshProject::open(f.out);
  EXPECT_TRUE(again.rebuilt_note().empty()) << again.rebuilt_note();
  EXPECT_EQ(again.mesher().mesh().uv, edited.uv);
  EXPECT_EQ(again.mesher().mesh().triangles, edited.triangles);
  // The moved node is where it was moved to (ids of the band's nodes follow the patch's, which changed).
  bool found = false;
  for (const Vec2& uv : again.mesher().mesh().uv) found = found || uv == moved.uv;
  EXPECT_TRUE(found);
  ASSERT_EQ(again.summary().edits.size(), 2U);
  EXPECT_EQ(again.summary().edits[0].kind, formats::MeshEdit::Kind::move);
  EXPECT_EQ(again.summary().edits[0].node, node);
  EXPECT_EQ(again.summary().edits[1].kind, formats::MeshEdit::Kind::remesh);
  EXPECT_EQ(again.summary().edits[1].region, "patch");
  EXPECT_EQ(again.summary().edits[1].plan.target_edge_mm, 3.0);
  EXPECT_EQ(again.job().plans.at("patch").seed, 11U);
  // What was saved measures as a full measurement of the reloaded mesh says.
  expect_measures_near(again.summary(), meshing::measure_mesh(again.mesher()));
}

TEST(MeshProject, RemeshAfterReopeningIsTheRemeshOfTheMeshAsMade) {
  const SquareOnCylinder f("project-remesh");
  MeshProject live = MeshProject::create(job_of(f), f.out);
  live.save();
  // A copy of the folder: the live project holds its own folder (one writer at a time).
  fs::copy(f.out, f.dir / "copy");
  MeshProject reopened = MeshProject::open(f.dir / "copy");
  ASSERT_TRUE(reopened.rebuilt_note().empty()) << reopened.rebuilt_note();
  const PlanChange change{std::uint64_t(5), std::nullopt, std::nullopt};
  live.remesh("patch", change);
  reopened.remesh("patch", change);
  EXPECT_EQ(reopened.mesher().mesh().xyz, live.mesher().mesh().xyz);
  EXPECT_EQ(reopened.mesher().mesh().triangles, live.mesher().mesh().triangles);
  // Measured again only where the change shows, yet as a full measurement says.
  expect_measures_near(reopened.summary(), meshing::measure_mesh(reopened.mesher()));
  // The band's triangles did not change, so neither did its quality.
  const int band = live.map().find_region("band")->id;
  EXPECT_EQ(live.mesher().region_triangles(band), reopened.mesher().region_triangles(band));
}

TEST(MeshProject, ChangedLinesOrADamagedStateMeshTheJobAgainAndSayWhy) {
  const SquareOnCylinder f("project-stale");
  MeshProject::create(job_of(f), f.out).save();
  // A damaged state is not trusted.
  {
    std::string bytes = testing::read_text(f.out / "mesh.state");
    bytes[bytes.size() / 2] = char(bytes[bytes.size() / 2] ^ 0x40);
    atomic_write_file(f.out / "mesh.state", bytes);
    MeshProject p = MeshProject::open(f.out);
    EXPECT_NE(p.rebuilt_note().find("mesh.state is not the one mesh.json was saved with"), std::string::npos)
        << p.rebuilt_note();
    EXPECT_EQ(p.mesher().reports().size(), p.map().regions.size());
    p.save();  // whole again
  }
  EXPECT_TRUE(MeshProject::open(f.out).rebuilt_note().empty());
  // Lines edited after meshing: meshed again from the job with the new lines, saying so.
  LineSet set = load_line_set(f.lines);
  set.lines[0].points[1] = Vec2(42, 14);
  save_line_set(set, f.lines);
  {
    MeshProject p = MeshProject::open(f.out);
    EXPECT_NE(p.rebuilt_note().find(f.lines.string() + " changed since the mesh was saved"),
              std::string::npos)
        << p.rebuilt_note();
    p.save();
  }
  // A job whose lines were taken away by hand ("lines": null) says the job was edited, not that a file
  // with no name changed.
  {
    const fs::path doc = f.out / "mesh.json";
    auto j = nlohmann::json::parse(testing::read_text(doc));
    j["job"]["lines"] = nullptr;
    atomic_write_file(doc, j.dump());
    const MeshProject edited = MeshProject::open(f.out);
    EXPECT_NE(
        edited.rebuilt_note().find("the job in " + doc.string() + " was edited since the mesh was saved"),
        std::string::npos)
        << edited.rebuilt_note();
  }
  // A missing mesh.json is an error naming it.
  EXPECT_THROW(MeshProject::open(f.dir / "nothing-here"), FileError);
}

TEST(MeshProject, OneWriterAtATimeAndInputsAreNeverOverwritten) {
  const SquareOnCylinder f("project-lock");
  {
    MeshProject first = MeshProject::create(job_of(f), f.out);
    first.save();
    try {
      (void)MeshProject::open(f.out);
      FAIL() << "a second writer was let into the folder";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find("another scanmesh is saving this folder right now"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_NO_THROW((void)MeshProject::open(f.out));  // released with the first project
  // Lines named like an output file of the folder they would be meshed into.
  fs::create_directories(f.dir / "into");
  fs::copy_file(f.lines, f.dir / "into" / "mesh.json");
  formats::MeshJob job = job_of(f);
  job.lines = f.dir / "into" / "mesh.json";
  try {
    (void)MeshProject::create(job, f.dir / "into");
    FAIL() << "the lines would have been overwritten";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("one of the files the mesh is saved as"), std::string::npos)
        << e.what();
  }
  // An output folder that is a file is refused before any meshing.
  atomic_write_file(f.dir / "a-file", std::string_view("x"));
  EXPECT_THROW((void)MeshProject::create(job_of(f), f.dir / "a-file"), FileError);
}

TEST(MeshProject, TheJobAndSummaryInTheStateAreBelievedNotHandEdits) {
  const SquareOnCylinder f("project-hand-edit");
  MeshProject::create(job_of(f), f.out).save();
  // An edited summary in mesh.json is not what a reopened folder believes.
  std::string doc = testing::read_text(f.out / "mesh.json");
  const std::size_t at = doc.find("\"gamma_mean\": ");
  ASSERT_NE(at, std::string::npos);
  doc.replace(at, std::string("\"gamma_mean\": ").size(), "\"gamma_mean\": -5, \"was\": ");
  atomic_write_file(f.out / "mesh.json", doc);
  {
    const MeshProject p = MeshProject::open(f.out);
    EXPECT_TRUE(p.rebuilt_note().empty()) << p.rebuilt_note();
    for (const auto& r : p.summary().regions) EXPECT_GE(r.quality.gamma_mean, 0.0) << r.report.name;
  }
  // An edited job means the state is not this job's mesh: meshed again, saying why.
  doc = testing::read_text(f.out / "mesh.json");
  const std::size_t seed = doc.find("\"seed\": 0");
  ASSERT_NE(seed, std::string::npos);
  doc.replace(seed, 9, "\"seed\": 9");
  atomic_write_file(f.out / "mesh.json", doc);
  const MeshProject p = MeshProject::open(f.out);
  EXPECT_NE(p.rebuilt_note().find("the job in " + (f.out / "mesh.json").string() + " was edited"),
            std::string::npos)
      << p.rebuilt_note();
  EXPECT_EQ(p.job().seed, 9U);
}

TEST(MeshProject, TheStateFileRoundTripsBitForBit) {
  const SquareOnCylinder f("project-state");
  MeshProject p = MeshProject::create(job_of(f), f.out);
  p.save();
  const formats::MeshState s = formats::load_mesh_state(f.out / "mesh.state");
  const std::vector<std::uint8_t> again = formats::encode_mesh_state(s);
  const std::string on_disk = testing::read_text(f.out / "mesh.state");
  EXPECT_EQ(std::string(again.begin(), again.end()), on_disk);
  EXPECT_EQ(s.snapshot.mesh.uv, p.mesher().mesh().uv);
  EXPECT_EQ(s.triangle_errors.size(), p.mesher().mesh().triangle_count());
  EXPECT_EQ(s.line_ids, p.line_ids());
}

// ---------------------------------------------------------------------------------------------------------
// Cancellation: a Progress cancelled half-way stops the operation, and the folder holds what it held.

// Cancels when a stage named `stage` begins (at its `nth` report).
class CancelAt {
 public:
  CancelAt(std::string stage, int nth = 1) : stage_(std::move(stage)), nth_(nth) {}
  Progress progress{[this](const ProgressState& s) {
    if (!s.stages.empty() && s.stages.back().name == stage_ && ++seen_ == nth_) progress.cancel();
  }};
  int seen() const { return seen_; }

 private:
  std::string stage_;
  int nth_;
  int seen_ = 0;
};

bool has_temporaries(const fs::path& dir) {
  for (const auto& [name, bytes] : folder_contents(dir)) {
    if (name.find(".tmp-") != std::string::npos) return true;
  }
  return false;
}

TEST(Operations, CancellingHalfWayLeavesTheFolderAsItWas) {
  const SquareOnCylinder f("cancel");
  MeshRequest request{f.scan, f.lines, f.out};
  // Into an empty folder: nothing is left behind.
  for (const char* stage : {"mesh", "measure", "write"}) {
    CancelAt cancel(stage, stage == std::string("mesh") ? 3 : 1);
    EXPECT_THROW(mesh_scan(request, cancel.progress), Cancelled) << stage;
    EXPECT_GE(cancel.seen(), 1) << stage;
    EXPECT_TRUE(folder_contents(f.out).empty()) << stage;
    // Not even the folder, when the run made it.
    EXPECT_FALSE(fs::exists(f.out)) << stage;
  }
  Progress quiet;
  mesh_scan(request, quiet);
  const auto before = folder_contents(f.out);
  // mesh.json, mesh.state, OBJ, material, texture, PLY, glb, the quality picture and five views.
  ASSERT_EQ(before.size(), 13U);
  // Over a saved mesh, with another seed: the previous files stay, byte for byte, and no temporary remains.
  request.seed = 99;
  for (const char* stage : {"mesh", "measure", "write"}) {
    CancelAt cancel(stage);
    EXPECT_THROW(mesh_scan(request, cancel.progress), Cancelled) << stage;
    EXPECT_EQ(folder_contents(f.out), before) << stage;
    EXPECT_FALSE(has_temporaries(f.out)) << stage;
  }
  RemeshRequest remesh{f.out, "patch", {std::uint64_t(3), std::nullopt, std::nullopt}};
  for (const char* stage : {"remesh", "write"}) {
    CancelAt cancel(stage);
    EXPECT_THROW(remesh_region(remesh, cancel.progress), Cancelled) << stage;
    EXPECT_EQ(folder_contents(f.out), before) << stage;
  }
  // Not cancelled, the same remesh changes the mesh.
  remesh_region(remesh, quiet);
  EXPECT_NE(folder_contents(f.out).at("mesh.obj"), before.at("mesh.obj"));
}

TEST(Operations, TheDemoOnTheSimulatorCancelledHalfWayLeavesNoHalfWrittenMesh) {
  const fs::path dir = testing::temp_dir("demo-cancel");
  CancelAt cancel("measure");  // the head's mesh is made, its measures are under way
  // The appliance's true geometry as its calibration, and a quarter of the columns: the demo's scan and
  // mesh in a fraction of the time (the calibration run has its own test).
  DemoOptions options;
  options.columns = 128;
  options.calibration = dir / "true-calibration.json";
  {
    const auto probe = ScannerSession::open_simulator(
        std::make_unique<sim::ScannerSim>(sim::appliance_options("head")), drivers::DeviceConfig{});
    const acquisition::CalibrationFile cal =
        acquisition::testing::true_calibration(head_identity_text(probe->head().identity()));
    acquisition::save_calibration(cal, options.calibration);
  }
  EXPECT_THROW(run_demo(dir, cancel.progress, options), Cancelled);
  EXPECT_EQ(cancel.seen(), 1);
  // The steps that finished wrote their files whole; the mesh folder holds nothing.
  for (const char* f :
       {"head.scan", "head.echo", "head.lines.json", "head-preview.png", "head-regions.png"}) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  }
  EXPECT_TRUE(folder_contents(dir / "mesh").empty());
  EXPECT_FALSE(has_temporaries(dir));
}

TEST(Operations, ProgressReportsEveryStageInOrder) {
  const SquareOnCylinder f("progress");
  std::vector<std::string> seen;
  Progress progress([&](const ProgressState& s) {
    std::string path;
    for (const auto& stage : s.stages) path += (path.empty() ? "" : ">") + stage.name;
    if (seen.empty() || seen.back() != path) seen.push_back(path);
  });
  mesh_scan({f.scan, f.lines, f.out}, progress);
  const std::vector<std::string> stages = {"mesh",         "mesh>load", "mesh>regions", "mesh>mesh",
                                           "mesh>measure", "save",      "save>write"};
  std::size_t at = 0;
  for (const auto& s : seen) {
    if (at < stages.size() && s == stages[at]) ++at;
  }
  EXPECT_EQ(at, stages.size()) << "seen: " << seen.size();
}

TEST(Operations, ReportReadsWhatTheMeshSaved) {
  const SquareOnCylinder f("report");
  Progress quiet;
  const MeshResult made = mesh_scan({f.scan, f.lines, f.out}, quiet);
  fs::remove(f.scan);  // a report needs neither the scan nor a mesher
  const ReportResult r = read_report(f.out);
  ASSERT_EQ(r.document.summary.regions.size(), made.summary.regions.size());
  for (std::size_t i = 0; i < made.summary.regions.size(); ++i) {
    const auto& a = made.summary.regions[i];
    const auto& b = r.document.summary.regions[i];
    EXPECT_EQ(b.report.name, a.report.name);
    EXPECT_EQ(b.report.meshed, a.report.meshed);
    EXPECT_EQ(b.quality.triangles, a.quality.triangles);
    EXPECT_EQ(b.approximation.hausdorff_mm, a.approximation.hausdorff_mm);
    EXPECT_EQ(b.line_conformance_mm, a.line_conformance_mm);
    EXPECT_STREQ(meshing::chart_kind(b.report), meshing::chart_kind(a.report)) << a.report.name;
    EXPECT_EQ(b.report.annulus_chart, a.report.annulus_chart) << a.report.name;
  }
  EXPECT_EQ(r.document.summary.total_quality.triangles, made.triangles);
  EXPECT_THROW(export_mesh({f.out, "obj", {}}), FileError);  // an export does need the scan
}

TEST(MeshProject, ASaveRemovesWhatASaveKilledMidWayLeftEvenBesideFilesItKeeps) {
  const SquareOnCylinder f("project-stale-temporary");
  MeshProject::create(job_of(f), f.out).save();
  // A save killed by a second Ctrl-C while the texture was staged: its temporary, of a process that ended.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  const fs::path left = f.out / fmt::format(".mesh-texture.png.tmp-{}-0badf00d", long(child));
  std::ofstream(left) << "half a png";
  MeshProject p = MeshProject::open(f.out);
  ASSERT_TRUE(p.rebuilt_note().empty()) << p.rebuilt_note();
  p.remesh("patch", PlanChange{std::uint64_t(9), std::nullopt, std::nullopt});
  p.save();  // the texture is kept as it was, not written again
  EXPECT_FALSE(fs::exists(left));
}

TEST(Operations, AnExportOfAFolderWhoseInputsChangedLeavesItsFilesAsTheyWere) {
  const SquareOnCylinder f("export-stale");
  Progress quiet;
  mesh_scan({f.scan, f.lines, f.out}, quiet);
  const std::string obj = testing::read_text(f.out / "mesh.obj");
  LineSet set = load_line_set(f.lines);
  set.lines[0].points[1] = Vec2(42, 14);
  save_line_set(set, f.lines);
  // Refused before the job is meshed again: no stage of the export reaches "mesh".
  std::vector<std::string> stages;
  Progress watched([&](const ProgressState& s) {
    for (const ProgressStage& st : s.stages)
      if (std::find(stages.begin(), stages.end(), st.name) == stages.end()) stages.push_back(st.name);
  });
  try {
    export_mesh({f.out, "obj", {}}, &watched);
    ADD_FAILURE() << "exported into the folder a mesh its mesh.json does not describe";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(
        std::string(e.what()),
        fmt::format("{}: the saved mesh cannot be exported ({} changed since the mesh was saved), and "
                    "exporting the job meshed again to {} would leave it unlike the folder's mesh.json; "
                    "run `scanmesh mesh` again to update the folder, or give -o to write the export "
                    "elsewhere",
                    f.out.string(), f.lines.string(), (f.out / "mesh.obj").string()));
  }
  EXPECT_EQ(std::count(stages.begin(), stages.end(), "mesh"), 0) << "the job was meshed before the refusal";
  EXPECT_EQ(std::count(stages.begin(), stages.end(), "restore"), 1) << "the export did not open the folder";
  EXPECT_EQ(testing::read_text(f.out / "mesh.obj"), obj);
  // Named as a file, in any spelling, the folder's own file is refused the same way.
  EXPECT_THROW(export_mesh({f.out, "obj", f.out / "." / "mesh.obj"}), ArgumentError);
  EXPECT_THROW(export_mesh({f.out, "ply", fs::absolute(f.out) / "mesh.ply"}), ArgumentError);
  EXPECT_EQ(testing::read_text(f.out / "mesh.obj"), obj);
  // Elsewhere, the job meshed again is exported, and says so.
  const ExportResult r = export_mesh({f.out, "obj", f.dir / "new" / "mesh.obj"});
  EXPECT_NE(r.rebuilt_note.find(f.lines.string() + " changed since the mesh was saved"), std::string::npos);
  EXPECT_EQ(to_json(r)["rebuilt"], r.rebuilt_note);  // --json says it too
  EXPECT_NE(testing::read_text(f.dir / "new" / "mesh.obj"), obj);
  EXPECT_EQ(testing::read_text(f.out / "mesh.obj"), obj);
}

}  // namespace
}  // namespace scanmesh::app

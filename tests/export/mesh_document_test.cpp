#include "scanmesh/export/mesh_document.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {
using namespace scanmesh::formats;  // NOLINT(google-build-using-namespace): the tests name the formats' API
                                    // unqualified
namespace {

std::string doc(const std::string& job) {
  return fmt::format(R"({{"format":"scanmesh-mesh","version":1,"job":{}}})", job);
}

const std::string kJob =
    R"({"scan":"/s/head.scan","lines":"/s/head.lines.json","mode":"2d","seed":18446744073709551615,)"
    R"("flip_edges":false,"smoothing_iterations":3,)"
    R"("plans":{"nose":{"mode":"rotative","seed":7,"target_edge_mm":2.5}}})";

TEST(MeshJob, ReadsWhatItWrites) {
  const MeshJob job = parse_mesh_job(doc(kJob), "mesh.json");
  EXPECT_EQ(job.scan, "/s/head.scan");
  EXPECT_EQ(job.lines, "/s/head.lines.json");
  EXPECT_EQ(job.mode, ConstructionMode::planar);
  EXPECT_EQ(job.seed, 18446744073709551615ULL);
  EXPECT_FALSE(job.flip_edges);
  EXPECT_EQ(job.smoothing_iterations, 3);
  ASSERT_EQ(job.plans.size(), 1U);
  EXPECT_EQ(job.plans.at("nose").mode, ConstructionMode::rotative);
  EXPECT_EQ(job.plans.at("nose").seed, 7U);
  EXPECT_EQ(job.plans.at("nose").target_edge_mm, 2.5);
  const MeshJob again = parse_mesh_job(doc(mesh_job_json(job)), "again.json");
  EXPECT_EQ(again.seed, job.seed);
  EXPECT_EQ(again.plans.at("nose").target_edge_mm, 2.5);
  EXPECT_NO_THROW(parse_mesh_job(
      fmt::format(R"({{"format":"scanmesh-mesh","version":1,"job":{},"summary":{{"anything":1}}}})", kJob),
      "with-summary.json"));
}

// kJob with its first `from` replaced by `to`.
std::string job_with(std::string_view from, std::string_view to) {
  const std::string_view j = kJob;
  const std::size_t i = j.find(from);
  return fmt::format("{}{}{}", j.substr(0, i), to, j.substr(i + from.size()));
}

void expect_error(const std::string& text, const std::string& message) {
  try {
    parse_mesh_job(text, "out/mesh.json");
    ADD_FAILURE() << "accepted: " << text;
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()), fmt::format("out/mesh.json: {}", message)) << text;
  }
}

TEST(MeshJob, BadInputNamesTheFileAndThePlace) {
  expect_error("{", "not valid JSON (byte 2)");
  expect_error("[]", "the top level must be a JSON object");
  expect_error(R"({"format":"x","version":1,"job":{}})", "format: must be \"scanmesh-mesh\"");
  expect_error(R"({"format":"scanmesh-mesh","version":2,"job":{}})", "version: must be 1");
  expect_error(R"({"format":"scanmesh-mesh","version":1,"jobs":{}})", "unknown key \"jobs\"");
  expect_error(doc("{}"), "job: missing key \"scan\"");
  expect_error(doc(job_with("\"2d\"", "\"3d\"")),
               "job.mode: unknown construction mode '3d': expected 2d or rotative");
  expect_error(doc(job_with("18446744073709551615", "-1")), "job.seed: must be a non-negative integer");
  expect_error(doc(job_with("2.5", "0")),
               "job.plans.nose.target_edge_mm: must be a length in mm, > 0 and at most 100000");
  expect_error(doc(job_with("\"seed\":7", "\"sead\":7")), "job.plans.nose: unknown key \"sead\"");
  expect_error(doc(job_with("3,", "1000,")), "job.smoothing_iterations: must be an integer in 0..100");
}

// A job with no lines (the scan meshes as one region) writes "lines": null and reads it back as none; an
// empty string is still refused, so a path is never read as "no lines" by accident.
TEST(MeshJob, AJobWithNoLinesIsNullAndComesBackEmpty) {
  const MeshJob job = parse_mesh_job(doc(job_with("\"/s/head.lines.json\"", "null")), "mesh.json");
  EXPECT_TRUE(job.lines.empty());
  EXPECT_NE(mesh_job_json(job).find("\"lines\": null"), std::string::npos) << mesh_job_json(job);
  EXPECT_TRUE(parse_mesh_job(doc(mesh_job_json(job)), "again.json").lines.empty());
  expect_error(doc(job_with("\"/s/head.lines.json\"", "\"\"")),
               "job.lines: must be a file path (a non-empty string of at most 4096 bytes)");
  expect_error(doc(job_with("\"/s/head.lines.json\"", "3")),
               "job.lines: must be a file path (a non-empty string of at most 4096 bytes)");
}

TEST(MeshJob, PlansForRegionsTheLinesNoLongerMakeAreRefused) {
  MeshJob job = parse_mesh_job(doc(kJob), "mesh.json");
  RegionMap map;
  try {
    (void)job.options(map);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(
        e.what(),
        "the mesh job has a plan for region 'nose', which the lines no longer make; mesh the scan again "
        "with `scanmesh mesh` to start from the lines as they are now");
  }
}

// A summary of one meshed region whose chart entry is `chart` (omitted when empty).
nlohmann::json summary_with_chart(const std::string& chart) {
  std::string region = R"({"id":0,"name":"nose","role":"mesh","meshed":true,"target_edge_mm":3,)"
                       R"("new_nodes":0,"line_conformance_mm":0,"ms":1)";
  if (!chart.empty()) region += R"(,"chart":)" + chart;
  region += "}";
  return nlohmann::json::parse(
      fmt::format(R"({{"regions":[{}],"total":{{"line_conformance_mm":0}}}})", region));
}

TEST(MeshSummary, TheChartOfEachRegionReadsBackAndABadOneIsNamed) {
  for (const char* kind : {"conformal", "arc", "scaled"}) {
    for (const bool annulus : {false, true}) {
      const MeshSummary s = summary_from_json(
          summary_with_chart(fmt::format(R"({{"kind":"{}","annulus":{}}})", kind, annulus)), "mesh.json");
      ASSERT_EQ(s.regions.size(), 1U);
      EXPECT_STREQ(chart_kind(s.regions[0].report), kind);
      EXPECT_EQ(s.regions[0].report.annulus_chart, annulus);
      EXPECT_EQ(summary_to_json(s)["regions"][0]["chart"],
                nlohmann::json({{"kind", kind}, {"annulus", annulus}}));
    }
  }
  // A summary written before the chart was recorded reads as the scaled chart, cut open.
  const MeshSummary old = summary_from_json(summary_with_chart(""), "mesh.json");
  EXPECT_STREQ(chart_kind(old.regions[0].report), "scaled");
  EXPECT_FALSE(old.regions[0].report.annulus_chart);
  const auto error_of = [](const std::string& chart) {
    try {
      (void)summary_from_json(summary_with_chart(chart), "out/mesh.json");
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(error_of(R"({"kind":"folded","annulus":false})"),
            "out/mesh.json: summary.regions[0].chart.kind: 'folded' is not conformal, arc or scaled");
  EXPECT_EQ(error_of(R"({"kind":"arc","annulus":1})"),
            "out/mesh.json: summary.regions[0].chart.annulus: must be true or false");
}

}  // namespace
}  // namespace scanmesh::meshing

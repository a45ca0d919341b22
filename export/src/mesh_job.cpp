#include "scanmesh/export/mesh_job.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/json_fields.hpp"

namespace scanmesh::formats {

using meshing::parse_construction_mode;
using meshing::Region;
namespace {

using nlohmann::json;
constexpr std::string_view kFormatName = "scanmesh-mesh";

using json_fields::fail;
using json_fields::member;
using json_fields::reject_unknown_keys;

std::string path_of(const json& v, const std::filesystem::path& src, const std::string& where) {
  if (!v.is_string() || v.get<std::string>().empty() || v.get<std::string>().size() > 4096)
    fail(src, where, "must be a file path (a non-empty string of at most 4096 bytes)");
  return v.get<std::string>();
}

std::uint64_t seed_of(const json& v, const std::filesystem::path& src, const std::string& where) {
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() >= 0))
    fail(src, where, "must be a non-negative integer");
  return v.get<std::uint64_t>();
}

ConstructionMode mode_of(const json& v, const std::filesystem::path& src, const std::string& where) {
  if (!v.is_string()) fail(src, where, "must be \"2d\" or \"rotative\"");
  try {
    return parse_construction_mode(v.get<std::string>());
  } catch (const ArgumentError& e) {
    fail(src, where, e.what());
  }
}

json plan_json(const RegionPlan& p) {
  return {{"mode", to_string(p.mode)}, {"seed", p.seed}, {"target_edge_mm", p.target_edge_mm}};
}

}  // namespace

MesherOptions MeshJob::options(const RegionMap& map) const {
  MesherOptions o;
  o.mode = mode;
  o.seed = seed;
  o.flip_edges = flip_edges;
  o.smoothing_iterations = smoothing_iterations;
  for (const auto& [name, plan] : plans) {
    const Region* r = map.find_region(name);
    if (r == nullptr)
      throw ArgumentError(
          fmt::format("the mesh job has a plan for region '{}', which the lines no longer make", name));
    o.plans[r->id] = plan;
  }
  return o;
}

std::string mesh_job_json(const MeshJob& job) {
  json plans = json::object();
  for (const auto& [name, plan] : job.plans) plans[name] = plan_json(plan);
  const json j = {{"scan", job.scan.string()},
                  {"lines", job.lines.string()},
                  {"mode", to_string(job.mode)},
                  {"seed", job.seed},
                  {"flip_edges", job.flip_edges},
                  {"smoothing_iterations", job.smoothing_iterations},
                  {"plans", plans}};
  return j.dump(1);
}

MeshJob parse_mesh_job(std::string_view text, const std::filesystem::path& src) {
  if (text.size() > MeshJob::kMaxFileBytes)
    fail(src, "", fmt::format("larger than the {} byte limit for mesh jobs", MeshJob::kMaxFileBytes));
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    fail(src, "", fmt::format("not valid JSON (byte {})", e.byte));
  } catch (const json::exception& e) {
    fail(src, "", fmt::format("not usable JSON ({})", e.what()));
  }
  if (!doc.is_object()) fail(src, "", "the top level must be a JSON object");
  reject_unknown_keys(doc, {"format", "version", "job", "summary"}, src, "");
  const json& format = member(doc, "format", src, "");
  if (!format.is_string() || format.get<std::string>() != kFormatName)
    fail(src, "format", fmt::format("must be \"{}\"", kFormatName));
  const json& version = member(doc, "version", src, "");
  if (!version.is_number_integer() || version.get<std::int64_t>() != MeshJob::kFormatVersion)
    fail(src, "version", fmt::format("must be {}", MeshJob::kFormatVersion));
  const json& j = member(doc, "job", src, "");
  if (!j.is_object()) fail(src, "job", "must be an object");
  reject_unknown_keys(j, {"scan", "lines", "mode", "seed", "flip_edges", "smoothing_iterations", "plans"},
                      src, "job");
  MeshJob job;
  job.scan = path_of(member(j, "scan", src, "job"), src, "job.scan");
  job.lines = path_of(member(j, "lines", src, "job"), src, "job.lines");
  job.mode = mode_of(member(j, "mode", src, "job"), src, "job.mode");
  job.seed = seed_of(member(j, "seed", src, "job"), src, "job.seed");
  const json& flips = member(j, "flip_edges", src, "job");
  if (!flips.is_boolean()) fail(src, "job.flip_edges", "must be true or false");
  job.flip_edges = flips.get<bool>();
  const json& smooth = member(j, "smoothing_iterations", src, "job");
  if (!smooth.is_number_integer() || smooth.get<std::int64_t>() < 0 || smooth.get<std::int64_t>() > 100)
    fail(src, "job.smoothing_iterations", "must be an integer in 0..100");
  job.smoothing_iterations = int(smooth.get<std::int64_t>());
  const json& plans = member(j, "plans", src, "job");
  if (!plans.is_object()) fail(src, "job.plans", "must be an object of region name -> plan");
  if (plans.size() > MeshJob::kMaxPlans)
    fail(src, "job.plans", fmt::format("more than {} plans", MeshJob::kMaxPlans));
  for (auto it = plans.begin(); it != plans.end(); ++it) {
    const std::string where = fmt::format("job.plans.{}", it.key());
    const json& p = it.value();
    if (!p.is_object()) fail(src, where, "must be an object");
    reject_unknown_keys(p, {"mode", "seed", "target_edge_mm"}, src, where);
    RegionPlan plan;
    plan.mode = mode_of(member(p, "mode", src, where), src, where + ".mode");
    plan.seed = seed_of(member(p, "seed", src, where), src, where + ".seed");
    const json& edge = member(p, "target_edge_mm", src, where);
    if (!edge.is_number() || !std::isfinite(edge.get<double>()) || !(edge.get<double>() > 0) ||
        edge.get<double>() > 1e5) {
      fail(src, where + ".target_edge_mm", "must be a length in mm, > 0 and at most 100000");
    }
    plan.target_edge_mm = edge.get<double>();
    job.plans[it.key()] = plan;
  }
  return job;
}

}  // namespace scanmesh::formats

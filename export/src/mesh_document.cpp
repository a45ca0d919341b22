#include "scanmesh/export/mesh_document.hpp"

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
  // The job's flip_edges stands for the clean-up's edits of the connectivity: the collapses of short
  // edges and the flips (`scanmesh mesh --no-cleanup` turns both off).
  o.collapse_short_edges = flip_edges;
  o.flip_edges = flip_edges;
  o.smoothing_iterations = smoothing_iterations;
  for (const auto& [name, plan] : plans) {
    const Region* r = map.find_region(name);
    if (r == nullptr)
      throw ArgumentError(fmt::format(
          "the mesh job has a plan for region '{}', which the lines no longer make; mesh the scan "
          "again with `scanmesh mesh` to start from the lines as they are now",
          name));
    o.plans[r->id] = plan;
  }
  return o;
}

std::string mesh_job_json(const MeshJob& job) {
  json plans = json::object();
  for (const auto& [name, plan] : job.plans) plans[name] = plan_json(plan);
  const json j = {{"scan", job.scan.string()},
                  {"lines", job.lines.empty() ? json(nullptr) : json(job.lines.string())},
                  {"mode", to_string(job.mode)},
                  {"seed", job.seed},
                  {"flip_edges", job.flip_edges},
                  {"smoothing_iterations", job.smoothing_iterations},
                  {"plans", plans}};
  return j.dump(1);
}

namespace {

json parse_document(std::string_view text, const std::filesystem::path& src) {
  if (text.size() > MeshJob::kMaxFileBytes)
    fail(src, "", fmt::format("larger than the {} byte limit for mesh jobs", MeshJob::kMaxFileBytes));
  json doc = json_fields::parse_object(text, src);
  reject_unknown_keys(doc, {"format", "version", "job", "summary"}, src, "");
  const json& format = member(doc, "format", src, "");
  if (!format.is_string() || format.get<std::string>() != kFormatName)
    fail(src, "format", fmt::format("must be \"{}\"", kFormatName));
  const json& version = member(doc, "version", src, "");
  if (!version.is_number_integer() || version.get<std::int64_t>() != MeshJob::kFormatVersion)
    fail(src, "version", fmt::format("must be {}", MeshJob::kFormatVersion));
  return doc;
}

RegionPlan plan_of(const json& p, const std::filesystem::path& src, const std::string& where) {
  if (!p.is_object()) fail(src, where, "must be an object");
  reject_unknown_keys(p, {"mode", "seed", "target_edge_mm"}, src, where);
  RegionPlan plan;
  plan.mode = mode_of(member(p, "mode", src, where), src, where + ".mode");
  plan.seed = seed_of(member(p, "seed", src, where), src, where + ".seed");
  const json& edge = member(p, "target_edge_mm", src, where);
  // Wider than a new plan may ask for (kFinestEdge_mm .. kCoarsestEdge_mm): a mesh folder saved before that
  // range, with a region remeshed at up to 100000 mm, still loads.
  if (!edge.is_number() || !std::isfinite(edge.get<double>()) || !(edge.get<double>() > 0) ||
      edge.get<double>() > 1e5) {
    fail(src, where + ".target_edge_mm", "must be a length in mm, > 0 and at most 100000");
  }
  plan.target_edge_mm = edge.get<double>();
  return plan;
}

MeshJob job_of(const json& doc, const std::filesystem::path& src) {
  const json& j = member(doc, "job", src, "");
  if (!j.is_object()) fail(src, "job", "must be an object");
  reject_unknown_keys(j, {"scan", "lines", "mode", "seed", "flip_edges", "smoothing_iterations", "plans"},
                      src, "job");
  MeshJob job;
  job.scan = path_of(member(j, "scan", src, "job"), src, "job.scan");
  // null: the job has no lines, and the scan meshes as one region.
  if (const json& lines = member(j, "lines", src, "job"); !lines.is_null()) {
    job.lines = path_of(lines, src, "job.lines");
  }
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
    job.plans[it.key()] = plan_of(it.value(), src, fmt::format("job.plans.{}", it.key()));
  }
  return job;
}

// ---------------------------------------------------------------------------------------------------------
// The summary.

json quality_json(const meshing::QualitySummary& q) {
  return {{"nodes", q.nodes},
          {"triangles", q.triangles},
          {"gamma_mean", q.gamma_mean},
          {"gamma_min", q.gamma_min},
          {"share_gamma_above_0_9", q.share_gamma_above_0_9},
          {"min_angle_deg", q.min_angle_deg},
          {"max_angle_deg", q.max_angle_deg},
          {"edge_conformance", q.edge_conformance},
          {"small_angle_triangles", q.small_angle_triangles},
          {"small_angle_at_corners", q.small_angle_at_corners}};
}

json approximation_json(const meshing::ApproximationError& e) {
  return {{"mesh_to_surface_max_mm", e.mesh_to_surface_max_mm},
          {"mesh_to_surface_rms_mm", e.mesh_to_surface_rms_mm},
          {"surface_to_mesh_max_mm", e.surface_to_mesh_max_mm},
          {"surface_to_mesh_rms_mm", e.surface_to_mesh_rms_mm},
          {"hausdorff_mm", e.hausdorff_mm},
          {"samples", e.samples},
          {"mesh_to_surface_samples", e.mesh_to_surface_samples},
          {"surface_to_mesh_samples", e.surface_to_mesh_samples},
          {"spacing_mm", e.spacing_mm}};
}

json fingerprint_json(const FileFingerprint& f) { return {{"bytes", f.bytes}, {"xxh128", f.hash_hex()}}; }

json edit_json(const MeshEdit& e) {
  if (e.kind == MeshEdit::Kind::remesh)
    return {{"kind", "remesh"}, {"region", e.region}, {"plan", plan_json(e.plan)}};
  return {{"kind", "move"}, {"node", e.node}, {"to", {e.target.x(), e.target.y()}}};
}

// Typed reads of summary values: the key may be missing (a summary of an earlier build); a present key of
// the wrong type is an error naming it.
class SummaryReader {
 public:
  SummaryReader(const std::filesystem::path& src) : src_(src) {}
  const json* find(const json& obj, const char* key, const std::string& where) const {
    if (!obj.is_object()) fail(src_, where, "must be an object");
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }
  double number(const json& obj, const char* key, const std::string& where, double fallback = 0) const {
    const json* v = find(obj, key, where);
    if (v == nullptr) return fallback;
    if (!v->is_number()) fail(src_, where + "." + key, "must be a number");
    return v->get<double>();
  }
  std::size_t count(const json& obj, const char* key, const std::string& where) const {
    const json* v = find(obj, key, where);
    if (v == nullptr) return 0;
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<std::int64_t>() >= 0))
      fail(src_, where + "." + key, "must be a non-negative integer");
    return v->get<std::size_t>();
  }
  std::string text(const json& obj, const char* key, const std::string& where) const {
    const json* v = find(obj, key, where);
    if (v == nullptr) return {};
    if (!v->is_string()) fail(src_, where + "." + key, "must be a string");
    return v->get<std::string>();
  }
  bool flag(const json& obj, const char* key, const std::string& where) const {
    const json* v = find(obj, key, where);
    if (v == nullptr) return false;
    if (!v->is_boolean()) fail(src_, where + "." + key, "must be true or false");
    return v->get<bool>();
  }
  const std::filesystem::path& src() const { return src_; }

 private:
  const std::filesystem::path& src_;
};

meshing::QualitySummary quality_of(const SummaryReader& r, const json& q, const std::string& w) {
  meshing::QualitySummary s;
  s.nodes = r.count(q, "nodes", w);
  s.triangles = r.count(q, "triangles", w);
  s.gamma_mean = r.number(q, "gamma_mean", w);
  s.gamma_min = r.number(q, "gamma_min", w);
  s.share_gamma_above_0_9 = r.number(q, "share_gamma_above_0_9", w);
  s.min_angle_deg = r.number(q, "min_angle_deg", w);
  s.max_angle_deg = r.number(q, "max_angle_deg", w);
  s.edge_conformance = r.number(q, "edge_conformance", w);
  s.small_angle_triangles = r.count(q, "small_angle_triangles", w);
  s.small_angle_at_corners = r.count(q, "small_angle_at_corners", w);
  if (s.small_angle_at_corners > s.small_angle_triangles)
    fail(r.src(), w + ".small_angle_at_corners", "must not exceed small_angle_triangles");
  return s;
}

meshing::ApproximationError approximation_of(const SummaryReader& r, const json& e, const std::string& w) {
  meshing::ApproximationError a;
  a.mesh_to_surface_max_mm = r.number(e, "mesh_to_surface_max_mm", w);
  a.mesh_to_surface_rms_mm = r.number(e, "mesh_to_surface_rms_mm", w);
  a.surface_to_mesh_max_mm = r.number(e, "surface_to_mesh_max_mm", w);
  a.surface_to_mesh_rms_mm = r.number(e, "surface_to_mesh_rms_mm", w);
  a.hausdorff_mm = r.number(e, "hausdorff_mm", w);
  a.samples = r.count(e, "samples", w);
  a.mesh_to_surface_samples = r.count(e, "mesh_to_surface_samples", w);
  a.surface_to_mesh_samples = r.count(e, "surface_to_mesh_samples", w);
  a.spacing_mm = r.number(e, "spacing_mm", w);
  return a;
}

FileFingerprint fingerprint_of(const SummaryReader& r, const json& obj, const char* key,
                               const std::string& w) {
  FileFingerprint f;
  const json* v = r.find(obj, key, w);
  if (v == nullptr) return f;
  const std::string where = w + "." + key;
  f.bytes = r.count(*v, "bytes", where);
  if (!f.set_hash_hex(r.text(*v, "xxh128", where)))
    fail(r.src(), where + ".xxh128", "must be 32 hex digits (the content's XXH3 128-bit hash)");
  return f;
}

const std::array<std::pair<const char*, std::size_t meshing::RegionMeshReport::*>, 16> kFrontCounters = {{
    {"steps", &meshing::RegionMeshReport::steps},
    {"chose_r", &meshing::RegionMeshReport::chose_r},
    {"chose_s", &meshing::RegionMeshReport::chose_s},
    {"r_not_built", &meshing::RegionMeshReport::r_not_built},
    {"r_died", &meshing::RegionMeshReport::r_died},
    {"r_too_close", &meshing::RegionMeshReport::r_too_close},
    {"r_captured", &meshing::RegionMeshReport::r_captured},
    {"r_circumcentre", &meshing::RegionMeshReport::r_circumcentre},
    {"r_over_tolerance", &meshing::RegionMeshReport::r_over_tolerance},
    {"r_lowered", &meshing::RegionMeshReport::r_lowered},
    {"r_planar", &meshing::RegionMeshReport::r_planar},
    {"s_forced", &meshing::RegionMeshReport::s_forced},
    {"front_joins", &meshing::RegionMeshReport::front_joins},
    {"collapses", &meshing::RegionMeshReport::collapses},
    {"flips", &meshing::RegionMeshReport::flips},
    {"smoothing_moves", &meshing::RegionMeshReport::smoothing_moves},
}};

meshing::MeshFailure failure_code_of(const std::string& name) {
  for (int k = 0; k <= int(meshing::MeshFailure::over_budget); ++k) {
    const auto code = meshing::MeshFailure(k);
    if (name == meshing::to_string(code)) return code;
  }
  return meshing::MeshFailure::internal;
}

json region_json(const RegionSummary& r) {
  const meshing::RegionMeshReport& rep = r.report;
  json entry = {{"id", rep.region}, {"name", rep.name}, {"role", r.role}, {"meshed", rep.meshed}};
  if (!rep.failure.empty()) {
    entry["failure"] = rep.failure;
    entry["failure_code"] = meshing::to_string(rep.failure_code);
  }
  if (!rep.meshed) return entry;
  entry["mode"] = meshing::to_string(rep.plan.mode);
  entry["seed"] = rep.plan.seed;
  entry["target_edge_mm"] = rep.plan.target_edge_mm;
  entry["new_nodes"] = rep.nodes;
  entry["quality"] = quality_json(r.quality);
  entry["approximation_error"] = approximation_json(r.approximation);
  entry["line_conformance_mm"] = r.line_conformance_mm;
  json front = json::object();
  for (const auto& [key, field] : kFrontCounters) front[key] = rep.*field;
  entry["front"] = front;
  entry["chart"] = {{"kind", meshing::chart_kind(rep)}, {"annulus", rep.annulus_chart}};
  entry["error_bound"] = {{"max_error_mm", rep.error_bound_mm},
                          {"checked_error_mm", rep.error_mm},
                          {"refinements", rep.refinements},
                          {"holds", rep.error_note.empty()}};
  if (!rep.error_note.empty()) entry["error_bound"]["note"] = rep.error_note;
  entry["ms"] = rep.seconds * 1e3;
  return entry;
}

RegionSummary region_of(const SummaryReader& rd, const json& e, const std::string& w) {
  RegionSummary r;
  meshing::RegionMeshReport& rep = r.report;
  const json* id = rd.find(e, "id", w);
  if (id == nullptr || !id->is_number_integer() || id->get<std::int64_t>() < 0 ||
      id->get<std::int64_t>() > 1'000'000)
    fail(rd.src(), w + ".id", "must be a region id (an integer from 0)");
  rep.region = int(id->get<std::int64_t>());
  rep.name = rd.text(e, "name", w);
  r.role = rd.text(e, "role", w);
  rep.meshed = rd.flag(e, "meshed", w);
  rep.failure = rd.text(e, "failure", w);
  if (!rep.failure.empty()) {
    const std::string code = rd.text(e, "failure_code", w);
    rep.failure_code = code.empty() ? meshing::MeshFailure::internal : failure_code_of(code);
  }
  if (!rep.meshed) return r;
  if (const json* m = rd.find(e, "mode", w)) rep.plan.mode = mode_of(*m, rd.src(), w + ".mode");
  if (const json* sd = rd.find(e, "seed", w)) rep.plan.seed = seed_of(*sd, rd.src(), w + ".seed");
  rep.plan.target_edge_mm = rd.number(e, "target_edge_mm", w);
  rep.nodes = rd.count(e, "new_nodes", w);
  if (const json* q = rd.find(e, "quality", w)) r.quality = quality_of(rd, *q, w + ".quality");
  rep.triangles = r.quality.triangles;
  if (const json* a = rd.find(e, "approximation_error", w))
    r.approximation = approximation_of(rd, *a, w + ".approximation_error");
  r.line_conformance_mm = rd.number(e, "line_conformance_mm", w);
  if (const json* f = rd.find(e, "front", w)) {
    for (const auto& [key, field] : kFrontCounters) rep.*field = rd.count(*f, key, w + ".front");
  }
  // Recorded since the conformal chart: a summary without it reads as the scaled chart, cut open.
  if (const json* c = rd.find(e, "chart", w)) {
    const std::string kind = rd.text(*c, "kind", w + ".chart");
    if (kind != "conformal" && kind != "arc" && kind != "scaled")
      fail(rd.src(), w + ".chart.kind", fmt::format("'{}' is not conformal, arc or scaled", kind));
    rep.conformal_chart = kind == "conformal";
    rep.arc_chart = kind != "scaled";
    rep.annulus_chart = rd.flag(*c, "annulus", w + ".chart");
  }
  if (const json* b = rd.find(e, "error_bound", w)) {
    rep.error_bound_mm = rd.number(*b, "max_error_mm", w + ".error_bound");
    rep.error_mm = rd.number(*b, "checked_error_mm", w + ".error_bound");
    rep.refinements = rd.count(*b, "refinements", w + ".error_bound");
    rep.error_note = rd.text(*b, "note", w + ".error_bound");
  }
  rep.seconds = rd.number(e, "ms", w) / 1e3;
  return r;
}

MeshSummary summary_of(const json& s, const std::filesystem::path& src) {
  const SummaryReader rd(src);
  MeshSummary out;
  const json* regions = rd.find(s, "regions", "summary");
  if (regions == nullptr || !regions->is_array()) fail(src, "summary.regions", "must be an array of regions");
  if (regions->size() > MeshJob::kMaxPlans)
    fail(src, "summary.regions", fmt::format("more than {} regions", MeshJob::kMaxPlans));
  for (std::size_t i = 0; i < regions->size(); ++i) {
    out.regions.push_back(region_of(rd, (*regions)[i], fmt::format("summary.regions[{}]", i)));
  }
  const json* total = rd.find(s, "total", "summary");
  if (total == nullptr) fail(src, "summary", "missing key \"total\"");
  out.total_quality = quality_of(rd, *total, "summary.total");
  if (const json* a = rd.find(*total, "approximation_error", "summary.total"))
    out.total_approximation = approximation_of(rd, *a, "summary.total.approximation_error");
  out.total_line_conformance_mm = rd.number(*total, "line_conformance_mm", "summary.total");
  out.sample_spacing_mm = rd.number(s, "sample_spacing_mm", "summary", out.total_approximation.spacing_mm);
  if (const json* st = rd.find(s, "stages_ms", "summary")) {
    if (!st->is_object()) fail(src, "summary.stages_ms", "must be an object of stage -> ms");
    for (auto it = st->begin(); it != st->end(); ++it)
      out.stages_ms[it.key()] = rd.number(*st, it.key().c_str(), "summary.stages_ms");
  }
  if (const json* edits = rd.find(s, "edits", "summary")) {
    if (!edits->is_array()) fail(src, "summary.edits", "must be an array of edits");
    for (std::size_t i = 0; i < edits->size(); ++i) {
      const std::string w = fmt::format("summary.edits[{}]", i);
      const json& e = (*edits)[i];
      MeshEdit edit;
      const std::string kind = rd.text(e, "kind", w);
      if (kind == "remesh") {
        edit.kind = MeshEdit::Kind::remesh;
        edit.region = rd.text(e, "region", w);
        edit.plan = plan_of(member(e, "plan", src, w), src, w + ".plan");
      } else if (kind == "move") {
        edit.kind = MeshEdit::Kind::move;
        const json& node = member(e, "node", src, w);
        if (!node.is_number_integer() || node.get<std::int64_t>() < 0 ||
            node.get<std::int64_t>() > 100'000'000)
          fail(src, w + ".node", "must be a node id");
        edit.node = int(node.get<std::int64_t>());
        const json& to = member(e, "to", src, w);
        if (!to.is_array() || to.size() != 2 || !to[0].is_number() || !to[1].is_number() ||
            !std::isfinite(to[0].get<double>()) || !std::isfinite(to[1].get<double>()))
          fail(src, w + ".to", "must be [u, v], two finite numbers");
        edit.target = Vec2(to[0].get<double>(), to[1].get<double>());
      } else {
        fail(src, w + ".kind", "must be \"remesh\" or \"move\"");
      }
      out.edits.push_back(edit);
    }
  }
  if (const json* in = rd.find(s, "inputs", "summary")) {
    out.scan = fingerprint_of(rd, *in, "scan", "summary.inputs");
    out.lines = fingerprint_of(rd, *in, "lines", "summary.inputs");
  }
  if (const json* st = rd.find(s, "state", "summary")) {
    out.state_file = rd.text(*st, "file", "summary.state");
    if (out.state_file.find('/') != std::string::npos || out.state_file == "." || out.state_file == "..")
      fail(src, "summary.state.file", "must be a file name beside mesh.json");
    out.state = fingerprint_of(rd, s, "state", "summary");
  }
  return out;
}

}  // namespace

MeshJob parse_mesh_job(std::string_view text, const std::filesystem::path& src) {
  return job_of(parse_document(text, src), src);
}

MeshJob job_from_json(const nlohmann::json& job, const std::filesystem::path& src) {
  return job_of(json{{"job", job}}, src);
}

MeshSummary summary_from_json(const nlohmann::json& summary, const std::filesystem::path& src) {
  return summary_of(summary, src);
}

MeshDocument parse_mesh_document(std::string_view text, const std::filesystem::path& src) {
  const json doc = parse_document(text, src);
  MeshDocument d;
  d.job = job_of(doc, src);
  if (const auto it = doc.find("summary"); it != doc.end()) d.summary = summary_of(*it, src);
  return d;
}

json summary_to_json(const MeshSummary& s) {
  json regions = json::array();
  for (const RegionSummary& r : s.regions) regions.push_back(region_json(r));
  json total = quality_json(s.total_quality);
  total["approximation_error"] = approximation_json(s.total_approximation);
  total["line_conformance_mm"] = s.total_line_conformance_mm;
  json edits = json::array();
  for (const MeshEdit& e : s.edits) edits.push_back(edit_json(e));
  json out = {{"regions", regions},       {"total", total},
              {"stages_ms", s.stages_ms}, {"sample_spacing_mm", s.sample_spacing_mm},
              {"edits", edits},           {"inputs", {{"scan", fingerprint_json(s.scan)}}}};
  // A job with no lines has no lines file to fingerprint.
  if (!(s.lines == FileFingerprint{})) out["inputs"]["lines"] = fingerprint_json(s.lines);
  if (!s.state_file.empty()) {
    out["state"] = {{"file", s.state_file}, {"bytes", s.state.bytes}, {"xxh128", s.state.hash_hex()}};
  }
  return out;
}

std::string mesh_document_text(const MeshDocument& d) {
  const json doc = {{"format", kFormatName},
                    {"version", MeshJob::kFormatVersion},
                    {"job", json::parse(mesh_job_json(d.job))},
                    {"summary", summary_to_json(d.summary)}};
  return doc.dump(1) + "\n";
}

MeshSummary make_summary(const meshing::RegionMap& map, const std::vector<meshing::RegionMeshReport>& reports,
                         const meshing::MeshMeasures& measures) {
  MeshSummary s;
  for (const auto& rep : reports) {
    RegionSummary r;
    r.report = rep;
    r.role = map.regions.at(std::size_t(rep.region)).role_name();
    if (rep.meshed) {
      if (const auto it = measures.quality.find(rep.region); it != measures.quality.end())
        r.quality = it->second;
      if (const auto it = measures.approximation.find(rep.region); it != measures.approximation.end())
        r.approximation = it->second;
      if (const auto it = measures.line_conformance_mm.find(rep.region);
          it != measures.line_conformance_mm.end())
        r.line_conformance_mm = it->second;
    }
    s.regions.push_back(std::move(r));
  }
  s.total_quality = measures.total_quality;
  s.total_approximation = measures.total_approximation;
  s.total_line_conformance_mm = measures.total_line_conformance_mm;
  s.sample_spacing_mm = measures.spacing_mm;
  return s;
}

meshing::MeshMeasures MeshSummary::measures() const {
  meshing::MeshMeasures m;
  for (const RegionSummary& r : regions) {
    if (!r.report.meshed) continue;
    m.quality[r.report.region] = r.quality;
    m.approximation[r.report.region] = r.approximation;
    m.line_conformance_mm[r.report.region] = r.line_conformance_mm;
  }
  m.total_quality = total_quality;
  m.total_approximation = total_approximation;
  m.total_line_conformance_mm = total_line_conformance_mm;
  m.spacing_mm = sample_spacing_mm;
  return m;
}

}  // namespace scanmesh::formats

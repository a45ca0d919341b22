#include "scanmesh/export/mesh_state.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "scanmesh/base/byte_io.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/json_fields.hpp"
#include "scanmesh/base/section_file.hpp"
#include "scanmesh/export/mesh_document.hpp"

namespace scanmesh::formats {
namespace {

using json_fields::fail;
using json_fields::member;
using meshing::NodeOrigin;
using meshing::RegionMeshReport;
using nlohmann::json;

constexpr FileSignature kSignature = {0x89, 'S', 'M', 'S', 'T', 0x0D, 0x0A, 0x1A};
constexpr std::uint32_t kMaxHeaderBytes = 256u << 20;
constexpr std::size_t kNodeBytes = 6 * 8 + 2 * 4, kTriangleBytes = 4 * 4, kEdgeBytes = 4 * 4;
constexpr std::size_t kTriangleErrorBytes = 4 * 8 + 2 * 4;

// Every field of a report, so a restored mesher reports what the saved one did.
const std::array<std::pair<const char*, std::size_t RegionMeshReport::*>, 20> kCounts = {{
    {"nodes", &RegionMeshReport::nodes},
    {"triangles", &RegionMeshReport::triangles},
    {"steps", &RegionMeshReport::steps},
    {"chose_r", &RegionMeshReport::chose_r},
    {"chose_s", &RegionMeshReport::chose_s},
    {"r_not_built", &RegionMeshReport::r_not_built},
    {"r_died", &RegionMeshReport::r_died},
    {"r_too_close", &RegionMeshReport::r_too_close},
    {"r_over_tolerance", &RegionMeshReport::r_over_tolerance},
    {"r_captured", &RegionMeshReport::r_captured},
    {"r_lowered", &RegionMeshReport::r_lowered},
    {"r_planar", &RegionMeshReport::r_planar},
    {"s_forced", &RegionMeshReport::s_forced},
    {"front_joins", &RegionMeshReport::front_joins},
    {"max_front_parts", &RegionMeshReport::max_front_parts},
    {"flips", &RegionMeshReport::flips},
    {"smoothing_moves", &RegionMeshReport::smoothing_moves},
    {"refinements", &RegionMeshReport::refinements},
    {"region", nullptr},
    {"failure_code", nullptr},
}};
const std::array<std::pair<const char*, double RegionMeshReport::*>, 4> kReals = {{
    {"error_mm", &RegionMeshReport::error_mm},
    {"error_bound_mm", &RegionMeshReport::error_bound_mm},
    {"seconds", &RegionMeshReport::seconds},
    {"cleanup_seconds", &RegionMeshReport::cleanup_seconds},
}};

json plan_json(const meshing::RegionPlan& p) {
  return {{"mode", meshing::to_string(p.mode)}, {"seed", p.seed}, {"target_edge_mm", p.target_edge_mm}};
}

json report_json(const RegionMeshReport& r) {
  json j = {{"region", r.region},        {"name", r.name},       {"plan", plan_json(r.plan)},
            {"meshed", r.meshed},        {"failure", r.failure}, {"failure_code", int(r.failure_code)},
            {"error_note", r.error_note}};
  for (const auto& [key, field] : kCounts) {
    if (field != nullptr) j[key] = r.*field;
  }
  j["r_circumcentre"] = r.r_circumcentre;
  j["collapses"] = r.collapses;
  j["chart"] = {{"kind", meshing::chart_kind(r)}, {"annulus", r.annulus_chart}};
  for (const auto& [key, field] : kReals) j[key] = r.*field;
  return j;
}

// Reads a header value, or fails naming it.
std::uint64_t unsigned_of(const json& obj, const char* key, const std::filesystem::path& src,
                          const std::string& where, std::uint64_t max) {
  const json& v = member(obj, key, src, where);
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() >= 0))
    fail(src, where.empty() ? key : where + "." + key, "must be a non-negative integer");
  const auto n = v.get<std::uint64_t>();
  if (n > max)
    fail(src, where.empty() ? key : where + "." + key, fmt::format("{} is above the limit {}", n, max));
  return n;
}

double real_of(const json& obj, const char* key, const std::filesystem::path& src, const std::string& where) {
  const json& v = member(obj, key, src, where);
  if (!v.is_number()) fail(src, where.empty() ? key : where + "." + key, "must be a number");
  return v.get<double>();
}

std::string text_of(const json& obj, const char* key, const std::filesystem::path& src,
                    const std::string& where) {
  const json& v = member(obj, key, src, where);
  if (!v.is_string()) fail(src, where + "." + key, "must be a string");
  return v.get<std::string>();
}

meshing::RegionPlan plan_of(const json& p, const std::filesystem::path& src, const std::string& where) {
  meshing::RegionPlan plan;
  try {
    plan.mode = meshing::parse_construction_mode(text_of(p, "mode", src, where));
  } catch (const ArgumentError& e) {
    fail(src, where + ".mode", e.what());
  }
  plan.seed = unsigned_of(p, "seed", src, where, std::numeric_limits<std::uint64_t>::max());
  plan.target_edge_mm = real_of(p, "target_edge_mm", src, where);
  return plan;
}

RegionMeshReport report_of(const json& j, const std::filesystem::path& src, const std::string& where) {
  if (!j.is_object()) fail(src, where, "must be an object");
  RegionMeshReport r;
  r.region = int(unsigned_of(j, "region", src, where, 100'000'000));
  r.name = text_of(j, "name", src, where);
  r.plan = plan_of(member(j, "plan", src, where), src, where + ".plan");
  const json& meshed = member(j, "meshed", src, where);
  if (!meshed.is_boolean()) fail(src, where + ".meshed", "must be true or false");
  r.meshed = meshed.get<bool>();
  r.failure = text_of(j, "failure", src, where);
  r.failure_code = meshing::MeshFailure(
      unsigned_of(j, "failure_code", src, where, std::uint64_t(meshing::MeshFailure::over_budget)));
  r.error_note = text_of(j, "error_note", src, where);
  for (const auto& [key, field] : kCounts) {
    if (field != nullptr) r.*field = std::size_t(unsigned_of(j, key, src, where, std::uint64_t(1) << 62));
  }
  for (const auto& [key, field] : kReals) r.*field = real_of(j, key, src, where);
  // Counted since the Figure 5 rule's third outcome: states saved before it have none.
  if (j.contains("r_circumcentre")) {
    r.r_circumcentre = std::size_t(unsigned_of(j, "r_circumcentre", src, where, std::uint64_t(1) << 62));
  }
  // Counted since the clean-up collapses short edges: states saved before it have none.
  if (j.contains("collapses")) {
    r.collapses = std::size_t(unsigned_of(j, "collapses", src, where, std::uint64_t(1) << 62));
  }
  // Recorded since the conformal chart: states saved before it read as the scaled chart, cut open.
  if (j.contains("chart")) {
    const json& c = member(j, "chart", src, where);
    const std::string kind = text_of(c, "kind", src, where + ".chart");
    if (kind != "conformal" && kind != "arc" && kind != "scaled")
      fail(src, where + ".chart.kind", fmt::format("'{}' is not conformal, arc or scaled", kind));
    r.conformal_chart = kind == "conformal";
    r.arc_chart = kind != "scaled";
    const json& annulus = member(c, "annulus", src, where + ".chart");
    if (!annulus.is_boolean()) fail(src, where + ".chart.annulus", "must be true or false");
    r.annulus_chart = annulus.get<bool>();
  }
  return r;
}

json fingerprint_json(const FileFingerprint& f) { return {{"bytes", f.bytes}, {"xxh128", f.hash_hex()}}; }

FileFingerprint fingerprint_of(const json& j, const std::filesystem::path& src, const std::string& where) {
  FileFingerprint f;
  f.bytes = unsigned_of(j, "bytes", src, where, std::numeric_limits<std::uint64_t>::max());
  if (!f.set_hash_hex(text_of(j, "xxh128", src, where)))
    fail(src, where + ".xxh128", "must be 32 hex digits (the content's XXH3 128-bit hash)");
  return f;
}

// A cursor over one section's bytes that fails naming the section when it runs out.
class SectionCursor {
 public:
  SectionCursor(const FileSection& s, const std::filesystem::path& src) : s_(s), src_(src) {}
  const std::uint8_t* take(std::size_t n) {
    if (n > s_.data.size() - pos_)
      throw FileError(src_, fmt::format("section \"{}\" at offset {} ends early (needs {} bytes more at {})",
                                        s_.tag, s_.offset, n, pos_));
    const std::uint8_t* p = s_.data.data() + pos_;
    pos_ += n;
    return p;
  }
  std::uint32_t u32() { return detail::get_u32le(take(4)); }
  std::int32_t i32() { return detail::get_i32le(take(4)); }
  double f64() { return detail::get_f64le(take(8)); }
  std::size_t left() const { return s_.data.size() - pos_; }
  void expect_end() const {
    if (left() != 0)
      throw FileError(src_, fmt::format("section \"{}\" at offset {} holds {} bytes more than its counts say",
                                        s_.tag, s_.offset, left()));
  }

 private:
  const FileSection& s_;
  const std::filesystem::path& src_;
  std::size_t pos_ = 0;
};

}  // namespace

std::vector<std::uint8_t> encode_mesh_state(const MeshState& state) {
  const meshing::MesherSnapshot& snap = state.snapshot;
  const meshing::TriangleMesh& m = snap.mesh;
  m.validate("encode_mesh_state");
  json plans = json::array(), reports = json::array();
  for (const auto& p : snap.plans) plans.push_back(plan_json(p));
  for (const auto& r : snap.reports) reports.push_back(report_json(r));
  const json header = {
      {"n_angle", m.n_angle},
      {"n_height", m.n_height},
      {"nodes", m.node_count()},
      {"triangles", m.triangle_count()},
      {"edges", m.edges.size()},
      {"segments", m.segment_nodes.size()},
      {"endpoints", snap.boundary.endpoint_size_mm.size()},
      {"line_ids", state.line_ids},
      {"inputs", {{"scan", fingerprint_json(state.scan)}, {"lines", fingerprint_json(state.lines)}}},
      {"plans", plans},
      {"reports", reports},
      {"job", json::parse(mesh_job_json(state.job))},
      {"summary", summary_to_json(state.summary)},
      {"triangle_errors", state.triangle_errors.size()},
      {"sample_spacing_mm", state.sample_spacing_mm}};
  SectionWriter out(kSignature, MeshState::kFormatVersion, header.dump(),
                    m.node_count() * kNodeBytes + m.triangle_count() * kTriangleBytes);
  std::vector<std::uint8_t> buf;
  buf.reserve(m.node_count() * kNodeBytes);
  for (std::size_t i = 0; i < m.node_count(); ++i) {
    detail::put_f64le(buf, m.uv[i].x());
    detail::put_f64le(buf, m.uv[i].y());
    for (int k = 0; k < 3; ++k) detail::put_f64le(buf, m.xyz[i][k]);
    detail::put_f64le(buf, m.node_size_mm[i]);
    detail::put_i32le(buf, int(m.node_origin[i].kind));
    detail::put_i32le(buf, m.node_origin[i].id);
  }
  out.add("NODE", buf);
  buf.clear();
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    for (const int n : m.triangles[t]) detail::put_i32le(buf, n);
    detail::put_i32le(buf, m.triangle_region[t]);
  }
  out.add("TRIS", buf);
  buf.clear();
  for (const auto& e : m.edges) {
    for (const int v : {e.a, e.b, e.segment, e.line}) detail::put_i32le(buf, v);
  }
  out.add("EDGE", buf);
  buf.clear();
  for (std::size_t s = 0; s < m.segment_nodes.size(); ++s) {
    detail::put_i32le(buf, s < m.segment_line.size() ? m.segment_line[s] : -1);
    detail::put_u32le(buf, std::uint32_t(m.segment_nodes[s].size()));
    for (const int n : m.segment_nodes[s]) detail::put_i32le(buf, n);
  }
  out.add("CHAI", buf);
  buf.clear();
  for (const auto& sn : snap.boundary.segments) {
    detail::put_f64le(buf, sn.target_mm);  // binary: a segment no region meshes has no finite target
    detail::put_f64le(buf, sn.length_mm);
    detail::put_u32le(buf, std::uint32_t(sn.uv.size()));
    for (std::size_t i = 0; i < sn.uv.size(); ++i) {
      detail::put_f64le(buf, sn.uv[i].x());
      detail::put_f64le(buf, sn.uv[i].y());
      for (int k = 0; k < 3; ++k) detail::put_f64le(buf, sn.xyz[i][k]);
    }
  }
  out.add("BSEG", buf);
  buf.clear();
  for (const double h : snap.boundary.endpoint_size_mm) detail::put_f64le(buf, h);
  out.add("BEND", buf);
  buf.clear();
  for (const auto& e : state.triangle_errors) {
    for (const double v : {e.to_surface_max, e.to_surface_sum2, e.to_mesh_max, e.to_mesh_sum2})
      detail::put_f64le(buf, v);
    detail::put_u32le(buf, e.to_surface_n);
    detail::put_u32le(buf, e.to_mesh_n);
  }
  out.add("TERR", buf);
  return out.finish();
}

MeshState decode_mesh_state(std::span<const std::uint8_t> bytes, const std::filesystem::path& src) {
  SectionReader in(bytes, src);
  const std::uint32_t versions[] = {MeshState::kFormatVersion};
  in.open(kSignature, "a mesh.state file", versions);
  const std::string_view text = in.header(kMaxHeaderBytes);
  const json h = json::parse(text.begin(), text.end(), nullptr, false);
  if (h.is_discarded() || !h.is_object()) throw FileError(src, "header is not a JSON object");
  MeshState state;
  meshing::MesherSnapshot& snap = state.snapshot;
  meshing::TriangleMesh& m = snap.mesh;
  m.n_angle = int(unsigned_of(h, "n_angle", src, "", ScanGrid::kMaxSize));
  m.n_height = int(unsigned_of(h, "n_height", src, "", ScanGrid::kMaxSize));
  const std::size_t nodes = unsigned_of(h, "nodes", src, "", MeshState::kMaxNodes);
  const std::size_t triangles = unsigned_of(h, "triangles", src, "", MeshState::kMaxTriangles);
  const std::size_t edges = unsigned_of(h, "edges", src, "", 3 * MeshState::kMaxTriangles);
  const std::size_t segments = unsigned_of(h, "segments", src, "", MeshState::kMaxNodes);
  const std::size_t endpoints = unsigned_of(h, "endpoints", src, "", MeshState::kMaxNodes);
  const std::size_t errors = unsigned_of(h, "triangle_errors", src, "", MeshState::kMaxTriangles);
  state.sample_spacing_mm = real_of(h, "sample_spacing_mm", src, "");
  // The counts must fit what the file holds before anything is allocated for them.
  if (nodes * kNodeBytes + triangles * kTriangleBytes + edges * kEdgeBytes + segments * 28 + endpoints * 8 +
          errors * kTriangleErrorBytes >
      in.remaining()) {
    throw FileError(src,
                    fmt::format("truncated: the header's {} nodes, {} triangles and {} edges need more than "
                                "the {} bytes after it",
                                nodes, triangles, edges, in.remaining()));
  }
  const json& line_ids = member(h, "line_ids", src, "");
  if (!line_ids.is_array()) fail(src, "line_ids", "must be an array of strings");
  for (const json& id : line_ids) {
    if (!id.is_string()) fail(src, "line_ids", "must be an array of strings");
    state.line_ids.push_back(id.get<std::string>());
  }
  state.job = job_from_json(member(h, "job", src, ""), src);
  state.summary = summary_from_json(member(h, "summary", src, ""), src);
  const json& inputs = member(h, "inputs", src, "");
  state.scan = fingerprint_of(member(inputs, "scan", src, "inputs"), src, "inputs.scan");
  state.lines = fingerprint_of(member(inputs, "lines", src, "inputs"), src, "inputs.lines");
  const json& plans = member(h, "plans", src, "");
  const json& reports = member(h, "reports", src, "");
  if (!plans.is_array() || !reports.is_array() || plans.size() != reports.size())
    fail(src, "plans", "plans and reports must be arrays of the same length");
  for (std::size_t r = 0; r < plans.size(); ++r) {
    snap.plans.push_back(plan_of(plans[r], src, fmt::format("plans[{}]", r)));
    snap.reports.push_back(report_of(reports[r], src, fmt::format("reports[{}]", r)));
  }
  snap.boundary.segments.resize(segments);

  auto next = [&](const char* tag) {
    FileSection s = in.next_section();
    if (s.tag != tag)
      throw FileError(src,
                      fmt::format("section \"{}\" at offset {} where \"{}\" belongs", s.tag, s.offset, tag));
    return s;
  };
  auto exact = [&](const FileSection& s, std::size_t want) {
    if (s.data.size() != want)
      throw FileError(src, fmt::format("section \"{}\" holds {} bytes; the header's counts need {}", s.tag,
                                       s.data.size(), want));
  };
  {
    const FileSection s = next("NODE");
    exact(s, nodes * kNodeBytes);
    SectionCursor c(s, src);
    m.uv.resize(nodes);
    m.xyz.resize(nodes);
    m.node_size_mm.resize(nodes);
    m.node_origin.resize(nodes);
    for (std::size_t i = 0; i < nodes; ++i) {
      m.uv[i].x() = c.f64();
      m.uv[i].y() = c.f64();
      for (int k = 0; k < 3; ++k) m.xyz[i][k] = c.f64();
      m.node_size_mm[i] = c.f64();
      const std::int32_t kind = c.i32();
      if (kind < 0 || kind > int(NodeOrigin::Kind::interior))
        throw FileError(src, fmt::format("node {} has origin kind {}", i, kind));
      m.node_origin[i] = {NodeOrigin::Kind(kind), c.i32()};
    }
  }
  {
    const FileSection s = next("TRIS");
    exact(s, triangles * kTriangleBytes);
    SectionCursor c(s, src);
    m.triangles.resize(triangles);
    m.triangle_region.resize(triangles);
    for (std::size_t t = 0; t < triangles; ++t) {
      for (int& n : m.triangles[t]) n = c.i32();
      m.triangle_region[t] = c.i32();
    }
  }
  {
    const FileSection s = next("EDGE");
    exact(s, edges * kEdgeBytes);
    SectionCursor c(s, src);
    m.edges.resize(edges);
    for (auto& e : m.edges) {
      e.a = c.i32();
      e.b = c.i32();
      e.segment = c.i32();
      e.line = c.i32();
    }
  }
  {
    const FileSection s = next("CHAI");
    SectionCursor c(s, src);
    m.segment_nodes.resize(segments);
    m.segment_line.resize(segments);
    for (std::size_t k = 0; k < segments; ++k) {
      m.segment_line[k] = c.i32();
      const std::uint32_t n = c.u32();
      if (std::size_t(n) * 4 > c.left())
        throw FileError(src,
                        fmt::format("segment {} claims {} nodes, more than section \"CHAI\" holds", k, n));
      m.segment_nodes[k].resize(n);
      for (int& id : m.segment_nodes[k]) id = c.i32();
    }
    c.expect_end();
  }
  {
    const FileSection s = next("BSEG");
    SectionCursor c(s, src);
    for (std::size_t k = 0; k < segments; ++k) {
      meshing::SegmentNodes& sn = snap.boundary.segments[k];
      sn.target_mm = c.f64();
      sn.length_mm = c.f64();
      const std::uint32_t n = c.u32();
      if (std::size_t(n) * 40 > c.left())
        throw FileError(
            src, fmt::format("boundary segment {} claims {} nodes, more than section \"BSEG\" holds", k, n));
      sn.uv.resize(n);
      sn.xyz.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        sn.uv[i].x() = c.f64();
        sn.uv[i].y() = c.f64();
        for (int d = 0; d < 3; ++d) sn.xyz[i][d] = c.f64();
      }
    }
    c.expect_end();
  }
  {
    const FileSection s = next("BEND");
    exact(s, endpoints * 8);
    SectionCursor c(s, src);
    snap.boundary.endpoint_size_mm.resize(endpoints);
    for (double& v : snap.boundary.endpoint_size_mm) v = c.f64();
  }
  {
    const FileSection s = next("TERR");
    exact(s, errors * kTriangleErrorBytes);
    SectionCursor c(s, src);
    state.triangle_errors.resize(errors);
    for (auto& e : state.triangle_errors) {
      e.to_surface_max = c.f64();
      e.to_surface_sum2 = c.f64();
      e.to_mesh_max = c.f64();
      e.to_mesh_sum2 = c.f64();
      e.to_surface_n = c.u32();
      e.to_mesh_n = c.u32();
    }
  }
  for (;;) {
    const FileSection s = in.next_section();
    if (s.tag == "END ") break;
    if (!s.optional())
      throw FileError(src, fmt::format("unknown required section \"{}\" at offset {}", s.tag, s.offset));
  }
  in.expect_end();
  try {
    m.validate("mesh.state");
  } catch (const ArgumentError& e) {
    throw FileError(src, e.what());
  }
  return state;
}

MeshState load_mesh_state(const std::filesystem::path& path) {
  return decode_mesh_state(read_file_bytes(path, MeshState::kMaxFileBytes), path);
}

}  // namespace scanmesh::formats

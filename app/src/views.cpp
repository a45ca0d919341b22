#include "scanmesh/app/views.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace scanmesh::app {
namespace {

using meshing::Diagnostic;
using meshing::RegionMap;
using nlohmann::json;

json files_json(const MeshFiles& f) {
  json views = json::array();
  for (const auto& v : f.views) views.push_back(v.string());
  return {{"folder", f.dir.string()},        {"document", f.document.string()},
          {"state", f.state.string()},       {"obj", f.obj.string()},
          {"material", f.material.string()}, {"texture", f.texture.string()},
          {"ply", f.ply.string()},           {"glb", f.glb.string()},
          {"picture", f.picture.string()},   {"views", views}};
}

}  // namespace

json to_json(const ScanInfo& i) {
  const auto& m = i.metadata;
  json j = {{"file", i.file.string()},
            {"format", i.format == GridFormat::scan ? "scan" : "echo"},
            {"n_angle", i.n_angle},
            {"n_height", i.n_height},
            {"angle_origin_rad", m.angle_origin_rad},
            {"angle_step_rad", m.angle_step_rad},
            {"height_origin_mm", m.height_origin_mm},
            {"height_step_mm", m.height_step_mm},
            {"height_top_mm", i.height_top_mm},
            {"units", m.units},
            {"device_id", m.device_id},
            {"calibration_id", m.calibration_id},
            {"capture_time", m.capture_time},
            {"notes", m.notes},
            {"valid_share", i.valid_share}};
  j["radius_min_mm"] = i.radius_min_mm ? json(*i.radius_min_mm) : json(nullptr);
  j["radius_max_mm"] = i.radius_max_mm ? json(*i.radius_max_mm) : json(nullptr);
  return j;
}

json to_json(const ConvertResult& r) { return {{"output", r.output.string()}, {"not_kept", r.losses}}; }

json to_json(const IdealScanResult& r) {
  return {{"output", r.output.string()}, {"lines", r.lines.string()},    {"n_angle", r.n_angle},
          {"n_height", r.n_height},      {"valid_share", r.valid_share}, {"not_kept", r.losses}};
}

json to_json(const std::vector<sim::FigureInfo>& figures) {
  json j = json::array();
  for (const auto& f : figures) j.push_back({{"name", f.name}, {"description", f.description}});
  return j;
}

json to_json(const RegionsResult& r) {
  const RegionMap& m = *r.map;
  json regions = json::array(), segments = json::array(), endpoints = json::array(), diags = json::array();
  for (const auto& reg : m.regions) {
    json cycles = json::array();
    for (const auto& b : reg.boundaries) {
      json uses = json::array();
      for (const auto& u : b.uses) uses.push_back({{"segment", u.segment}, {"forward", u.forward}});
      cycles.push_back({{"kind", meshing::to_string(b.kind)}, {"uses", uses}});
    }
    regions.push_back({{"id", reg.id},
                       {"name", reg.name},
                       {"role", to_string(reg.role)},
                       {"void", reg.is_void},
                       {"target_edge_mm", reg.target_edge_mm},
                       {"max_error_mm", reg.max_error_mm},
                       {"seed", reg.seed},
                       {"area_mm2", reg.area_mm2},
                       {"boundary_length_mm", reg.boundary_length_mm},
                       {"cells", reg.cells},
                       {"boundaries", cycles},
                       {"internal_segments", reg.internal_segments},
                       {"warnings", m.diagnostics_of(reg.id)}});
  }
  for (std::size_t s = 0; s < m.segments.size(); ++s) {
    const auto& seg = m.segments[s];
    json ids = json::array();
    for (int l : seg.lines) ids.push_back(r.lines->lines[std::size_t(l)].id);
    json pts = json::array();
    for (const auto& p : seg.points) pts.push_back({p.x(), p.y()});
    segments.push_back({{"id", s},
                        {"kind", meshing::to_string(seg.kind)},
                        {"lines", ids},
                        {"start", seg.start},
                        {"end", seg.end},
                        {"left_region", seg.left_region},
                        {"right_region", seg.right_region},
                        {"length_mm", seg.length_mm},
                        {"points", pts}});
  }
  for (const auto& e : m.endpoints)
    endpoints.push_back({{"uv", {e.uv.x(), e.uv.y()}}, {"segments", e.segments}});
  for (const auto& d : m.diagnostics) {
    diags.push_back({{"severity", d.severity == Diagnostic::Severity::error ? "error" : "warning"},
                     {"code", meshing::to_string(d.code)},
                     {"message", d.message},
                     {"regions", d.regions},
                     {"segments", d.segments}});
  }
  return {{"regions", regions}, {"segments", segments}, {"endpoints", endpoints}, {"diagnostics", diags}};
}

json to_json(const MeshResult& r) {
  json j = {{"files", files_json(r.files)},
            {"regions", r.regions},
            {"lines", r.lines},
            {"nodes", r.nodes},
            {"triangles", r.triangles},
            {"failed_regions", r.failed},
            {"summary", formats::summary_to_json(r.summary)}};
  if (!r.rebuilt_note.empty()) j["rebuilt"] = r.rebuilt_note;
  json diags = json::array();
  for (const auto& d : r.diagnostics) {
    diags.push_back({{"severity", d.severity == meshing::Diagnostic::Severity::error ? "error" : "warning"},
                     {"code", meshing::to_string(d.code)},
                     {"message", d.message}});
  }
  j["diagnostics"] = diags;
  return j;
}

json to_json(const RemeshResult& r) {
  json j = to_json(r.mesh);
  j["remeshed"] = {{"region", r.region},
                   {"mode", meshing::to_string(r.plan.mode)},
                   {"seed", r.plan.seed},
                   {"target_edge_mm", r.plan.target_edge_mm}};
  return j;
}

json to_json(const ReportResult& r) { return formats::summary_to_json(r.document.summary); }

json to_json(const ExportResult& r) {
  json written = json::array();
  for (const auto& f : r.written) written.push_back(f.string());
  json j = {{"file", r.file.string()},  {"written", written},   {"nodes", r.nodes},
            {"triangles", r.triangles}, {"regions", r.regions}, {"line_chains", r.line_chains},
            {"failures", r.failures}};
  if (!r.rebuilt_note.empty()) j["rebuilt"] = r.rebuilt_note;  // as a remesh's view gives it
  return j;
}

json to_json(const drivers::AxisStatus& a) {
  return {{"position", a.position},
          {"counts", a.counts},
          {"homed", a.homed},
          {"moving", a.moving},
          {"homing", a.homing},
          {"in_position", a.in_position},
          {"at_home_switch", a.at_home_switch},
          {"at_end_limit", a.at_end_limit},
          {"stalled", a.stalled},
          {"fault", a.fault},
          {"fault_code", int(a.fault_code)}};
}

json to_json(const ScannerStatus& s) {
  const auto& id = s.motion_identity;
  const auto& h = s.head;
  return {
      {"state", to_string(s.state)},
      {"simulated", s.simulated},
      {"motion",
       {{"uri", s.motion_uri},
        {"vendor_id", id.vendor_id},
        {"model", id.model},
        {"firmware_version", id.firmware_version},
        {"protocol_version", id.protocol_version},
        {"serial", id.serial},
        {"trigger_counter", s.trigger_counter}}},
      {"machine",
       {{"estop", s.machine.estop},
        {"door_open", s.machine.door_open},
        {"watchdog_tripped", s.machine.watchdog_tripped},
        {"laser_permit", s.machine.laser_permit},
        {"laser_enable", s.machine.laser_enable}}},
      {"turntable", to_json(s.turntable)},
      {"carriage", to_json(s.carriage)},
      {"head",
       {{"uri", s.head_uri},
        {"model", s.head_identity.model},
        {"serial", s.head_identity.serial},
        {"firmware", {s.head_identity.firmware_major, s.head_identity.firmware_minor}},
        {"sensor", {s.head_identity.sensor_width, s.head_identity.sensor_height}},
        {"streaming", (h.flags & head::DeviceStatus::streaming) != 0},
        {"laser_emitting", s.laser_emitting()},
        {"exposure_us", h.exposure_us},
        {"frames_sent", h.frames_sent},
        {"frames_dropped", h.frames_dropped},
        {"triggers_seen", h.triggers_seen},
        {"unavailable", s.head_unavailable.empty() ? json(nullptr) : json(s.head_unavailable)},
        {"unavailable_fault", s.head_unavailable.empty() ? json(nullptr) : json(to_string(s.head_fault))}}}};
}

json to_json(const DeviceCheck& c) {
  return {{"motion_uri", c.motion_uri},   {"motion_serial", c.motion_serial}, {"head_uri", c.head_uri},
          {"head_serial", c.head_serial}, {"triggers", c.triggers},           {"ms", c.ms}};
}

json to_json(const DemoResult& d) {
  return {{"devices", to_json(d.devices)},
          {"calibration",
           {{"file", d.calibration_file.string()},
            {"run", d.calibration.frames > 0 ? to_json(d.calibration) : json()}}},
          {"scan",
           {{"file", d.scan.string()},
            {"echo", d.echo.string()},
            {"n_angle", d.n_angle},
            {"n_height", d.n_height},
            {"valid_share", d.valid_share},
            {"not_in_echo", d.echo_losses},
            {"capture", to_json(d.scan_result)}}},
          {"last_frame_to_mesh_ms", d.last_frame_to_mesh_ms},
          {"lines", {{"file", d.lines.string()}, {"count", d.line_count}}},
          {"pictures",
           {{"preview", d.preview.string()},
            {"lines", d.lines_picture.string()},
            {"regions", d.regions_picture.string()}}},
          {"mesh", to_json(d.mesh)}};
}

nlohmann::json to_json(const PeaksResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t y = 0; y < r.peaks.size(); ++y) {
    const acquisition::RowPeak& p = r.peaks[y];
    nlohmann::json row = {
        {"y", y}, {"status", acquisition::to_string(p.status)}, {"peak", p.peak}, {"width", p.width}};
    if (p.status == acquisition::PeakStatus::found) row["x"] = std::round(double(p.x) * 1e4) / 1e4;
    rows.push_back(std::move(row));
  }
  const acquisition::PeakCounts& c = r.counts;
  return {{"image", r.image.string()},
          {"off", r.off.empty() ? nlohmann::json() : nlohmann::json(r.off.string())},
          {"overlay", r.overlay.empty() ? nlohmann::json() : nlohmann::json(r.overlay.string())},
          {"width", r.width},
          {"height", r.height},
          {"channel", r.channel},
          {"estimator", acquisition::to_string(r.estimator)},
          {"counts",
           {{"found", c.found},
            {"weak", c.weak},
            {"wide", c.wide},
            {"saturated", c.saturated},
            {"double", c.double_peak}}},
          {"rows", std::move(rows)}};
}

namespace {

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

/// The camera stage's report, as `calibrate intrinsics` and `calibrate all` show it.
nlohmann::json intrinsics_json(const acquisition::IntrinsicsReport& rep) {
  nlohmann::json views = nlohmann::json::array();
  for (const acquisition::ViewReport& v : rep.views)
    views.push_back({{"name", v.name},
                     {"used", v.used},
                     {"rms_px", finite_or_null(v.rms_px)},
                     {"problem", v.problem.empty() ? nlohmann::json() : nlohmann::json(v.problem)}});
  nlohmann::json camera;
  if (rep.verdict != acquisition::Verdict::failed) {
    const acquisition::CameraIntrinsics& k = rep.camera;
    camera = {{"width", k.width},
              {"height", k.height},
              {"fx", k.fx},
              {"fy", k.fy},
              {"cx", k.cx},
              {"cy", k.cy},
              {"distortion",
               {{"k1", k.distortion[0]},
                {"k2", k.distortion[1]},
                {"p1", k.distortion[2]},
                {"p2", k.distortion[3]},
                {"k3", k.distortion[4]}}},
              {"std_px",
               {{"fx", rep.std_px[0]}, {"fy", rep.std_px[1]}, {"cx", rep.std_px[2]}, {"cy", rep.std_px[3]}}}};
  }
  return {{"stage", "intrinsics"},
          {"pattern",
           {{"cols", rep.pattern.cols}, {"rows", rep.pattern.rows}, {"square_mm", rep.pattern.square_mm}}},
          {"verdict", acquisition::to_string(rep.verdict)},
          {"reasons", rep.reasons},
          {"rms_px", finite_or_null(rep.rms_px)},
          {"views_used", rep.views_used},
          {"coverage", rep.coverage},
          {"camera", camera},
          {"views", views}};
}

nlohmann::json stage_json(const acquisition::StageReport& r) {
  return {{"stage", r.stage},
          {"verdict", acquisition::to_string(r.verdict)},
          {"reasons", r.reasons},
          {"residual_mm", finite_or_null(r.residual_mm)},
          {"views_used", r.views_used},
          {"views", r.views},
          {"view_problems", r.view_problems}};
}

nlohmann::json path_or_null(const std::filesystem::path& p) {
  return p.empty() ? nlohmann::json() : nlohmann::json(p.string());
}

}  // namespace

nlohmann::json to_json(const IntrinsicsResult& r) {
  nlohmann::json j = intrinsics_json(r.report);
  j["images"] = r.images.string();
  j["output"] = path_or_null(r.output);
  j["picture"] = path_or_null(r.picture);
  return j;
}

nlohmann::json to_json(const ScannerCalibrationResult& r) {
  nlohmann::json stages = nlohmann::json::array();
  if (r.kept.empty()) stages.push_back(intrinsics_json(r.camera));
  for (const auto* s : {&r.carriage, &r.turntable, &r.laser})
    if (!s->stage.empty()) stages.push_back(stage_json(*s));
  nlohmann::json pictures = nlohmann::json::array();
  for (const auto& p : r.pictures) pictures.push_back(p.string());
  return {{"device", r.device},
          {"verdict", acquisition::to_string(r.verdict)},
          {"stages", stages},
          {"kept", r.kept},
          {"base", path_or_null(r.base)},
          {"frames", r.frames},
          {"output", path_or_null(r.output)},
          {"pictures", pictures}};
}

nlohmann::json to_json(const ValidationResult& r) {
  json refs = json::array();
  for (const ReferenceReport& ref : r.references)
    refs.push_back({{"name", ref.name},
                    {"certified_radius_mm", ref.certified_mm},
                    {"fitted_radius_mm", ref.fit.fitted_radius_mm},
                    {"centre_mm", {ref.fit.centre_x_mm, ref.fit.centre_y_mm, ref.fit.centre_z_mm}},
                    {"rms_mm", ref.fit.rms_mm},
                    {"max_mm", ref.fit.max_mm},
                    {"cells", ref.fit.cells},
                    {"verdict", acquisition::to_string(ref.verdict)},
                    {"reason", ref.reason},
                    {"scan", ref.scan.string()}});
  return {{"references", refs},
          {"verdict", acquisition::to_string(r.verdict)},
          {"device", r.device},
          {"calibration", r.calibration}};
}

nlohmann::json to_json(const ScanResult& r) {
  const acquisition::GridReport& g = r.grid;
  json turns = json::array();
  for (const TurnTiming& t : r.turns)
    turns.push_back({{"pass", t.pass + 1},
                     {"kind", t.laser ? "profiles" : "texture"},
                     {"frames", t.frames},
                     {"degrees_per_s", t.degrees_per_s},
                     {"exposure_span_s", t.exposure_span_s},
                     {"wall_s", t.wall_s}});
  return {{"output", r.output.string()},
          {"n_angle", r.plan.n_angle},
          {"n_height", r.plan.n_height},
          {"height_origin_mm", r.plan.height_origin_mm},
          {"height_step_mm", r.plan.height_step_mm},
          {"carriage_passes_mm", r.plan.carriage_mm},
          {"frames", r.frames},
          {"rows_found", r.rows_found},
          {"capture_s", r.capture_s},
          {"grid_ms", r.build_ms},
          {"save_ms", r.save_ms},
          {"valid_cells", g.valid_cells},
          {"void_cells", g.void_cells},
          {"filled_cells", g.filled_cells},
          {"large_voids", g.large_voids},
          {"largest_void_cells", g.largest_void},
          {"notes", g.notes},
          {"retakes", r.retakes},
          {"retake_reasons", r.retake_reasons},
          {"resumed_profiles", r.resumed_profiles},
          {"resumed_views", r.resumed_views},
          {"device", r.device},
          {"calibration", r.calibration},
          {"camera_frame_rate", r.frame_rate},
          {"colour_texture", r.colour_texture ? nlohmann::json(*r.colour_texture) : nlohmann::json()},
          {"turns", turns}};
}

}  // namespace scanmesh::app

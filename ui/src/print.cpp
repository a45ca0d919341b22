// Printers of results several verbs show.
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <ostream>

#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

using meshing::Diagnostic;
using meshing::RegionMap;

std::size_t boundary_segments(const meshing::Region& r) {
  std::size_t n = 0;
  for (const auto& b : r.boundaries) n += b.uses.size();
  return n;
}

double stage(const formats::MeshSummary& s, const char* name) {
  const auto it = s.stages_ms.find(name);
  return it == s.stages_ms.end() ? 0.0 : it->second;
}

}  // namespace

void print_region_table(std::ostream& out, const RegionMap& m) {
  out << fmt::format("{:>3}  {:<20} {:<9} {:>10} {:>11} {:>8} {:>8} {:>8}\n", "id", "name", "role",
                     "area mm2", "boundary mm", "segments", "internal", "warnings");
  for (const auto& r : m.regions) {
    out << fmt::format("{:>3}  {:<20} {:<9} {:>10.1f} {:>11.1f} {:>8} {:>8} {:>8}\n", r.id, r.name,
                       r.role_name(), r.area_mm2, r.boundary_length_mm, boundary_segments(r),
                       r.internal_segments.size(), m.diagnostics_of(r.id));
  }
  out << fmt::format("{} regions, {} segments, {} endpoints\n", m.regions.size(), m.segments.size(),
                     m.endpoints.size());
  for (const auto& d : m.diagnostics) {
    out << (d.severity == Diagnostic::Severity::error ? "error: " : "warning: ") << d.message << " ["
        << meshing::to_string(d.code) << "]\n";
  }
}

void print_mesh_table(std::ostream& out, const formats::MeshSummary& s) {
  out << fmt::format(
      "{:>3}  {:<18} {:<8} {:>6} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6} {:>9} {:>7} {:>7} {:>7} {:>7}\n", "id",
      "region", "mode", "edge", "nodes", "tris", "gamma", ">0.9", "min ang", "conf", "hausdorff", "rms m-s",
      "rms s-m", "line", "ms");
  auto row_end = [](const meshing::ApproximationError& e, double line) {
    return fmt::format("{:>9.3f} {:>7.3f} {:>7.3f} {:>7.3f}", e.hausdorff_mm, e.mesh_to_surface_rms_mm,
                       e.surface_to_mesh_rms_mm, line);
  };
  for (const formats::RegionSummary& r : s.regions) {
    const meshing::RegionMeshReport& rep = r.report;
    if (!rep.meshed) {
      if (!rep.failure.empty())
        out << fmt::format("{:>3}  {:<18} not meshed: {}\n", rep.region, rep.name, rep.failure);
      continue;
    }
    const meshing::QualitySummary& q = r.quality;
    out << fmt::format(
        "{:>3}  {:<18} {:<8} {:>6.1f} {:>7} {:>7} {:>6.3f} {:>5.0f}% {:>7.1f} {:>5.0f}% {} {:>7.1f}\n",
        rep.region, rep.name, meshing::to_string(rep.plan.mode), rep.plan.target_edge_mm, q.nodes,
        q.triangles, q.gamma_mean, 100 * q.share_gamma_above_0_9, q.min_angle_deg, 100 * q.edge_conformance,
        row_end(r.approximation, r.line_conformance_mm), rep.seconds * 1e3);
  }
  const auto& q = s.total_quality;
  out << fmt::format("     {:<18} {:<8} {:>6} {:>7} {:>7} {:>6.3f} {:>5.0f}% {:>7.1f} {:>5.0f}% {}\n",
                     "whole mesh", "", "", q.nodes, q.triangles, q.gamma_mean, 100 * q.share_gamma_above_0_9,
                     q.min_angle_deg, 100 * q.edge_conformance,
                     row_end(s.total_approximation, s.total_line_conformance_mm));
  out << fmt::format(
      "(distances in mm: hausdorff two-sided max, rms mesh->surface and surface->mesh, line "
      "conformance; sampled every {:.2f} mm)\n",
      s.sample_spacing_mm);
  if (q.triangles > 0) {
    out << fmt::format(
        "angles under {:g} degrees: {} triangle{}, {} of them in a line's or boundary's corner that narrow\n",
        meshing::kSmallAngle_deg, q.small_angle_triangles, q.small_angle_triangles == 1 ? "" : "s",
        q.small_angle_at_corners);
  }
  std::size_t refined = 0, held = 0, checked = 0;
  for (const formats::RegionSummary& r : s.regions) {
    const auto& rep = r.report;
    if (!rep.meshed || !(rep.error_bound_mm > 0)) continue;
    ++checked;
    refined += rep.refinements > 0;
    held += rep.error_note.empty();
  }
  if (checked > 0) {
    // Counted by the mesh each region keeps: a region whose refined rounds came out worse keeps its
    // unrefined mesh, and its note says how many rounds were tried.
    out << fmt::format("error bounds: {} of {} regions hold their max_error_mm; {} {} a refined mesh\n", held,
                       checked, refined, refined == 1 ? "keeps" : "keep");
  }
  for (const formats::RegionSummary& r : s.regions) {
    if (r.report.meshed && !r.report.error_note.empty()) out << fmt::format("  {}\n", r.report.error_note);
  }
}

void print_mesh_result(std::ostream& out, const app::MeshResult& r) {
  const formats::MeshSummary& s = r.summary;
  if (!r.rebuilt_note.empty()) out << "note: " << r.rebuilt_note << "\n";
  // The regions by role, so "3 regions" with one to mesh and two voids does not read as three meshes.
  std::map<std::string, std::size_t> roles;
  for (const formats::RegionSummary& region : s.regions) ++roles[region.role];
  std::string kinds;
  for (const auto& [role, count] : roles) {
    kinds += fmt::format("{}{} {}", kinds.empty() ? "" : ", ", count,
                         role == "mesh"   ? "to mesh"
                         : count == 1     ? role
                         : role == "hole" ? "holes"
                                          : role + "s");
  }
  out << fmt::format("[1/3] {} region{} ({}) from {} line{} ({:.0f} ms)\n", r.regions,
                     r.regions == 1 ? "" : "s", kinds, r.lines, r.lines == 1 ? "" : "s",
                     stage(s, "load") + stage(s, "regions"));
  for (const auto& d : r.diagnostics) {
    out << (d.severity == meshing::Diagnostic::Severity::error ? "      error: " : "      warning: ")
        << d.message << " [" << meshing::to_string(d.code) << "]\n";
  }
  out << fmt::format("[2/3] meshed in {} mode: {} nodes, {} triangles ({:.0f} ms)\n", to_string(r.job.mode),
                     r.nodes, r.triangles, stage(s, "mesh") + stage(s, "restore"));
  out << fmt::format(
      "[3/3] wrote the mesh, its summary, its quality picture and {} views ({:.0f} ms; measured in {:.0f} "
      "ms)\n\n",
      r.files.views.size(), stage(s, "write"), stage(s, "measure"));
  print_mesh_table(out, s);
}

}  // namespace scanmesh::ui

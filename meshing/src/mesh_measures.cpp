#include "scanmesh/meshing/mesh_measures.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace scanmesh::meshing {

double measure_spacing(const std::vector<RegionMeshReport>& reports) {
  double smallest = std::numeric_limits<double>::infinity();
  for (const auto& rep : reports) {
    if (rep.meshed && rep.plan.target_edge_mm > 0) smallest = std::min(smallest, rep.plan.target_edge_mm);
  }
  return spacing_for_smallest_edge(smallest);
}

double spacing_for_smallest_edge(double smallest_target_mm) {
  return std::isfinite(smallest_target_mm) ? std::min(smallest_target_mm / 4, kCoarsestSpacing_mm) : 1.0;
}

MeshMeasures measure_mesh(const RegionMesher& m, Progress* progress) {
  MeshMeasures r;
  r.spacing_mm = measure_spacing(m.reports());
  std::vector<TriangleError> per_triangle;
  const auto approximation =
      approximation_error_by_region(m.mesh(), m.surface(), r.spacing_mm, progress, &per_triangle);
  const TriangleMesh& mesh = m.mesh();
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    r.triangle_errors[mesh.triangle_region[t]].push_back(per_triangle[t]);
  }
  for (const auto& rep : m.reports()) {
    if (!rep.meshed) continue;
    check_progress(progress);
    r.quality[rep.region] = measure_quality(m.mesh(), rep.region);
    const auto it = approximation.regions.find(rep.region);
    r.approximation[rep.region] = it == approximation.regions.end() ? ApproximationError{} : it->second;
    r.line_conformance_mm[rep.region] =
        line_conformance_mm(m.mesh(), m.map(), m.surface(), r.spacing_mm, rep.region);
  }
  r.total_quality = measure_quality(m.mesh());
  r.total_approximation = approximation.total;
  r.total_line_conformance_mm = line_conformance_mm(m.mesh(), m.map(), m.surface(), r.spacing_mm);
  return r;
}

MeshMeasures update_measures(const RegionMesher& m, MeshMeasures r, const MeshChange& change,
                             Progress* progress) {
  const TriangleMesh& mesh = m.mesh();
  const double spacing = measure_spacing(m.reports());
  auto remeshed = [&](int region) {
    return std::find(change.remeshed_regions.begin(), change.remeshed_regions.end(), region) !=
           change.remeshed_regions.end();
  };
  std::vector<std::size_t> region_triangles(m.map().regions.size(), 0);
  for (const int region : mesh.triangle_region) ++region_triangles[std::size_t(region)];
  // The cached samples must hold every region that was not meshed again, triangle for triangle.
  bool fits = !r.triangle_errors.empty() && spacing == r.spacing_mm;
  for (std::size_t region = 0; fits && region < region_triangles.size(); ++region) {
    if (remeshed(int(region))) continue;
    const auto it = r.triangle_errors.find(int(region));
    const std::size_t have = it == r.triangle_errors.end() ? 0 : it->second.size();
    fits = have == region_triangles[region];
  }
  if (!fits || approximation_samples(mesh, -1, spacing) > kMaxApproximationSamples)
    return measure_mesh(m, progress);

  // The triangles that changed: those of remeshed regions and those at a moved node. Their nodes are dirty:
  // a triangle at a dirty node has a changed triangle around it, so its samples are taken again too.
  std::vector<char> dirty(mesh.node_count(), 0), moved(mesh.node_count(), 0);
  for (const int n : change.moved_nodes) {
    if (n >= 0 && std::size_t(n) < moved.size()) moved[std::size_t(n)] = 1;
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    if (!remeshed(mesh.triangle_region[t]) && !moved[std::size_t(tri[0])] && !moved[std::size_t(tri[1])] &&
        !moved[std::size_t(tri[2])])
      continue;
    for (const int n : tri) dirty[std::size_t(n)] = 1;
  }
  std::map<int, std::vector<std::size_t>> by_region;  // each region's triangles in mesh order
  std::vector<std::size_t> again;
  std::vector<char> region_changed(m.map().regions.size(), 0);
  for (const int region : change.remeshed_regions) region_changed.at(std::size_t(region)) = 1;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int region = mesh.triangle_region[t];
    by_region[region].push_back(t);
    const auto& tri = mesh.triangles[t];
    if (remeshed(region) || dirty[std::size_t(tri[0])] || dirty[std::size_t(tri[1])] ||
        dirty[std::size_t(tri[2])]) {
      again.push_back(t);
      region_changed[std::size_t(region)] = 1;
    }
  }
  if (progress != nullptr) progress->advance(0.1, fmt::format("{} triangles", again.size()));
  const std::vector<TriangleError> fresh = triangle_error_samples(mesh, m.surface(), again, spacing);
  std::vector<const TriangleError*> fresh_of(mesh.triangles.size(), nullptr);
  for (std::size_t i = 0; i < again.size(); ++i) fresh_of[again[i]] = &fresh[i];
  if (progress != nullptr) progress->advance(0.8);
  for (std::size_t region = 0; region < region_changed.size(); ++region) {
    if (!region_changed[region]) continue;
    const int id = int(region);
    const RegionMeshReport& rep = m.reports().at(region);
    const std::vector<std::size_t>& tris = by_region[id];
    if (!rep.meshed || tris.empty()) {
      r.quality.erase(id);
      r.approximation.erase(id);
      r.line_conformance_mm.erase(id);
      r.triangle_errors.erase(id);
      continue;
    }
    std::vector<TriangleError>& errors = r.triangle_errors[id];
    if (errors.size() != tris.size()) errors.assign(tris.size(), {});
    for (std::size_t k = 0; k < tris.size(); ++k) {
      if (fresh_of[tris[k]] != nullptr) errors[k] = *fresh_of[tris[k]];
    }
    r.quality[id] = measure_quality(mesh, id);
    r.approximation[id] = aggregate(errors, spacing);
    r.line_conformance_mm[id] = line_conformance_mm(mesh, m.map(), m.surface(), spacing, id);
  }
  std::vector<ApproximationError> parts;
  r.total_line_conformance_mm = 0;
  for (const auto& [region, e] : r.approximation) parts.push_back(e);
  for (const auto& [region, d] : r.line_conformance_mm) {
    r.total_line_conformance_mm = std::max(r.total_line_conformance_mm, d);
  }
  r.total_approximation = combine(parts);
  r.total_approximation.spacing_mm = spacing;
  r.total_quality = measure_quality(mesh);
  if (progress != nullptr) progress->advance(1.0);
  return r;
}

}  // namespace scanmesh::meshing

#include "scanmesh/meshing/quality.hpp"

#include <fmt/format.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>

#include "scanmesh/base/error.hpp"

namespace scanmesh::meshing {

double triangle_gamma(const Vec3& a, const Vec3& b, const Vec3& c) {
  // r_in = A / s and r_circ = la lb lc / (4 A), so gamma = 8 A^2 / (s la lb lc) = 4 |cross|^2 /
  // (perimeter la lb lc): no square root of a difference, and exactly 0 when the cross product is.
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  const double cross2 = (b - a).cross(c - a).squaredNorm();
  const double denominator = (la + lb + lc) * la * lb * lc;
  if (!(denominator > 0.0) || !(cross2 > 0.0)) return 0.0;
  const double gamma = 4.0 * cross2 / denominator;
  return std::isfinite(gamma) ? std::clamp(gamma, 0.0, 1.0) : 0.0;
}

std::array<double, 3> triangle_angles_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  // atan2(|cross|, dot) is accurate for angles near 0 and 180 degrees, where acos is not; the third angle
  // is the remainder so that the sum is 180 also for degenerate input.
  auto angle = [](const Vec3& at, const Vec3& p, const Vec3& q) {
    const Vec3 e1 = p - at, e2 = q - at;
    return std::atan2(e1.cross(e2).norm(), e1.dot(e2)) * (180.0 / std::numbers::pi);
  };
  const double alpha = angle(a, b, c), beta = angle(b, c, a);
  return {alpha, beta, std::max(0.0, 180.0 - alpha - beta)};
}

namespace {

QualitySummary summarize(const TriangleMesh& mesh, const std::vector<int>& ids) {
  QualitySummary q;
  if (ids.empty()) return q;
  std::vector<int> nodes;
  std::vector<std::pair<int, int>> edges;
  nodes.reserve(ids.size() * 3);
  edges.reserve(ids.size() * 3);
  // The mesh's segment edges (lines and region boundaries), sorted, for the corners of small angles.
  std::vector<std::pair<int, int>> on_segment;
  for (const auto& chain : mesh.segment_nodes) {
    for (std::size_t i = 0; i + 1 < chain.size(); ++i)
      on_segment.emplace_back(std::minmax(chain[i], chain[i + 1]));
  }
  std::sort(on_segment.begin(), on_segment.end());
  const auto segment_edge = [&](int a, int b) {
    return std::binary_search(on_segment.begin(), on_segment.end(), std::pair<int, int>(std::minmax(a, b)));
  };
  double gamma_sum = 0.0;
  std::size_t good = 0;
  q.gamma_min = 1.0;
  q.min_angle_deg = 180.0;
  q.max_angle_deg = 0.0;
  for (const int t : ids) {
    const auto& tri = mesh.triangles[std::size_t(t)];
    const Vec3 &a = mesh.xyz[std::size_t(tri[0])], &b = mesh.xyz[std::size_t(tri[1])],
               &c = mesh.xyz[std::size_t(tri[2])];
    const double gamma = triangle_gamma(a, b, c);
    gamma_sum += gamma;
    q.gamma_min = std::min(q.gamma_min, gamma);
    if (gamma > 0.9) ++good;
    const std::array<double, 3> angles = triangle_angles_deg(a, b, c);  // at tri[0], tri[1], tri[2]
    for (const double angle : angles) {
      q.min_angle_deg = std::min(q.min_angle_deg, angle);
      q.max_angle_deg = std::max(q.max_angle_deg, angle);
    }
    const std::size_t narrow = std::size_t(std::min_element(angles.begin(), angles.end()) - angles.begin());
    if (angles[narrow] < kSmallAngle_deg) {
      ++q.small_angle_triangles;
      const int at = tri[narrow], next = tri[(narrow + 1) % 3], previous = tri[(narrow + 2) % 3];
      if (segment_edge(at, next) && segment_edge(at, previous)) ++q.small_angle_at_corners;
    }
    for (std::size_t k = 0; k < 3; ++k) {
      nodes.push_back(tri[k]);
      edges.push_back(std::minmax(tri[k], tri[(k + 1) % 3]));
    }
  }
  std::sort(nodes.begin(), nodes.end());
  nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());

  std::size_t conforming = 0;
  for (const auto& [a, b] : edges) {
    const double length = (mesh.xyz[std::size_t(a)] - mesh.xyz[std::size_t(b)]).norm();
    const double h = 0.5 * (mesh.node_size_mm[std::size_t(a)] + mesh.node_size_mm[std::size_t(b)]);
    if (length >= h / std::numbers::sqrt2 && length <= std::numbers::sqrt2 * h) ++conforming;
  }
  q.nodes = nodes.size();
  q.triangles = ids.size();
  q.edges = edges.size();
  q.gamma_mean = gamma_sum / double(ids.size());
  q.share_gamma_above_0_9 = double(good) / double(ids.size());
  q.edge_conformance = edges.empty() ? 0.0 : double(conforming) / double(edges.size());
  return q;
}

}  // namespace

QualitySummary measure_quality(const TriangleMesh& mesh, int region) {
  mesh.validate("measure_quality");
  std::vector<int> ids;
  if (region < 0) {
    ids.resize(mesh.triangles.size());
    for (std::size_t t = 0; t < ids.size(); ++t) ids[t] = int(t);
  } else {
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (mesh.triangle_region[t] == region) ids.push_back(int(t));
    }
  }
  return measure_quality(mesh, ids);
}

QualitySummary measure_quality(const TriangleMesh& mesh, const std::vector<int>& triangle_ids) {
  mesh.validate("measure_quality");
  std::vector<int> ids = triangle_ids;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (const int t : ids) {
    if (t < 0 || std::size_t(t) >= mesh.triangles.size()) {
      throw ArgumentError(fmt::format("measure_quality: triangle id {} is out of range, the mesh has {}", t,
                                      mesh.triangles.size()));
    }
  }
  return summarize(mesh, ids);
}

}  // namespace scanmesh::meshing

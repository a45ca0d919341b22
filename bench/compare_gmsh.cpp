// gmsh 4.8 as a peer: the region's boundary polygon meshed in the chart's plane, nodes mapped to the surface.
#include <gmsh.h>

#include <fmt/format.h>
#include <chrono>
#include <exception>
#include <unordered_map>

#include "compare_peers.hpp"

namespace scanmesh::bench {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// gmsh keeps one global state: initialize it once for the whole run, quietly.
void ensure_gmsh() {
  static const bool done = [] {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    return true;
  }();
  (void)done;
}

}  // namespace

PeerResult gmsh_mesh(const RegionInput& in, int algorithm) {
  ensure_gmsh();
  PeerResult out;
  const auto t_setup = Clock::now();
  try {
    gmsh::clear();
    gmsh::model::add("region");
    gmsh::option::setNumber("Mesh.Algorithm", algorithm);
    // The size comes from the callback alone (the metric-scaled target everywhere); points, curvature and
    // boundary extension would only blur it.
    gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
    gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
    gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 0);
    std::vector<int> point(in.uv.size(), -1);
    auto point_of = [&](int n) {
      if (point[std::size_t(n)] < 0) {
        const Vec2& p = in.uv[std::size_t(n)];
        point[std::size_t(n)] = gmsh::model::geo::addPoint(p.x(), p.y(), 0.0, in.size_uv(p.x(), p.y()));
      }
      return point[std::size_t(n)];
    };
    std::vector<int> all_lines;
    auto chain = [&](const std::vector<int>& nodes, bool closed) {
      std::vector<int> tags;
      const std::size_t n = nodes.size();
      for (std::size_t i = 0; i + (closed ? 0 : 1) < n; ++i) {
        tags.push_back(gmsh::model::geo::addLine(point_of(nodes[i]), point_of(nodes[(i + 1) % n])));
      }
      all_lines.insert(all_lines.end(), tags.begin(), tags.end());
      return tags;
    };
    std::vector<int> wires;
    for (const auto& loop : in.loops) wires.push_back(gmsh::model::geo::addCurveLoop(chain(loop, true)));
    const int surface = gmsh::model::geo::addPlaneSurface(wires);
    std::vector<int> inner;
    for (const auto& line : in.lines) {
      const auto tags = chain(line, false);
      inner.insert(inner.end(), tags.begin(), tags.end());
    }
    // One mesh edge per line: the boundary nodes are exactly ours, none added.
    for (int tag : all_lines) gmsh::model::geo::mesh::setTransfiniteCurve(tag, 2);
    gmsh::model::geo::synchronize();
    if (!inner.empty()) gmsh::model::mesh::embed(1, inner, 2, surface);
    gmsh::model::mesh::setSizeCallback(
        [&in](int, int, double x, double y, double) { return in.size_uv(x, y); });
    out.setup_seconds = since(t_setup);

    const auto t_mesh = Clock::now();
    gmsh::model::mesh::generate(2);
    out.seconds = since(t_mesh);

    std::vector<std::size_t> tags;
    std::vector<double> coord, param;
    gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
    std::vector<std::size_t> elem_tags, elem_nodes;
    gmsh::model::mesh::getElementsByType(2, elem_tags, elem_nodes);
    gmsh::model::mesh::removeSizeCallback();
    // Nodes inside a curve: gmsh split a boundary edge after all (none expected with 2-node curves).
    std::vector<std::size_t> curve_tags;
    std::vector<double> curve_coord, curve_param;
    gmsh::model::mesh::getNodes(curve_tags, curve_coord, curve_param, 1, -1, false, false);

    const detail::BoundaryLookup lookup(in);
    std::unordered_map<std::size_t, int> index_of;
    std::vector<Vec2> uv;
    std::vector<Vec3> xyz;
    std::vector<int> boundary;
    std::size_t unplaced = 0;
    for (std::size_t i = 0; i < tags.size(); ++i) {
      const Vec2 p(coord[3 * i], coord[3 * i + 1]);
      const int b = lookup.find(p.x(), p.y());
      std::optional<Vec3> q =
          b >= 0 ? std::optional<Vec3>(in.xyz[std::size_t(b)]) : in.surface->position(p.x(), p.y());
      if (!q) {
        ++unplaced;  // a node over a void: no surface point to put it on
        continue;
      }
      index_of[tags[i]] = int(uv.size());
      uv.push_back(p);
      xyz.push_back(*q);
      boundary.push_back(b);
    }
    std::vector<std::array<int, 3>> triangles;
    for (std::size_t e = 0; e + 2 < elem_nodes.size(); e += 3) {
      std::array<int, 3> t{};
      bool ok = true;
      for (std::size_t k = 0; k < 3; ++k) {
        auto it = index_of.find(elem_nodes[e + k]);
        ok = ok && it != index_of.end();
        if (ok) t[k] = it->second;
      }
      if (ok) triangles.push_back(t);
    }
    std::size_t added = 0;
    for (int b : boundary) added += b < 0 ? 0 : 1;
    added = in.uv.size() - added;  // boundary nodes gmsh did not keep (should be 0 with 2-node curves)
    if (added > 0) out.note += fmt::format("{} boundary nodes missing; ", added);
    if (!curve_tags.empty()) out.note += fmt::format("{} nodes added on the boundary; ", curve_tags.size());
    if (unplaced > 0) out.note += fmt::format("{} nodes over void dropped; ", unplaced);
    if (triangles.empty()) {
      out.failure = "gmsh made no triangles";
    } else {
      out.mesh = detail::region_mesh(in, uv, xyz, boundary, std::move(triangles));
    }
  } catch (const std::exception& e) {
    out.failure = fmt::format("gmsh failed: {}", e.what());
  } catch (...) {
    std::string last;
    gmsh::logger::getLastError(last);
    out.failure = fmt::format("gmsh failed: {}", last.empty() ? "unknown error" : last);
  }
  return out;
}

}  // namespace scanmesh::bench

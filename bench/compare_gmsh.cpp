// gmsh 4.8 as a peer: the region's boundary polygon meshed in the chart's plane, nodes mapped to the surface;
// and on the scan surface itself, as a discrete surface gmsh reparametrizes.
#include <gmsh.h>

#include <fmt/format.h>
#include <array>
#include <chrono>
#include <cmath>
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

// gmsh's triangles (its node tags, three per triangle) as the caller's node indices; a triangle with a node
// `index_of` does not hold is left out.
std::vector<std::array<int, 3>> triangles_of(const std::vector<std::size_t>& elem_nodes,
                                             const std::unordered_map<std::size_t, int>& index_of) {
  std::vector<std::array<int, 3>> triangles;
  for (std::size_t e = 0; e + 2 < elem_nodes.size(); e += 3) {
    std::array<int, 3> t{};
    bool ok = true;
    for (std::size_t k = 0; k < 3 && ok; ++k) {
      auto it = index_of.find(elem_nodes[e + k]);
      ok = it != index_of.end();
      if (ok) t[k] = it->second;
    }
    if (ok) triangles.push_back(t);
  }
  return triangles;
}

// Runs one gmsh peer, turning what gmsh throws (or leaves in its logger) into the result's failure.
template <typename Body>
void guarded(PeerResult& out, const char* who, Body body) {
  try {
    body();
  } catch (const std::exception& e) {
    out.failure = fmt::format("{} failed: {}", who, e.what());
  } catch (...) {
    std::string last;
    gmsh::logger::getLastError(last);
    out.failure = fmt::format("{} failed: {}", who, last.empty() ? "unknown error" : last);
  }
}

}  // namespace

namespace {

// The background view BAMG meshes to: the surface's metric in index space, M = I / h^2 with I the first
// fundamental form (mm^2 per index unit^2) and h the size in mm a mesher on the surface gets
// (RegionInput::surface_size_mm), so that an edge d of index space has length 1 in M exactly when its 3D
// length is h. Given on triangles over the size table's box, at most about 20,000 of them; where the
// surface has no point (a void), the isotropic size_uv stands in.
int metric_view(const RegionInput& in) {
  const int stride = std::max(1, int(std::ceil(std::sqrt(double(in.table_w) * in.table_h / 10'000.0))));
  const int nu = std::max(1, (in.table_w - 1 + stride - 1) / stride);
  const int nv = std::max(1, (in.table_h - 1 + stride - 1) / stride);
  auto metric = [&](double u, double v) {
    std::array<double, 9> m{};
    m[8] = 1.0;
    const auto t = in.surface->tangents(u, v);
    const double h = in.surface_size_mm(u, v);
    if (t && h > 0) {
      m[0] = t->du.dot(t->du) / (h * h);
      m[1] = m[3] = t->du.dot(t->dv) / (h * h);
      m[4] = t->dv.dot(t->dv) / (h * h);
    } else {
      const double s = in.size_uv(u, v);
      m[0] = m[4] = 1.0 / (s * s);
    }
    return m;
  };
  std::vector<double> data;
  data.reserve(std::size_t(nu) * std::size_t(nv) * 2 * 36);
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const double u0 = in.min_u + i * stride, v0 = in.min_v + j * stride;
      const std::array<Vec2, 4> c{Vec2(u0, v0), Vec2(u0 + stride, v0), Vec2(u0 + stride, v0 + stride),
                                  Vec2(u0, v0 + stride)};
      for (const std::array<int, 3>& tri : {std::array{0, 1, 2}, std::array{0, 2, 3}}) {
        for (int k : tri) data.push_back(c[std::size_t(k)].x());
        for (int k : tri) data.push_back(c[std::size_t(k)].y());
        for (int k = 0; k < 3; ++k) data.push_back(0.0);
        for (int k : tri) {
          const auto m = metric(c[std::size_t(k)].x(), c[std::size_t(k)].y());
          data.insert(data.end(), m.begin(), m.end());
        }
      }
    }
  }
  const int view = gmsh::view::add("metric");
  gmsh::view::addListData(view, "TT", 2 * nu * nv, data);
  return view;
}

}  // namespace

PeerResult gmsh_mesh(const RegionInput& in, int algorithm) {
  ensure_gmsh();
  PeerResult out;
  const auto t_setup = Clock::now();
  const bool bamg = algorithm == kBamg;
  guarded(out, "gmsh", [&] {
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
    int field = -1;
    if (bamg) {
      // BAMG's anisotropic size: a metric tensor view as the background mesh (gmsh's tutorial 17), with
      // the anisotropy gmsh allows raised from its default of 100 to 1000 as the tutorial does.
      field = gmsh::model::mesh::field::add("PostView");
      gmsh::model::mesh::field::setNumber(field, "ViewTag", metric_view(in));
      gmsh::model::mesh::field::setAsBackgroundMesh(field);
      gmsh::option::setNumber("Mesh.AnisoMax", 1000);
    } else {
      gmsh::model::mesh::setSizeCallback(
          [&in](int, int, double x, double y, double) { return in.size_uv(x, y); });
    }
    out.setup_seconds = since(t_setup);

    const auto t_mesh = Clock::now();
    gmsh::model::mesh::generate(2);
    out.seconds = since(t_mesh);

    std::vector<std::size_t> tags;
    std::vector<double> coord, param;
    gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
    std::vector<std::size_t> elem_tags, elem_nodes;
    gmsh::model::mesh::getElementsByType(2, elem_tags, elem_nodes);
    if (bamg) {
      std::vector<int> views;
      gmsh::view::getTags(views);
      for (const int v : views) gmsh::view::remove(v);
      gmsh::option::setNumber("Mesh.AnisoMax", 100);
    } else {
      gmsh::model::mesh::removeSizeCallback();
    }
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
    std::vector<std::array<int, 3>> triangles = triangles_of(elem_nodes, index_of);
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
  });
  return out;
}

}  // namespace scanmesh::bench

namespace scanmesh::bench {

PeerResult gmsh_surface_mesh(const RegionInput& in, int algorithm) {
  ensure_gmsh();
  PeerResult out;
  if (!in.lines.empty()) {
    out.failure = "the region has internal lines, which a discrete surface would need splitting along";
    return out;
  }
  const auto t_setup = Clock::now();
  const detail::GridTriangulation fine = detail::grid_triangulation(in);
  // gmsh node tags: fine node k is tag k + 1.
  std::vector<std::size_t> tag_of_boundary(in.uv.size(), 0);
  for (std::size_t k = 0; k < fine.xyz.size(); ++k) {
    if (fine.boundary[k] >= 0) tag_of_boundary[std::size_t(fine.boundary[k])] = k + 1;
  }
  for (std::size_t b = 0; b < in.uv.size(); ++b) {
    if (tag_of_boundary[b] == 0) {
      out.failure = fmt::format("boundary node {} is not in the grid mesh", b);
      return out;
    }
  }
  auto coords = [&](const std::vector<std::size_t>& tags) {
    std::vector<double> c;
    for (const std::size_t t : tags) {
      const Vec3& p = fine.xyz[t - 1];
      c.insert(c.end(), {p.x(), p.y(), p.z()});
    }
    return c;
  };
  guarded(out, "gmsh on the surface", [&] {
    gmsh::clear();
    gmsh::model::add("surface");
    // One closed discrete curve per boundary loop, its first node a discrete point, carrying our nodes and
    // edges; then the discrete surface they bound, carrying the grid points and the grid triangles.
    std::vector<int> curves;
    std::size_t element = 1;
    for (std::size_t l = 0; l < in.loops.size(); ++l) {
      const auto& loop = in.loops[l];
      const int tag = int(l) + 1;
      const std::vector<std::size_t> first{tag_of_boundary[std::size_t(loop.front())]};
      gmsh::model::addDiscreteEntity(0, tag);
      gmsh::model::mesh::addNodes(0, tag, first, coords(first));
      gmsh::model::addDiscreteEntity(1, tag, {tag, tag});
      std::vector<std::size_t> inner, lines, line_nodes;
      for (std::size_t i = 0; i < loop.size(); ++i) {
        const std::size_t a = tag_of_boundary[std::size_t(loop[i])];
        const std::size_t b = tag_of_boundary[std::size_t(loop[(i + 1) % loop.size()])];
        if (i > 0) inner.push_back(a);
        lines.push_back(element++);
        line_nodes.insert(line_nodes.end(), {a, b});
      }
      gmsh::model::mesh::addNodes(1, tag, inner, coords(inner));
      gmsh::model::mesh::addElementsByType(tag, 1, lines, line_nodes);
      curves.push_back(tag);
    }
    gmsh::model::addDiscreteEntity(2, 1, curves);
    std::vector<std::size_t> grid, triangles, triangle_nodes;
    for (std::size_t k = 0; k < fine.xyz.size(); ++k) {
      if (fine.boundary[k] < 0) grid.push_back(k + 1);
    }
    for (const auto& t : fine.triangles) {
      triangles.push_back(element++);
      for (const int n : t) triangle_nodes.push_back(std::size_t(n) + 1);
    }
    gmsh::model::mesh::addNodes(2, 1, grid, coords(grid));
    gmsh::model::mesh::addElementsByType(1, 2, triangles, triangle_nodes);
    // The model's size, which caps every mesh size, is only recomputed by a synchronize.
    gmsh::model::geo::synchronize();
    gmsh::option::setNumber("Mesh.Algorithm", algorithm);
    gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
    gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
    gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 0);
    gmsh::option::setNumber("Mesh.MeshOnlyEmpty", 1);  // the curves keep our nodes
    gmsh::option::setNumber("Mesh.Renumber", 0);       // and their tags
    // Its best input: the product's own first size rule from the curvature and the error bound, in mm on
    // the surface (RegionInput::surface_size_mm), looked up where gmsh asks.
    const double period = in.n_angle;
    const double ref_u = in.min_u + 0.5 * in.table_w;
    gmsh::model::mesh::setSizeCallback([&in, period, ref_u](int, int, double x, double y, double z) {
      Vec2 p = in.surface->parameter_of(Vec3(x, y, z));
      p.x() += std::round((ref_u - p.x()) / period) * period;
      return in.surface_size_mm(p.x(), p.y());
    });
    out.setup_seconds = since(t_setup);

    // gmsh's own reparametrization of the discrete surface is part of meshing it.
    const auto t_mesh = Clock::now();
    gmsh::model::mesh::createGeometry({{2, 1}});
    const double reparametrize = since(t_mesh);
    gmsh::model::mesh::generate(2);
    out.seconds = since(t_mesh);
    gmsh::model::mesh::removeSizeCallback();

    std::vector<std::size_t> tags;
    std::vector<double> coord, param;
    gmsh::model::mesh::getNodes(tags, coord, param, -1, -1, false, false);
    std::vector<std::size_t> elem_tags, elem_nodes;
    gmsh::model::mesh::getElementsByType(2, elem_tags, elem_nodes, 1);
    std::unordered_map<std::size_t, int> index_of;
    std::vector<Vec2> uv;
    std::vector<Vec3> xyz;
    std::vector<int> boundary;
    std::size_t moved = 0;
    for (std::size_t i = 0; i < tags.size(); ++i) {
      const Vec3 q(coord[3 * i], coord[3 * i + 1], coord[3 * i + 2]);
      const std::size_t t = tags[i];
      const int b = t >= 1 && t <= fine.xyz.size() ? fine.boundary[t - 1] : -1;
      if (b >= 0 && (q - in.xyz[std::size_t(b)]).norm() > 1e-9) ++moved;
      Vec2 p = b >= 0 ? in.uv[std::size_t(b)] : in.surface->parameter_of(q);
      p.x() += std::round((ref_u - p.x()) / period) * period;
      index_of[t] = int(uv.size());
      uv.push_back(p);
      xyz.push_back(b >= 0 ? in.xyz[std::size_t(b)] : q);
      boundary.push_back(b);
    }
    std::vector<std::array<int, 3>> result = triangles_of(elem_nodes, index_of);
    std::vector<bool> used(uv.size(), false);
    for (const auto& t : result) {
      for (const int n : t) used[std::size_t(n)] = true;
    }
    std::size_t kept = 0;
    for (std::size_t n = 0; n < uv.size(); ++n) kept += used[n] && boundary[n] >= 0 ? 1 : 0;
    if (kept != in.uv.size()) out.note += fmt::format("{} boundary nodes not used; ", in.uv.size() - kept);
    if (moved > 0) out.note += fmt::format("{} boundary nodes moved; ", moved);
    out.note += fmt::format("grid mesh of {} grid points, reparametrized in {:.1f} ms; ", fine.grid_points,
                            reparametrize * 1e3);
    if (result.empty()) {
      out.failure = "gmsh made no triangles on the surface";
    } else {
      // Only the nodes the triangles use: the grid points of the discrete surface are gone after meshing,
      // but anything gmsh left unused must not count as a mesh node.
      std::vector<int> renumber(uv.size(), -1);
      std::vector<Vec2> uv2;
      std::vector<Vec3> xyz2;
      std::vector<int> b2;
      for (std::size_t n = 0; n < uv.size(); ++n) {
        if (!used[n]) continue;
        renumber[n] = int(uv2.size());
        uv2.push_back(uv[n]);
        xyz2.push_back(xyz[n]);
        b2.push_back(boundary[n]);
      }
      for (auto& t : result) {
        for (int& n : t) n = renumber[std::size_t(n)];
      }
      out.mesh = detail::region_mesh(in, uv2, xyz2, b2, std::move(result));
    }
  });
  // Back to gmsh's defaults for the plane peer, which shares gmsh's one global state.
  gmsh::option::setNumber("Mesh.MeshOnlyEmpty", 0);
  gmsh::option::setNumber("Mesh.Renumber", 1);
  return out;
}

}  // namespace scanmesh::bench

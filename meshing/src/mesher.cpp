#include "scanmesh/meshing/mesher.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>
#include <numeric>
#include <random>
#include <thread>
#include <unordered_map>

#include "front.hpp"
#include "mesher_state.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"
#include "scanmesh/meshing/mesh_edit.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "size_field.hpp"

namespace scanmesh::meshing {

const char* to_string(ConstructionMode mode) noexcept {
  return mode == ConstructionMode::planar ? "2d" : "rotative";
}

ConstructionMode parse_construction_mode(std::string_view text) {
  if (text == "2d") return ConstructionMode::planar;
  if (text == "rotative") return ConstructionMode::rotative;
  throw ArgumentError(fmt::format("unknown construction mode '{}': expected 2d or rotative", text));
}

const char* chart_kind(const RegionMeshReport& report) noexcept {
  if (report.conformal_chart) return "conformal";
  return report.arc_chart ? "arc" : "scaled";
}

const char* to_string(MeshFailure failure) noexcept {
  switch (failure) {
    case MeshFailure::none:
      return "none";
    case MeshFailure::boundary_without_nodes:
      return "boundary_without_nodes";
    case MeshFailure::no_boundary:
      return "no_boundary";
    case MeshFailure::boundary_collapses:
      return "boundary_collapses";
    case MeshFailure::nodes_coincide:
      return "nodes_coincide";
    case MeshFailure::boundary_crosses_itself:
      return "boundary_crosses_itself";
    case MeshFailure::boundary_edge_lost:
      return "boundary_edge_lost";
    case MeshFailure::boundary_edge_repeated:
      return "boundary_edge_repeated";
    case MeshFailure::boundary_open:
      return "boundary_open";
    case MeshFailure::step_limit:
      return "step_limit";
    case MeshFailure::over_budget:
      return "over_budget";
    case MeshFailure::internal:
      return "internal";
  }
  return "internal";
}

RegionPlan default_plan(const Region& region, const MesherOptions& options) {
  return {options.mode, splitmix(region.seed ^ splitmix(options.seed)), region.target_edge_mm};
}

// Every region, on the machine's cores: the regions share only their boundary nodes, which are fixed
// before any is meshed, so each is meshed alone. The one thing that couples them is the triangle budget,
// which the regions spend in id order. So each is first meshed seeing the whole budget, with what it asked
// of it recorded; then the budget is replayed in id order, and from the first region the order would
// have refused or held to less, the regions are meshed again one by one as the order has it. The mesh is
// therefore the one the regions meshed one by one in id order give, bit for bit, whatever the threads.
void RegionMesher::State::mesh_all_regions() {
  const std::size_t n = map->regions.size();
  parts.assign(n, {});
  demand.assign(n, {});
  flat_grids.assign(n, nullptr);
  flat_known.assign(n, 0);
  if (!samples) samples = std::make_unique<SampleCache>(*surface, map->n_angle, map->n_height);
  if (options.threads == 1) {
    for (std::size_t r = 0; r < n; ++r) {
      if (progress != nullptr) {
        progress->advance(double(r) / double(n),
                          fmt::format("region '{}' ({} of {})", map->regions[r].name, r + 1, n));
      }
      mesh_region(int(r));
    }
    if (progress != nullptr) progress->advance(1.0);
    return;
  }
  // Largest first (by the triangles the target edge asks for), so one large region does not end the run
  // alone on one core.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  auto cost = [&](std::size_t r) {
    const Region& reg = map->regions[r];
    const double t = plans[r].target_edge_mm;
    return reg.meshed() ? reg.area_mm2 / (t * t) : 0.0;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost(a) > cost(b); });
  // Each thread reads the scan through its own cache of samples (the cache fills as it is read).
  const std::thread::id caller = std::this_thread::get_id();
  std::mutex caches_mutex;
  std::map<std::thread::id, std::unique_ptr<SampleCache>> caches;
  auto cache_here = [&]() -> const SampleCache* {
    if (std::this_thread::get_id() == caller) return samples.get();
    const std::lock_guard lock(caches_mutex);
    auto& c = caches[std::this_thread::get_id()];
    if (!c) c = std::make_unique<SampleCache>(*surface, map->n_angle, map->n_height);
    return c.get();
  };
  // Each region is reported as it is done, from the thread that meshed it, in the order they finish.
  std::mutex done_mutex;
  std::size_t done = 0;
  std::vector<std::function<void()>> tasks;
  tasks.reserve(n);
  for (const std::size_t r : order) {
    tasks.emplace_back([&, r] {
      if (progress != nullptr && progress->cancelled()) return;
      mesh_region(int(r), cache_here());
      const std::lock_guard lock(done_mutex);
      ++done;
      if (progress != nullptr) {
        progress->advance(double(done) / double(n),
                          fmt::format("region '{}' ({} of {})", map->regions[r].name, done, n));
      }
    });
  }
  whole_budget = true;
  try {
    run_tasks(tasks, options.threads);
  } catch (...) {
    whole_budget = false;
    throw;
  }
  whole_budget = false;
  check_progress(progress);
  // The budget replayed in id order.
  const std::size_t budget = triangle_budget();
  std::size_t used = 0;
  for (std::size_t r = 0; r < n; ++r) {
    const std::size_t left = budget > used ? budget - used : 0;
    const bool refused = parts[r].report.failure_code == MeshFailure::over_budget;
    if (refused || demand[r].wanted > double(left) || demand[r].built >= left) {
      for (std::size_t q = r; q < n; ++q) parts[q] = RegionPart{};
      for (std::size_t q = r; q < n; ++q) {
        if (progress != nullptr) {
          progress->advance(double(q) / double(n), fmt::format("region '{}' ({} of {}, within the budget)",
                                                               map->regions[q].name, q + 1, n));
        }
        mesh_region(int(q));
      }
      break;
    }
    if (parts[r].report.meshed) used += parts[r].triangles.size();
  }
  if (progress != nullptr) progress->advance(1.0);
}

RegionMesher::RegionMesher(std::unique_ptr<State> state) : state_(std::move(state)) {}

RegionMesher::RegionMesher(const RegionMap& map, const Surface& surface, const MesherOptions& options,
                           Progress* progress)
    : state_(std::make_unique<State>()) {
  State& st = *state_;
  st.map = &map;
  st.surface = &surface;
  st.options = options;
  if (!(options.l1 > 0 && options.l1 <= 1) || !(options.l2 > 0)) {
    throw ArgumentError(
        fmt::format("Figure 5 thresholds must satisfy 0 < L1 <= 1 and L2 > 0 (got L1 = {}, L2 = {})",
                    options.l1, options.l2));
  }
  st.plans.resize(map.regions.size());
  for (std::size_t r = 0; r < map.regions.size(); ++r) {
    const Region& reg = map.regions[r];
    st.plans[r] = default_plan(reg, options);
  }
  for (const auto& [r, plan] : options.plans) {
    if (r < 0 || std::size_t(r) >= map.regions.size())
      throw ArgumentError(
          fmt::format("a plan names region {}, but the map has {} regions", r, map.regions.size()));
    if (!(plan.target_edge_mm > 0) || !std::isfinite(plan.target_edge_mm))
      throw ArgumentError(fmt::format("region '{}': edge length must be positive (got {})",
                                      map.regions[std::size_t(r)].name, plan.target_edge_mm));
    st.plans[std::size_t(r)] = plan;
  }
  BoundaryOptions boundary = options.boundary;
  boundary.follow_surface_curvature = boundary.follow_surface_curvature || options.curvature_sizing;
  {
    // Regions past the budget at their target edge alone (area / (sqrt(3)/4 t^2)) are refused before any
    // boundary is placed, so a tiny edge costs neither a boundary nor a front.
    std::size_t left = st.triangle_budget();
    st.unplaced.assign(map.regions.size(), 0.0);
    for (const Region& reg : map.regions) {
      if (!reg.meshed()) continue;
      const double t = st.plans[std::size_t(reg.id)].target_edge_mm;
      const double wanted = reg.area_mm2 / (std::sqrt(3.0) / 4 * t * t);
      if (wanted > double(left)) {
        st.unplaced[std::size_t(reg.id)] = wanted;
        boundary.unplaced_regions.push_back(reg.id);
      } else {
        left -= std::size_t(wanted);
      }
    }
  }
  st.boundary = initialize_boundary(map, surface, boundary, progress);
  st.build_boundary_nodes();
  st.progress = progress;
  st.mesh_all_regions();
  st.progress = nullptr;
  st.assemble();
}

RegionMesher::~RegionMesher() = default;
RegionMesher::RegionMesher(RegionMesher&&) noexcept = default;
RegionMesher& RegionMesher::operator=(RegionMesher&&) noexcept = default;

const TriangleMesh& RegionMesher::mesh() const noexcept { return state_->mesh; }
const std::vector<RegionMeshReport>& RegionMesher::reports() const noexcept { return state_->reports; }
const RegionMap& RegionMesher::map() const noexcept { return *state_->map; }
const Surface& RegionMesher::surface() const noexcept { return *state_->surface; }
const BoundaryNodes& RegionMesher::boundary() const noexcept { return state_->boundary; }

const RegionPlan& RegionMesher::plan(int region) const {
  if (region < 0 || std::size_t(region) >= state_->plans.size())
    throw ArgumentError(fmt::format("no region {}", region));
  return state_->plans[std::size_t(region)];
}

const RegionMeshReport& RegionMesher::remesh_region(int region, const RegionPlan& plan, Progress* progress) {
  State& st = *state_;
  if (region < 0 || std::size_t(region) >= st.plans.size())
    throw ArgumentError(fmt::format("no region {} to remesh (the map has {})", region, st.plans.size()));
  const Region& reg = st.map->regions[std::size_t(region)];
  if (!reg.meshed()) {
    throw ArgumentError(fmt::format("region '{}' is {}: it is not meshed", reg.name,
                                    reg.is_void ? "a void of the scan" : "a hole"));
  }
  if (!(plan.target_edge_mm > 0) || !std::isfinite(plan.target_edge_mm)) {
    throw ArgumentError(
        fmt::format("region '{}': edge length must be positive (got {})", reg.name, plan.target_edge_mm));
  }
  // A region refused before its boundary was placed has no nodes on its segments. `unplaced` says so while
  // the mesher that refused it lives; a restored one sees it in the empty chains.
  bool boundary_missing = std::size_t(region) < st.unplaced.size() && st.unplaced[std::size_t(region)] > 0;
  for (const BoundaryCycle& cycle : reg.boundaries) {
    for (const SegmentUse& use : cycle.uses) boundary_missing |= st.chains[std::size_t(use.segment)].empty();
  }
  for (const int s : reg.internal_segments) boundary_missing |= st.chains[std::size_t(s)].empty();
  if (boundary_missing) {
    throw ArgumentError(fmt::format(
        "region '{}' was refused for the triangle budget before its boundary was placed, so it cannot be "
        "remeshed alone; mesh the scan again with a larger target edge for it in its line set (for a scan "
        "meshed without lines, a line set with no lines whose \"defaults\" give the target_edge_mm)",
        reg.name));
  }
  // Kept until the region is meshed, so a cancelled remesh leaves the mesher as it was.
  const RegionPlan old_plan = st.plans[std::size_t(region)];
  RegionPart old_part = st.parts[std::size_t(region)];
  st.plans[std::size_t(region)] = plan;
  st.progress = progress;
  try {
    if (progress != nullptr) progress->advance(0.0, fmt::format("region '{}'", reg.name));
    st.mesh_region(region);
  } catch (...) {
    st.progress = nullptr;
    st.plans[std::size_t(region)] = old_plan;
    st.parts[std::size_t(region)] = std::move(old_part);
    throw;
  }
  st.progress = nullptr;
  if (!st.parts[std::size_t(region)].report.meshed && old_part.report.meshed) {
    // Nothing is lost to a plan that cannot be meshed: the region keeps the mesh it had.
    const std::string why = st.parts[std::size_t(region)].report.failure;
    st.plans[std::size_t(region)] = old_plan;
    st.parts[std::size_t(region)] = std::move(old_part);
    throw ArgumentError(fmt::format("{}; the region keeps the mesh it had", why));
  }
  st.assemble();
  if (progress != nullptr) progress->advance(1.0, fmt::format("region '{}'", reg.name));
  return st.reports[std::size_t(region)];
}

MoveResult RegionMesher::move_node(int node, const Vec2& target_uv) {
  State& st = *state_;
  MoveResult r = meshing::move_node(st.mesh, *st.map, *st.surface, node, target_uv);
  if (!r.moved) return r;
  const auto n = std::size_t(node);
  const auto [region, local] = st.node_home[n];
  if (region >= 0) {
    LocalNode& ln = st.parts[std::size_t(region)].nodes[std::size_t(local)];
    ln.uv = r.uv;
    ln.xyz = r.xyz;
    return r;
  }
  // A boundary node: every part that holds it, and the segment's node chain as initialized.
  st.b_uv[n] = r.uv;
  st.b_xyz[n] = r.xyz;
  for (RegionPart& part : st.parts) {
    for (LocalNode& ln : part.nodes) {
      if (ln.global == node) {
        ln.uv = r.uv;
        ln.xyz = r.xyz;
      }
    }
  }
  const NodeOrigin& origin = st.mesh.node_origin[n];
  if (origin.kind == NodeOrigin::Kind::segment && origin.id >= 0 &&
      std::size_t(origin.id) < st.chains.size()) {
    const auto& chain = st.chains[std::size_t(origin.id)];
    SegmentNodes& sn = st.boundary.segments[std::size_t(origin.id)];
    for (std::size_t i = 0; i < chain.size() && i < sn.uv.size(); ++i) {
      if (chain[i] != node) continue;
      // SegmentNodes keep u unwrapped along the segment: the new u by whole turns nearest the old one.
      const double period = st.map->n_angle;
      const double u = r.uv.x() + std::round((sn.uv[i].x() - r.uv.x()) / period) * period;
      sn.uv[i] = Vec2(u, r.uv.y());
      sn.xyz[i] = r.xyz;
    }
  }
  return r;
}

MesherSnapshot RegionMesher::snapshot() const {
  const State& st = *state_;
  return {st.boundary, st.mesh, st.plans, st.reports};
}

// Rebuilds each region's part from the assembled mesh: the boundary nodes its triangles use, then its new
// nodes (origin: this region), each in mesh order, so assemble() numbers the new nodes as they are.
void RegionMesher::State::restore_parts() {
  const std::size_t nb = b_uv.size();
  parts.assign(map->regions.size(), {});
  flat_grids.assign(map->regions.size(), nullptr);
  flat_known.assign(map->regions.size(), 0);
  std::vector<std::vector<int>> used(map->regions.size());
  std::vector<int> seen(mesh.node_count(), -1);  // the last region that took a boundary node
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int r = mesh.triangle_region[t];
    for (const int g : mesh.triangles[t]) {
      if (std::size_t(g) < nb && seen[std::size_t(g)] != r) {
        seen[std::size_t(g)] = r;
        used[std::size_t(r)].push_back(g);
      }
    }
  }
  for (std::size_t g = nb; g < mesh.node_count(); ++g)
    used[std::size_t(mesh.node_origin[g].id)].push_back(int(g));
  std::vector<std::vector<std::size_t>> triangles_of(map->regions.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    triangles_of[std::size_t(mesh.triangle_region[t])].push_back(t);
  }
  std::vector<int> local(mesh.node_count(), -1);
  for (std::size_t r = 0; r < parts.size(); ++r) {
    RegionPart& part = parts[r];
    part.report = reports[r];
    std::vector<int>& nodes = used[r];
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    for (const int g : nodes) {
      const auto gi = std::size_t(g);
      local[gi] = int(part.nodes.size());
      part.nodes.push_back({mesh.uv[gi], mesh.xyz[gi], mesh.node_size_mm[gi], gi < nb ? g : -1});
    }
    for (const std::size_t t : triangles_of[r]) {
      const auto& tri = mesh.triangles[t];
      part.triangles.push_back(
          {local[std::size_t(tri[0])], local[std::size_t(tri[1])], local[std::size_t(tri[2])]});
    }
    for (const int g : nodes) local[std::size_t(g)] = -1;
  }
}

RegionMesher RegionMesher::restore(const RegionMap& map, const Surface& surface, const MesherOptions& options,
                                   MesherSnapshot snapshot) {
  auto st = std::make_unique<State>();
  st->map = &map;
  st->surface = &surface;
  st->options = options;
  const TriangleMesh& m = snapshot.mesh;
  m.validate("restoring a saved mesh");
  auto wrong = [](const std::string& what) {
    throw ArgumentError("the saved mesh does not fit the region map: " + what);
  };
  const std::size_t regions = map.regions.size(), segments = map.segments.size();
  if (m.n_angle != map.n_angle || m.n_height != map.n_height)
    wrong(fmt::format("it is {} x {}, the map {} x {}", m.n_angle, m.n_height, map.n_angle, map.n_height));
  if (snapshot.plans.size() != regions || snapshot.reports.size() != regions)
    wrong(fmt::format("{} plans and {} reports for {} regions", snapshot.plans.size(),
                      snapshot.reports.size(), regions));
  if (m.segment_nodes.size() != segments || snapshot.boundary.segments.size() != segments ||
      snapshot.boundary.endpoint_size_mm.size() != map.endpoints.size())
    wrong(fmt::format("{} node chains for {} segments", m.segment_nodes.size(), segments));
  std::size_t nb = 0;
  while (nb < m.node_count() && m.node_origin[nb].kind != NodeOrigin::Kind::interior) ++nb;
  for (std::size_t i = 0; i < m.node_count(); ++i) {
    const NodeOrigin& o = m.node_origin[i];
    const bool interior = o.kind == NodeOrigin::Kind::interior;
    if (interior != (i >= nb)) wrong(fmt::format("node {} is out of order (boundary nodes come first)", i));
    const std::size_t limit = interior                              ? regions
                              : o.kind == NodeOrigin::Kind::segment ? segments
                                                                    : map.endpoints.size();
    if (o.id < 0 || std::size_t(o.id) >= limit) wrong(fmt::format("node {} has origin id {}", i, o.id));
  }
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const int r = m.triangle_region[t];
    if (r < 0 || std::size_t(r) >= regions || !map.regions[std::size_t(r)].meshed())
      wrong(fmt::format("triangle {} is in region {}, which is not meshed", t, r));
    for (const int g : m.triangles[t]) {
      const NodeOrigin& o = m.node_origin[std::size_t(g)];
      if (o.kind == NodeOrigin::Kind::interior && o.id != r)
        wrong(fmt::format("triangle {} of region {} uses node {} of region {}", t, r, g, o.id));
    }
  }
  for (std::size_t r = 0; r < regions; ++r) {
    if (snapshot.reports[r].region != int(r))
      wrong(fmt::format("report {} is for region {}", r, snapshot.reports[r].region));
  }
  for (std::size_t s = 0; s < segments; ++s) {
    for (const int g : m.segment_nodes[s]) {
      if (std::size_t(g) >= nb) wrong(fmt::format("segment {} runs through interior node {}", s, g));
    }
  }
  st->boundary = std::move(snapshot.boundary);
  st->b_uv.assign(m.uv.begin(), m.uv.begin() + std::ptrdiff_t(nb));
  st->b_xyz.assign(m.xyz.begin(), m.xyz.begin() + std::ptrdiff_t(nb));
  st->b_size.assign(m.node_size_mm.begin(), m.node_size_mm.begin() + std::ptrdiff_t(nb));
  st->b_origin.assign(m.node_origin.begin(), m.node_origin.begin() + std::ptrdiff_t(nb));
  st->chains = m.segment_nodes;
  st->plans = std::move(snapshot.plans);
  st->reports = std::move(snapshot.reports);
  st->mesh = std::move(snapshot.mesh);
  st->restore_parts();
  // The node homes as assemble() numbers them: by region, then by local id.
  st->node_home.assign(st->mesh.node_count(), {-1, -1});
  std::size_t next = nb;
  for (std::size_t r = 0; r < st->parts.size(); ++r) {
    const RegionPart& part = st->parts[r];
    if (!part.report.meshed) continue;
    for (std::size_t i = 0; i < part.nodes.size(); ++i) {
      if (part.nodes[i].global >= 0) continue;
      if (next >= st->node_home.size()) wrong("more new nodes in the regions than in the mesh");
      st->node_home[next++] = {int(r), int(i)};
    }
  }
  if (next != st->node_home.size()) wrong("nodes that no meshed region's triangle uses");
  return RegionMesher(std::move(st));
}

std::vector<std::array<Vec2, 3>> RegionMesher::region_triangles(int region) const {
  const RegionPart& part = state_->parts.at(std::size_t(region));
  std::vector<std::array<Vec2, 3>> out;
  out.reserve(part.triangles.size());
  for (const auto& t : part.triangles) {
    out.push_back({part.nodes[std::size_t(t[0])].uv, part.nodes[std::size_t(t[1])].uv,
                   part.nodes[std::size_t(t[2])].uv});
  }
  return out;
}

}  // namespace scanmesh::meshing

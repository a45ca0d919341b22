#include "region_cdt.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "construction_modes.hpp"
#include "front.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/quality.hpp"

// One region's advancing front (docs/meshing.md, "The advancing front").
namespace scanmesh::meshing {

// One run of a region's advancing front (docs/meshing.md, "The advancing front"), a method per stage: the
// initial front and its checks, the CDT of the unmeshed region, the triangle budget, the steps (one
// triangle each: edge, candidates, choice), then the clean-up. Each stage returns false once the run has
// ended with the region's failure recorded (finish).
struct RegionMesher::State::FrontRun {
  FrontRun(State& state, int region_id, const SizeField& field, std::uint64_t attempt_no, ChartChoice choice)
      : st(state),
        map(state.map),
        surface(state.surface),
        options(state.options),
        b_uv(state.b_uv),
        b_xyz(state.b_xyz),
        b_size(state.b_size),
        chains(state.chains),
        unplaced(state.unplaced),
        demand(state.demand),
        parts(state.parts),
        region(region_id),
        size(field),
        attempt(attempt_no),
        surface_charts(choice == ChartChoice::automatic),
        t0(std::chrono::steady_clock::now()),
        reg(state.map->regions[std::size_t(region_id)]),
        plan(state.plans[std::size_t(region_id)]),
        rep(part.report),
        period(state.map->n_angle),
        construction(make_construction(plan.mode, options.metric_chart, *surface, rotative_options())) {
    rep.region = region;
    rep.name = reg.name;
    rep.plan = plan;
  }

  void run() {
    if (!reg.meshed()) {
      finish(MeshFailure::none, {});
      parts[std::size_t(region)].report.meshed = false;
      return;
    }
    if (std::size_t(region) < unplaced.size() && unplaced[std::size_t(region)] > 0) {
      finish(MeshFailure::over_budget,
             st.over_budget_reason(region, plan.target_edge_mm, st.budget_left(region), true,
                                   unplaced[std::size_t(region)]) +
                 " (refused before its boundary was placed)");
      return;
    }
    if (!open_front() || !check_boundary() || !triangulate() || !mark_unmeshed() || !within_budget()) return;
    prepare_steps();
    while (!front.empty()) {
      if (!step()) return;
    }
    const auto t_clean = std::chrono::steady_clock::now();
    st.improve(part, region, local_of);
    rep.cleanup_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_clean).count();
    finish(MeshFailure::none, {});
  }

  // Records the run's end in the region's part: the failure (empty when meshed), counts and time. Returns
  // false, so a stage can end the run with `return finish(...)`.
  bool finish(MeshFailure code, std::string failure) {
    rep.failure = std::move(failure);
    rep.failure_code = code;
    rep.meshed = rep.failure.empty();
    if (std::size_t(region) < demand.size()) {
      demand[std::size_t(region)].built = std::max(demand[std::size_t(region)].built, part.triangles.size());
    }
    if (!rep.meshed) part.triangles.clear();
    rep.triangles = part.triangles.size();
    rep.nodes = 0;
    for (const LocalNode& n : part.nodes) rep.nodes += n.global < 0 ? 1 : 0;
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    parts[std::size_t(region)] = std::move(part);
    return false;
  }

  // The rotative construction's options for this region: its centre tolerance is the region's own
  // approximation bound, but not below kToleranceFloorShare of its target edge. Each shortened side makes
  // the next front edges shorter, so a bound no chord meets (1e-4 mm, and less) would take the whole front
  // down to its smallest side: on the head's forehead 464,000 triangles in 19 s, and at 1e-300 mm the
  // mesh's whole budget and a refused region. Refinement still measures against the bound itself, within
  // its growth cap, and says how far the mesh is from it.
  RotativeOptions rotative_options() const {
    constexpr double kToleranceFloorShare = 0.002;
    RotativeOptions r = options.rotative;
    r.centre_tolerance_mm = std::max(reg.max_error_mm, kToleranceFloorShare * plan.target_edge_mm);
    r.keep_nearest = true;
    return r;
  }

  // A boundary node's local id, added to the part on first use.
  int local(int g) {
    if (local_of[std::size_t(g)] < 0) {
      local_of[std::size_t(g)] = int(part.nodes.size());
      part.nodes.push_back({b_uv[std::size_t(g)], b_xyz[std::size_t(g)], b_size[std::size_t(g)], g});
    }
    return local_of[std::size_t(g)];
  }

  void add_chain(int segment, bool forward) {
    const auto& chain = chains[std::size_t(segment)];
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      const int p = local(chain[i]), q = local(chain[i + 1]);
      if (forward) {
        initial.push_back({p, q});
      } else {
        initial.push_back({q, p});
      }
    }
  }

  // The initial front: every boundary cycle with the region on its left, and every internal segment in
  // both directions.
  bool open_front() {
    local_of.assign(b_uv.size(), -1);
    for (const BoundaryCycle& cycle : reg.boundaries) {
      for (const SegmentUse& use : cycle.uses) {
        if (chains[std::size_t(use.segment)].empty()) {
          return finish(MeshFailure::boundary_without_nodes,
                        fmt::format("region '{}' (id {}): its boundary segment {} has no nodes", reg.name,
                                    region, use.segment));
        }
        add_chain(use.segment, use.forward);
      }
    }
    cycle_edges = initial.size();
    for (int s : reg.internal_segments) {
      if (chains[std::size_t(s)].empty()) {
        return finish(
            MeshFailure::boundary_without_nodes,
            fmt::format("region '{}' (id {}): its internal segment {} has no nodes", reg.name, region, s));
      }
      add_chain(s, true);
      add_chain(s, false);
    }
    return true;
  }

  // A front that encloses nothing, or repeats an edge, is refused with the reason.
  bool check_boundary() {
    if (initial.empty())
      return finish(MeshFailure::no_boundary,
                    fmt::format("region '{}' (id {}) has no boundary", reg.name, region));
    {
      // Boundary chords that cancel (two segments with the same end nodes and nothing between them) enclose
      // no area: the region collapses at this edge length.
      // An internal segment's two sides are on the front together, but neither may repeat a cycle's edge or
      // another internal segment's.
      Front probe(part.nodes.size());
      bool collapses = false;
      for (std::size_t k = 0; k < cycle_edges; ++k) probe.add(initial[k][0], initial[k][1], 0);
      collapses = probe.size() < cycle_edges;
      {
        Front sides(part.nodes.size());
        for (std::size_t k = cycle_edges; k < initial.size() && !collapses; ++k) {
          const auto [p, q] = initial[k];
          collapses = probe.has(p, q) || probe.has(q, p) || !sides.add_side(p, q, 0);
        }
      }
      if (collapses && !(reg.area_mm2 > kNoArea_mm2)) {
        return finish(
            MeshFailure::boundary_collapses,
            fmt::format("region '{}' (id {}) has no area: two of its segments lie on each other (lines "
                        "that overlap to within rounding); there is nothing to mesh",
                        reg.name, region));
      }
      if (collapses) {
        return finish(
            MeshFailure::boundary_collapses,
            fmt::format("region '{}' (id {}): its boundary collapses at this edge length (two of its "
                        "segments get the same nodes); give it a smaller edge length",
                        reg.name, region));
      }
    }
    return true;
  }

  // The CDT of the region's boundary nodes in its chart, the front's edges constrained. Where the
  // construction asks for a surface chart: the conformal chart where the region has one, else the arc
  // chart where it fits the region; where the boundary does not go into either as it is (its straight
  // chords cross there, or a node falls on another's chord), the plain chart.
  bool triangulate() {
    chart = chart_for(*map, reg, part.nodes, initial, construction->chart_stretch(*map, reg, part.nodes));
    rep.annulus_chart = chart.annulus;
    const auto try_chart = [&]() {
      if (insert_boundary(true) == Inserted::ok) return true;
      cdt.clear();
      vh.clear();
      return false;
    };
    if (surface_charts && construction->arc_chart()) {
      if (options.conformal_chart) {
        chart.flat = st.conformal_grid(region, size.cache(), chart, part.nodes);
        if (chart.flat && try_chart()) {
          rep.arc_chart = true;
          rep.conformal_chart = true;
          return true;
        }
        chart.flat.reset();
      }
      if (options.arc_chart) chart.arc = arc_grid_for(*map, reg, size.cache(), chart, part.nodes);
      if (chart.arc && try_chart()) {
        rep.arc_chart = true;
        return true;
      }
      chart.arc.reset();
    }
    switch (insert_boundary(false)) {
      case Inserted::ok:
        return true;
      case Inserted::coincide:
        return finish(MeshFailure::nodes_coincide,
                      fmt::format("region '{}' (id {}): two boundary nodes coincide at ({:.2f}, {:.2f})",
                                  reg.name, region, coincide_at.x(), coincide_at.y()));
      case Inserted::crossed:
        break;
    }
    return finish(MeshFailure::boundary_crosses_itself,
                  fmt::format("region '{}' (id {}): its boundary crosses itself (two boundary chords "
                              "intersect); move the lines apart or give the region a smaller edge",
                              reg.name, region));
  }

  enum class Inserted { ok, crossed, coincide };

  // Inserts the boundary nodes into the CDT and constrains the front's edges. `whole`: also every front
  // edge must be an edge of the CDT (none split by a node on it).
  Inserted insert_boundary(bool whole) {
    try {
      FaceHandle hint;
      for (std::size_t i = 0; i < part.nodes.size(); ++i) {
        const std::size_t before = cdt.number_of_vertices();
        const VertexHandle v = cdt.insert(chart(part.nodes[i].uv), hint);
        if (cdt.number_of_vertices() == before) {
          coincide_at = part.nodes[i].uv;
          return Inserted::coincide;
        }
        v->info() = int(i);
        vh.push_back(v);
        hint = v->face();
      }
      for (const auto& [p, q] : initial) cdt.insert_constraint(vh[std::size_t(p)], vh[std::size_t(q)]);
    } catch (const std::exception&) {
      return Inserted::crossed;
    }
    if (whole) {
      for (const auto& [p, q] : initial) {
        if (!cdt.is_edge(vh[std::size_t(p)], vh[std::size_t(q)])) return Inserted::crossed;
      }
    }
    for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().domain = false;
    return Inserted::ok;
  }

  // The unmeshed region: every face reached from the left of a front edge without crossing a constraint.
  bool mark_unmeshed() {
    front = Front(part.nodes.size());
    {
      std::vector<FaceHandle> stack;
      for (const auto& [p, q] : initial) {
        FaceHandle f;
        int i = 0;
        if (!cdt.is_edge(vh[std::size_t(p)], vh[std::size_t(q)], f, i)) {
          return finish(
              MeshFailure::boundary_edge_lost,
              fmt::format("region '{}' (id {}): a boundary edge is lost in the triangulation (a boundary "
                          "node lies on another boundary edge)",
                          reg.name, region));
        }
        if (f->vertex(Cdt::ccw(i)) != vh[std::size_t(p)]) f = f->neighbor(i);
        stack.push_back(f);
        if (!front.add_side(p, q, 0)) {
          return finish(MeshFailure::boundary_edge_repeated,
                        fmt::format("region '{}' (id {}): its boundary uses one edge twice in one direction",
                                    reg.name, region));
        }
      }
      while (!stack.empty()) {
        const FaceHandle f = stack.back();
        stack.pop_back();
        if (f->info().domain) continue;
        if (cdt.is_infinite(f)) {
          return finish(MeshFailure::boundary_open,
                        fmt::format("region '{}' (id {}): its boundary does not close", reg.name, region));
        }
        f->info().domain = true;
        for (int i = 0; i < 3; ++i) {
          if (!f->is_constrained(i) && !f->neighbor(i)->info().domain) stack.push_back(f->neighbor(i));
        }
      }
    }
    // Faces beyond the region (outside it, inside its holes) keep domain = false; faces created later by
    // insertions inside the region are domain by default.
    return true;
  }

  // The triangles the size field asks for over the region: one that would pass what the mesh's budget has
  // left is refused before its front starts, so a tiny edge or bound costs seconds, not minutes.
  bool within_budget() {
    budget = st.budget_left(region);
    double wanted = 0;
    for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
      if (!f->info().domain) continue;
      std::array<Vec2, 3> uv;
      std::array<Vec3, 3> xyz;
      for (int k = 0; k < 3; ++k) {
        const LocalNode& n = part.nodes[std::size_t(f->vertex(k)->info())];
        uv[std::size_t(k)] = k == 0 ? n.uv : unwrapped_near(n.uv, uv[0], period);
        xyz[std::size_t(k)] = n.xyz;
      }
      wanted += wanted_triangles(*surface, size, uv, xyz, kWantedDepth);
    }
    if (std::size_t(region) < demand.size()) {
      demand[std::size_t(region)].wanted = std::max(demand[std::size_t(region)].wanted, wanted);
    }
    if (wanted > double(budget)) {
      return finish(MeshFailure::over_budget,
                    st.over_budget_reason(region, size.smallest(), budget, true, wanted));
    }
    return true;
  }

  // The random generator and the step limit.
  void prepare_steps() {
    rng.seed(attempt == 0 ? plan.seed : splitmix(plan.seed + attempt));
    // A generous bound that normal use never reaches: several times the triangles the area can hold at the
    // smallest size on the boundary or in the size field.
    double min_size = size.smallest();
    for (const LocalNode& n : part.nodes) min_size = std::min(min_size, n.size);
    const double expected = reg.area_mm2 / (0.433 * min_size * min_size);
    step_limit = std::size_t(std::min(1e9, 20.0 * expected + 20.0 * double(initial.size()) + 1000));
    trace = options.trace_front;
    if (trace) rep.max_front_parts = front.parts(part.nodes, period);
  }

  // Whether the triangle a-b-x is acceptable: counter-clockwise in unwrapped index space (so the mesh
  // never folds in the parameter domain) and of a shape the region's construction accepts
  // (Construction::shaped).
  bool acceptable(int ia, int ib, int ix, double min_gamma = kMinGamma) const {
    const LocalNode& A = part.nodes[std::size_t(ia)];
    const LocalNode& B = part.nodes[std::size_t(ib)];
    const LocalNode& X = part.nodes[std::size_t(ix)];
    const Vec2 pb = unwrapped_near(B.uv, A.uv, period) - A.uv;
    const Vec2 px = unwrapped_near(X.uv, A.uv, period) - A.uv;
    const double cross = pb.x() * px.y() - pb.y() * px.x();
    const double longest2 = std::max({pb.squaredNorm(), px.squaredNorm(), (px - pb).squaredNorm()});
    if (!(cross > 1e-9 * longest2)) return false;
    return construction->shaped(A, B, X, min_gamma);
  }

  // Inserts R when it survives, by the survival test of the construction `by` that built it, and its
  // triangle is acceptable; returns its node, or -1.
  int place_r(const LocalNode& rn, const FaceHandle& f, int ia, int ib, double side, const Construction& by,
              double min_gamma) {
    const VertexHandle va = vh[std::size_t(ia)], vb = vh[std::size_t(ib)];
    const LocalNode& na = part.nodes[std::size_t(ia)];
    const LocalNode& nb = part.nodes[std::size_t(ib)];
    const double base = (nb.xyz - na.xyz).norm();
    const Point pr = chart(rn.uv);
    Cdt::Locate_type lt;
    int li = 0;
    const FaceHandle lf = cdt.locate(pr, lt, li, f);
    bool survives = lt == Cdt::FACE || (lt == Cdt::EDGE && !lf->is_constrained(li));
    survives = survives && !cdt.is_infinite(lf) && lf->info().domain && !lf->info().meshed;
    if (!survives) {
      ++rep.r_died;
      return -1;
    }
    if (!by.survival_on_surface()) {
      // 2d: R survives when the face A-B-S is in R's conflict zone: inserting R then makes A-B-R a face of
      // the chart's Delaunay triangulation, which is index space's up to second order.
      survives = lf == f || cdt.test_conflict(pr, f);
      if (survives) {
        conflicts.clear();
        link.clear();
        cdt.get_conflicts_and_boundary(pr, std::back_inserter(conflicts), std::back_inserter(link), lf);
        survives = std::find(conflicts.begin(), conflicts.end(), f) != conflicts.end();
        if (survives && crowds_front(pr, link, va, vb, side / base)) {
          ++rep.r_too_close;
          return -1;
        }
      }
    } else {
      // Rotative: the Delaunay test on the surface itself (docs/meshing.md): R survives when no node near it
      // lies inside the 3D circumsphere of A-B-R; the chart then only has to hold A-B-R as a face, which
      // constraining A-R and R-B gives when neither crosses the front.
      const SurfaceConflict c = surface_conflict(cdt, part.nodes, f, lf, ia, ib, rn.xyz, side);
      if (c == SurfaceConflict::crowded) {
        ++rep.r_too_close;
        return -1;
      }
      survives = c == SurfaceConflict::none && segment_clear(cdt, va, pr) && segment_clear(cdt, vb, pr);
    }
    if (!survives) {
      ++rep.r_died;
      return -1;
    }
    const int x = int(part.nodes.size());
    part.nodes.push_back(rn);
    if (!acceptable(ia, ib, x, min_gamma)) {
      part.nodes.pop_back();
      ++rep.r_died;
      return -1;
    }
    // The node's size is what the size field asks for where it stands, not the side the construction
    // chose (shortened where the surface bends away, clamped to the edge it stands on): edge conformance
    // measures the mesh against the size it was meant to have.
    part.nodes.back().size = size.at(rn.uv);
    const VertexHandle v = cdt.insert(pr, lt, lf, li);
    v->info() = x;
    vh.push_back(v);
    front.grow(part.nodes.size());
    if (by.survival_on_surface()) {
      cdt.insert_constraint(va, v);
      cdt.insert_constraint(v, vb);
      if (!cdt.is_face(va, vb, v)) {  // a whole front part inside A-B-R: not this R
        cdt.remove_incident_constraints(v);
        cdt.remove(v);
        vh.pop_back();
        part.nodes.pop_back();
        ++rep.r_died;
        return -1;
      }
    }
    if (rn.over_tolerance) ++rep.r_over_tolerance;
    return x;
  }

  // The node the triangle on the front edge a->b (left face f, S opposite) is built on: R when it is
  // built, not captured by S (Figure 5), survives and makes an acceptable triangle; else S when its
  // triangle is acceptable; else R lower over the edge; else the fallback construction's R (the planar R
  // for the surface modes); else S as it is.
  int choose(const FaceHandle& f, int a, int b, int s) {
    // Copies: placing R or S pushes onto part.nodes, which may move its elements.
    const LocalNode na = part.nodes[std::size_t(a)];
    const LocalNode nb = part.nodes[std::size_t(b)];
    const LocalNode ns = part.nodes[std::size_t(s)];
    const double base = (nb.xyz - na.xyz).norm();
    const double h = size.at(midpoint_uv(na.uv, nb.uv, period));
    const double side = std::clamp(h, 0.7 * base, 1.3 * base);
    const Construction& mode = *construction;

    int x = -1;
    LocalNode r;
    const bool built = mode.ideal(na, nb, side, r);
    if (!built) {
      ++rep.r_not_built;
    } else if (figure5_prefers_s(mode.space(na, na), mode.space(nb, na), mode.space(r, na),
                                 mode.space(ns, na), options.l1, options.l2)) {
      ++rep.r_captured;
    } else {
      if (options.figure5_circumcentre) {
        const auto c = figure5_circumcentre(mode.space(na, na), mode.space(nb, na), mode.space(r, na),
                                            mode.space(ns, na), options.l1);
        LocalNode cn;
        if (c && mode.node_at(*c, na, nb, cn)) {
          x = place_r(cn, f, a, b, cn.size, mode, kMinGamma);
          if (x >= 0) ++rep.r_circumcentre;
        }
      }
      if (x < 0) x = place_r(r, f, a, b, side, mode, kMinGamma);
    }
    if (x < 0 && acceptable(a, b, s)) x = s;
    if (x < 0) {
      const double height = std::sqrt(std::max(0.0, side * side - 0.25 * base * base));
      for (double share : {0.6, 0.35}) {
        const double low_side = std::sqrt(share * share * height * height + 0.25 * base * base);
        LocalNode low;
        if (!mode.ideal(na, nb, low_side, low)) continue;
        x = place_r(low, f, a, b, low_side, mode, kMinGamma);
        if (x >= 0) {
          ++rep.r_lowered;
          break;
        }
      }
    }
    if (const Construction* other = mode.fallback(); x < 0 && other != nullptr) {
      // Where the surface defeats the rotative construction (occluded steps behind an ear, the underside
      // of a chin), the planar R keeps the front going with a valid if poorer triangle.
      LocalNode flat;
      if (other->ideal(na, nb, side, flat)) {
        x = place_r(flat, f, a, b, side, *other, 0.0);
        if (x >= 0) ++rep.r_planar;
      }
    }
    if (x < 0) {
      x = s;
      if (!acceptable(a, b, s, 0.0)) ++rep.s_forced;
    }
    return x;
  }

  // One step: the front edge drawn, its candidates, the choice among them, the triangle, the front updated.
  bool step() {
    if ((rep.steps & 511U) == 0) check_progress(st.progress);
    if (++rep.steps > step_limit) {
      const Vec2& p = part.nodes[std::size_t(front.edges().front()[0])].uv;
      return finish(
          MeshFailure::step_limit,
          fmt::format("region '{}' (id {}): the front did not close within {} steps ({} front edges "
                      "left, one at ({:.1f}, {:.1f}))",
                      reg.name, region, step_limit, front.size(), p.x(), p.y()));
    }
    if (part.triangles.size() >= budget) {
      // The estimate before the front is an integral; the front's own count is what the budget bounds.
      return finish(MeshFailure::over_budget,
                    st.over_budget_reason(region, size.smallest(), budget, false, double(budget)));
    }
    const int e = front.draw(rng);
    const auto [a, b] = front.edge(e);
    const int layer = front.layer(e);
    const VertexHandle va = vh[std::size_t(a)], vb = vh[std::size_t(b)];
    FaceHandle f;
    int i = 0;
    if (!cdt.is_edge(va, vb, f, i)) {
      return finish(
          MeshFailure::internal,
          fmt::format("region '{}' (id {}): internal error, front edge {}-{} left the triangulation",
                      reg.name, region, a, b));
    }
    if (f->vertex(Cdt::ccw(i)) != va) {
      const FaceHandle g = f->neighbor(i);
      i = g->index(f);
      f = g;
    }
    if (cdt.is_infinite(f) || !f->info().domain || f->info().meshed) {
      return finish(
          MeshFailure::internal,
          fmt::format("region '{}' (id {}): internal error, the front edge at ({:.1f}, {:.1f}) faces "
                      "no unmeshed area",
                      reg.name, region, part.nodes[std::size_t(a)].uv.x(),
                      part.nodes[std::size_t(a)].uv.y()));
    }
    const int s = f->vertex(i)->info();
    const int x = choose(f, a, b, s);
    const LocalNode& na = part.nodes[std::size_t(a)];
    const VertexHandle vx = vh[std::size_t(x)];
    FaceHandle tri;
    if (!cdt.is_face(va, vb, vx, tri)) {
      return finish(MeshFailure::internal,
                    fmt::format("region '{}' (id {}): internal error, triangle on the front edge at ({:.1f}, "
                                "{:.1f}) is not a face",
                                reg.name, region, na.uv.x(), na.uv.y()));
    }
    cdt.insert_constraint(va, vx);
    cdt.insert_constraint(vx, vb);
    tri->info().meshed = true;
    part.triangles.push_back({a, b, x});
    if (x == s) {
      ++rep.chose_s;
    } else {
      ++rep.chose_r;
    }
    const bool joins = x == s && !front.has(x, a) && !front.has(b, x);
    front.remove(e);
    front.add(a, x, layer + 1);
    front.add(x, b, layer + 1);
    if (joins) {
      ++rep.front_joins;
      if (trace) rep.max_front_parts = std::max(rep.max_front_parts, front.parts(part.nodes, period));
    }
    return true;
  }

  State& st;
  const RegionMap* map;
  const Surface* surface;
  const MesherOptions& options;
  const std::vector<Vec2>& b_uv;
  const std::vector<Vec3>& b_xyz;
  const std::vector<double>& b_size;
  const std::vector<std::vector<int>>& chains;
  const std::vector<double>& unplaced;
  std::vector<BudgetDemand>& demand;
  std::vector<RegionPart>& parts;
  const int region;
  const SizeField& size;
  const std::uint64_t attempt;
  const bool surface_charts;  // the conformal and arc charts may be tried (MesherOptions, the attempt's say)
  const std::chrono::steady_clock::time_point t0;
  const Region& reg;
  const RegionPlan& plan;
  RegionPart part;
  RegionMeshReport& rep;
  const double period;
  const std::unique_ptr<Construction> construction;  // the region's mode (construction_modes.hpp)
  std::vector<int> local_of;                         // boundary node id -> local id
  std::vector<std::array<int, 2>> initial;
  std::size_t cycle_edges = 0;  // initial[0, cycle_edges) are the boundary cycles', the rest both sides of
                                // internal segments
  Chart chart;
  Vec2 coincide_at = Vec2::Zero();  // where insert_boundary found two boundary nodes on one point
  Cdt cdt;
  std::vector<VertexHandle> vh;
  Front front{0};
  std::size_t budget = 0;
  std::mt19937_64 rng;
  std::size_t step_limit = 0;
  bool trace = false;
  std::vector<FaceHandle> conflicts;
  std::vector<Cdt::Edge> link;
};

void RegionMesher::State::front_mesh(int region, const SizeField& size, std::uint64_t attempt,
                                     ChartChoice chart) {
  FrontRun(*this, region, size, attempt, chart).run();
}

std::shared_ptr<const FlatGrid> RegionMesher::State::conformal_grid(int region, const SampleCache& cache,
                                                                    const Chart& chart,
                                                                    const std::vector<LocalNode>& nodes) {
  const std::size_t r = std::size_t(region);
  if (r >= flat_known.size()) return flat_grid_for(*map, map->regions[r], cache, chart, nodes);
  if (flat_known[r] == 0) {
    flat_grids[r] = flat_grid_for(*map, map->regions[r], cache, chart, nodes);
    flat_known[r] = 1;
  }
  return flat_grids[r];
}

}  // namespace scanmesh::meshing

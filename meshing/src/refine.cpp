#include "mesher_state.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <utility>

#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/mesh_measures.hpp"
#include "scanmesh/meshing/quality.hpp"

// The size field a region starts from, the triangle budget, the front's retries and refinement to the
// error bound (docs/meshing.md, "Refinement to the error bound", "The size field").
namespace scanmesh::meshing {

namespace {

// The share of the triangles a size field asks for (wanted_triangles) that the front builds from it: fewer,
// since sizes grade up by 30 % a layer and the graded field is an upper bound of what the front follows.
// On the head's refinement rounds the front built 0.45-1.05 of the integral; half is the cap's test.
constexpr double kFrontShareOfWanted = 0.5;

}  // namespace

// The size field a region is first meshed with (docs/meshing.md, "The size field"): its target edge,
// lowered where the surface curves more than an equilateral triangle of that size follows within the
// region's error bound, and graded. The curvature is read over the samples the region's boundary spans
// (in u the complement of the widest gap between its nodes, in v its rows), with two samples of margin.
SizeField RegionMesher::State::initial_size(int region, const SampleCache& cache) {
  const RegionPlan& plan = plans[std::size_t(region)];
  const Region& reg = map->regions[std::size_t(region)];
  SizeField size(cache, plan.target_edge_mm, options.boundary.gradation);
  if (!options.curvature_sizing || !(reg.max_error_mm > 0)) return size;
  std::vector<double> us;
  double v0 = std::numeric_limits<double>::infinity(), v1 = -v0;
  auto take = [&](int segment) {
    for (const int g : chains[std::size_t(segment)]) {
      us.push_back(b_uv[std::size_t(g)].x());
      v0 = std::min(v0, b_uv[std::size_t(g)].y());
      v1 = std::max(v1, b_uv[std::size_t(g)].y());
    }
  };
  for (const BoundaryCycle& cycle : reg.boundaries) {
    for (const SegmentUse& use : cycle.uses) take(use.segment);
  }
  for (const int s : reg.internal_segments) take(s);
  if (us.empty()) return size;
  const double period = map->n_angle;
  std::sort(us.begin(), us.end());
  double gap = us.front() + period - us.back(), start = us.front();
  for (std::size_t i = 1; i < us.size(); ++i) {
    if (us[i] - us[i - 1] > gap) {
      gap = us[i] - us[i - 1];
      start = us[i];
    }
  }
  constexpr double kMargin = 2;
  const double floor_mm = std::max(options.min_refined_edge_mm, kCurvatureFloorShare * plan.target_edge_mm);
  size.lower_to_curvature(start - kMargin, period - gap + 2 * kMargin, v0 - kMargin, v1 + kMargin,
                          reg.max_error_mm, floor_mm);
  size.settle();
  return size;
}

// Why a region is refused for the triangle budget, with the advice that helps: a larger target edge, and
// a larger error bound where the bound (refinement, or the rotative construction's tolerance) may have made
// the triangles smaller than the target.
std::string RegionMesher::State::over_budget_reason(int region, double smallest, std::size_t left,
                                                    bool estimate, double count) const {
  const Region& reg = map->regions[std::size_t(region)];
  const double target = plans[std::size_t(region)].target_edge_mm;
  const std::size_t budget = triangle_budget();
  const std::string share =
      left == budget ? fmt::format("the mesh's triangle budget of {}", budget)
                     : fmt::format("the {} triangles left of the mesh's budget of {}", left, budget);
  const std::string said = estimate ? fmt::format("would need about {:.0f} triangles", count)
                                    : fmt::format("reached {} triangles before its front closed", left);
  const std::string against = estimate ? "more than " + share : "all of " + share;
  const bool sized_down = smallest < 0.99 * target;
  const bool tight_bound = reg.max_error_mm > 0 && reg.max_error_mm < 0.01 * target;
  return fmt::format(
      "region '{}' (id {}) {} at its target edge of {:g} mm{} and error bound of {:g} mm, {}; give it a "
      "larger target edge{}",
      reg.name, region, said, target,
      sized_down ? fmt::format(" (sizes down to {:.2f} mm)", smallest) : std::string(), reg.max_error_mm,
      against, sized_down || tight_bound ? " or error bound" : "");
}

// Triangles the whole mesh may still spend on `region`: the budget less every other meshed region's.
std::size_t RegionMesher::State::budget_left(int region) const {
  if (whole_budget) return triangle_budget();
  std::size_t used = 0;
  for (std::size_t r = 0; r < parts.size(); ++r) {
    if (int(r) != region && parts[r].report.meshed) used += parts[r].triangles.size();
  }
  const std::size_t budget = triangle_budget();
  return budget > used ? budget - used : 0;
}

void RegionMesher::State::mesh_region(int region, const SampleCache* cache) {
  const auto t0 = std::chrono::steady_clock::now();
  if (cache == nullptr) {
    if (!samples) samples = std::make_unique<SampleCache>(*surface, map->n_angle, map->n_height);
    cache = samples.get();
  }
  SizeField size = initial_size(region, *cache);
  valid_front_mesh(region, size);
  RegionMeshReport& rep = parts[std::size_t(region)].report;
  rep.error_bound_mm = map->regions[std::size_t(region)].max_error_mm;
  if (options.refine_to_error_bound && rep.meshed && rep.error_bound_mm > 0) refine_to_bound(region, size);
  parts[std::size_t(region)].report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A part's triangles that are clockwise or flat in unwrapped index space, and for the surface modes the
// others that face into the surface or have no area in 3D.
RegionMesher::State::Misshapen RegionMesher::State::misshapen_triangles(const RegionPart& part,
                                                                        int region) const {
  const double period = map->n_angle;
  const bool outward = plans[std::size_t(region)].mode != ConstructionMode::planar;
  Misshapen n;
  for (const auto& t : part.triangles) {
    const LocalNode &na = part.nodes[std::size_t(t[0])], &nb = part.nodes[std::size_t(t[1])],
                    &nc = part.nodes[std::size_t(t[2])];
    const Vec2& a = na.uv;
    const Vec2 ab = unwrapped_near(nb.uv, a, period) - a;
    const Vec2 ac = unwrapped_near(nc.uv, a, period) - a;
    if (!(ab.x() * ac.y() - ab.y() * ac.x() > 0)) {
      ++n.inverted;
    } else if (outward) {
      const Vec2 mid = a + (ab + ac) / 3.0;
      const Vec3 n3 = (nb.xyz - na.xyz).cross(nc.xyz - na.xyz);
      const auto sp =
          surface->evaluate(wrap_u(mid.x(), period), std::clamp(mid.y(), surface->v_min(), surface->v_max()));
      n.inward += !(n3.norm() > 0) || (sp && !(n3.dot(sp->normal) > 0));
    }
  }
  return n;
}

// The front, run again from other seeds derived from the plan's when it had to close with a misshapen
// triangle (an S forced where nothing valid was left, or a planar R on a steep flank). One inverted in index
// space is always tried again; triangles facing into the surface only while they are a few
// (kFewInward): many come from the scan's own steps (the nose's underside), which every seed meets, and
// trying them again only costs time. The first run with none is kept, or the one with the fewest, inverted
// ones counting first. Deterministic: the same plan gives the same attempts.
void RegionMesher::State::valid_front_mesh(int region, const SizeField& size, ChartChoice chart) {
  constexpr std::uint64_t kAttempts = 4;
  constexpr std::size_t kFewInward = 3;
  std::optional<RegionPart> best;
  Misshapen best_misshapen;
  // The arc and conformal charts' straight chart edges are curves in index space, and where their front
  // has to force S a triangle can come out inverted there. Where every attempt leaves one, the scaled
  // chart is tried too, and the best of all is kept.
  for (const ChartChoice in : {chart, ChartChoice::scaled}) {
    for (std::uint64_t attempt = 0; attempt < kAttempts; ++attempt) {
      front_mesh(region, size, attempt, in);
      RegionPart& part = parts[std::size_t(region)];
      if (!part.report.meshed) return;
      const bool fallbacks = part.report.s_forced > 0 || part.report.r_planar > 0;
      const Misshapen misshapen = fallbacks ? misshapen_triangles(part, region) : Misshapen{};
      if (misshapen.inverted == 0 && misshapen.inward == 0) return;
      if (!best || std::pair(misshapen.inverted, misshapen.inward) <
                       std::pair(best_misshapen.inverted, best_misshapen.inward)) {
        best_misshapen = misshapen;
        best = std::move(part);
      }
      if (best_misshapen.inverted == 0 && best_misshapen.inward > kFewInward) break;
    }
    if (best_misshapen.inverted == 0 || !best->report.arc_chart || in == ChartChoice::scaled) break;
  }
  parts[std::size_t(region)] = std::move(*best);
}

namespace {

// An error over its bound, with two decimals, or as many more (up to six) as it takes to read as over it:
// "0.052", not "0.05", against a bound of 0.05.
std::string above_bound(double error, double bound) {
  for (int digits = 2; digits < 6; ++digits) {
    const double scale = std::pow(10.0, digits);
    if (std::round(error * scale) / scale > bound) return fmt::format("{:.{}f}", error, digits);
  }
  return fmt::format("{:.6f}", error);
}

}  // namespace

// Refinement to the region's error bound (docs/meshing.md): while some triangle lies farther from the
// surface than max_error_mm, the size field is lowered at each such triangle -- by the factor the error
// asks for where it shrinks with the square of the size, at most to a quarter per round and never below
// the smallest edge -- and the region is meshed again from its unchanged boundary. Stops when the bound
// holds, or says why it does not: rounds used up, the smallest edge reached, or the worst triangle on the
// boundary, whose nodes refinement does not move.
void RegionMesher::State::refine_to_bound(int region, SizeField& size) {
  const Region& reg = map->regions[std::size_t(region)];
  const RegionPlan& plan = plans[std::size_t(region)];
  const double bound = reg.max_error_mm;
  const double floor_mm = std::max(options.min_refined_edge_mm, 0.05 * plan.target_edge_mm);
  // Each round measures at a quarter of the region's own target edge (at least 0.5 mm). A region that
  // holds there with less than half its bound to spare is measured once more at the spacing the mesh's
  // summary samples at (measure_spacing: a quarter of the smallest meshed region's target edge, at most
  // 2 mm), the same samples of its triangles, so that what holds here holds in the summary too; where it
  // does not, the rounds go on at that spacing. A region at half its bound or less is not: between
  // samples a quarter of its edge apart, a chord's error does not double (a step in the scan would, but
  // there the error is far over the bound at every spacing), and measuring a large region at the
  // smallest region's spacing took the back of the head from 7 ms to 53 ms.
  constexpr double kConfirmAbove = 0.5;
  double smallest = std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < plans.size(); ++r) {
    if (map->regions[r].meshed() && plans[r].target_edge_mm > 0)
      smallest = std::min(smallest, plans[r].target_edge_mm);
  }
  const double summary_spacing = spacing_for_smallest_edge(smallest);
  double spacing = std::max(summary_spacing, std::max(0.5, plan.target_edge_mm / 4));
  const double period = map->n_angle;
  std::size_t rounds = 0;
  double last_worst = std::numeric_limits<double>::infinity();
  int stalled = 0;
  std::size_t first_triangles = 0;
  double best_worst = std::numeric_limits<double>::infinity();
  RegionPart best;
  // A region that does not reach its bound keeps its unrefined mesh where that came within this factor
  // of the lowest error: on a step no size follows, a round can take a cheek from 731 to 3,079 triangles
  // and its gamma mean from 0.935 to 0.920 for 5 % less error, and the bound is missed either way.
  constexpr double kKeepUnrefinedWithin = 1.25;
  double unrefined_worst = std::numeric_limits<double>::infinity();
  RegionPart unrefined;
  // The spacing each kept candidate's error was sampled at: the note names it, since it can be coarser
  // than the summary's (which a region's Hausdorff distance in the table is sampled at).
  double best_spacing = spacing, unrefined_spacing = spacing;
  // The chart the rounds mesh in: the region's own (conformal, arc or scaled; until a round stalls in the
  // first two), or the scaled chart once the comparison below chose it.
  ChartChoice chart = ChartChoice::automatic;
  // An unrefined mesh in the conformal or arc chart this many times over its bound is compared with the
  // scaled chart's.
  constexpr double kCompareAbove = 2.0, kClearlyLower = 0.75;
  bool compared = false;
  for (;;) {
    check_progress(progress);
    RegionPart& part = parts[std::size_t(region)];
    const TriangleMesh m = part_mesh(part, region, nullptr);
    std::vector<double> error = triangle_errors(m, *surface, -1, spacing, options.threads);
    auto worst_it = std::max_element(error.begin(), error.end());
    if (worst_it != error.end() && *worst_it <= bound && *worst_it > kConfirmAbove * bound &&
        spacing > summary_spacing) {
      spacing = summary_spacing;
      error = triangle_errors(m, *surface, -1, spacing, options.threads);
      worst_it = std::max_element(error.begin(), error.end());
    }
    const double worst = worst_it == error.end() ? 0.0 : *worst_it;
    part.report.error_mm = worst;
    part.report.refinements = rounds;
    if (worst <= bound) return;
    if (rounds == 0 && !compared && part.report.arc_chart && worst > kCompareAbove * bound) {
      // The conformal or arc chart's unrefined mesh far over the bound: the scaled chart's is built too,
      // and goes on instead where its error is clearly lower (measured again as the loop begins). Where a
      // ledge's step crosses the columns (the nose's flanks and underside), the arc chart can leave a wider
      // triangle over it than the scaled chart does, which no round then repairs; where both are about as
      // far (an ear's bowl), the arc chart's better shaped triangles stay.
      compared = true;
      RegionPart charted;
      std::swap(charted, part);  // `part` stays this region's slot, which the scaled chart's run fills
      valid_front_mesh(region, size, ChartChoice::scaled);
      RegionPart& plain = parts[std::size_t(region)];
      plain.report.error_bound_mm = bound;
      if (plain.report.meshed) {
        // At twice the spacing: a quarter of the samples, enough to tell a step left open from one that
        // is not (the nose's 31 mm against 14 mm); the loop measures the one that goes on at its spacing.
        const std::vector<double> plain_error =
            triangle_errors(part_mesh(plain, region, nullptr), *surface, -1, 2 * spacing, options.threads);
        const auto plain_worst = std::max_element(plain_error.begin(), plain_error.end());
        if (plain_worst != plain_error.end() && *plain_worst < kClearlyLower * worst) {
          chart = ChartChoice::scaled;
          continue;
        }
      }
      parts[std::size_t(region)] = std::move(charted);  // `m` and `error` are still this mesh's
    }
    if (rounds == 0) first_triangles = m.triangles.size();
    if (rounds == 0) {
      unrefined_worst = worst;
      unrefined = part;
      unrefined_spacing = spacing;
    }
    if (worst < best_worst) {
      best_worst = worst;
      best = part;
      best_spacing = spacing;
    }
    const auto& wt = m.triangles[std::size_t(worst_it - error.begin())];
    const Vec2 at = m.uv[std::size_t(wt[0])];
    const int on_boundary = int(part.nodes[std::size_t(wt[0])].global >= 0) +
                            int(part.nodes[std::size_t(wt[1])].global >= 0) +
                            int(part.nodes[std::size_t(wt[2])].global >= 0);
    // What lies across the boundary the worst triangle sits on: the region sharing the segment that holds
    // two of its nodes, so the note names the neighbour (or the void or hole) whose edge it is.
    auto boundary_blame = [&](int self) -> std::string {
      std::vector<int> ids;
      for (const int n : wt) {
        if (part.nodes[std::size_t(n)].global >= 0) ids.push_back(part.nodes[std::size_t(n)].global);
      }
      for (std::size_t sg = 0; sg < chains.size(); ++sg) {
        const Segment& seg = map->segments[sg];
        if (seg.left_region != self && seg.right_region != self) continue;
        const int held = int(std::count_if(ids.begin(), ids.end(), [&](int id) {
          return std::find(chains[sg].begin(), chains[sg].end(), id) != chains[sg].end();
        }));
        if (held < 2) continue;
        const int other = seg.left_region == self ? seg.right_region : seg.left_region;
        if (other < 0 || other == self) break;
        const Region& o = map->regions[std::size_t(other)];
        if (o.meshed()) {
          return fmt::format(
              ", on its boundary with region '{}', whose nodes both regions share and "
              "refinement does not move",
              o.name);
        }
        return fmt::format(", on the edge of the {} '{}', whose nodes refinement does not move",
                           o.role_name(), o.name);
      }
      return ", on the region's boundary, whose nodes refinement does not move";
    };
    auto stop = [&](const std::string& why) {
      // Named from this round's part, whose nodes the worst triangle indexes, before an earlier one
      // replaces it.
      const std::string blame = on_boundary >= 2 ? boundary_blame(region) : std::string();
      const double lowest = std::min(best_worst, worst);
      const bool within =
          rounds > 0 && unrefined_worst <= kKeepUnrefinedWithin * lowest && unrefined_worst > lowest;
      double kept_spacing = spacing;
      if (within) {
        // The unrefined mesh came nearly as close: it is kept, with its fewer and better shaped triangles.
        parts[std::size_t(region)] = std::move(unrefined);
        kept_spacing = unrefined_spacing;
      } else if (best_worst < worst) {
        // An earlier round came closer to the bound: that mesh is kept.
        parts[std::size_t(region)] = std::move(best);
        kept_spacing = best_spacing;
      }
      RegionPart& kept = parts[std::size_t(region)];
      const std::size_t kept_rounds = kept.report.refinements;
      kept.report.error_note = fmt::format(
          "region '{}' (id {}): error {} mm (sampled every {:.2f} mm) still above its bound {:g} mm after {} "
          "refinement{} ({}; worst triangle at ({:.1f}, {:.1f}){}){}",
          reg.name, region, above_bound(kept.report.error_mm, bound), kept_spacing, bound, rounds,
          rounds == 1 ? "" : "s", why, at.x(), at.y(), blame,
          kept_rounds == rounds ? std::string()
          : within
              ? fmt::format("; the unrefined mesh, whose error this is, came within {:g} % of the lowest "
                            "({:.2f} mm) and is kept",
                            std::round((kKeepUnrefinedWithin - 1) * 100), lowest)
          : kept_rounds == 0
              ? std::string("; the unrefined mesh, whose error this is, came closest and is kept")
              : fmt::format("; the mesh after {} refinement{}, whose error this is, came closest and is kept",
                            kept_rounds, kept_rounds == 1 ? "" : "s"));
    };
    if (rounds >= std::size_t(std::max(0, options.max_refinements))) {
      stop("no refinement rounds left");
      return;
    }
    stalled = worst > 0.9 * last_worst ? stalled + 1 : 0;
    if (stalled >= 1 && chart != ChartChoice::scaled && part.report.arc_chart) {
      // A round in the conformal or arc chart that did not lower the worst error: on the arc chart, the
      // step it sits on crosses the columns (a corner where a ledge changes rows), which that chart does
      // not hold. The next rounds are meshed in the scaled chart, which refinement can fill there.
      chart = ChartChoice::scaled;
      stalled = 0;
    } else if (stalled >= 2) {
      // Two rounds of smaller triangles did not bring the worst error down: a step in the scan (an occluded
      // flank) that no size follows, so further rounds would only add triangles.
      stop(
          "the last two rounds did not lower the worst error: a step in the scan the triangles do not "
          "follow");
      return;
    }
    last_worst = std::min(last_worst, worst);
    std::size_t lowered = 0, steps = 0;
    for (std::size_t t = 0; t < error.size(); ++t) {
      if (!(error[t] > bound)) continue;
      const auto& tri = m.triangles[t];
      const Vec3 &a = m.xyz[std::size_t(tri[0])], &b = m.xyz[std::size_t(tri[1])],
                 &c = m.xyz[std::size_t(tri[2])];
      const Vec2 ua = m.uv[std::size_t(tri[0])];
      const Vec2 ub = unwrapped_near(m.uv[std::size_t(tri[1])], ua, period);
      const Vec2 uc = unwrapped_near(m.uv[std::size_t(tri[2])], ua, period);
      const Vec2 centre = (ua + ub + uc) / 3.0;
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      const double now = std::min(size.at(centre), longest);
      if (error[t] > longest) {
        // Farther from the surface than the triangle is long: not a curve a smaller triangle follows but a
        // step in the scan (an occluded flank), which refinement would only fill with triangles.
        ++steps;
        continue;
      }
      const double factor = std::clamp(0.7 * std::sqrt(bound / error[t]), 0.5, 0.6);
      const double want = std::max(floor_mm, now * factor);
      // At the centre and the corners, so the smaller size covers the whole triangle and not a point.
      for (const Vec2& p : {centre, ua, ub, uc}) {
        if (want < 0.95 * size.at(p)) {
          size.lower(p, want);
          ++lowered;
        }
      }
    }
    if (lowered == 0) {
      stop(steps > 0
               ? fmt::format("{} triangle{} over the bound lie across a step in the scan, farther from "
                             "it than they are long, which smaller triangles do not follow",
                             steps, steps == 1 ? "" : "s")
               : fmt::format("the triangles over the bound are at the smallest edge, {:.2f} mm", floor_mm));
      return;
    }
    if (double(m.triangles.size()) > options.max_refinement_growth * double(first_triangles)) {
      // One round can take a region far past the cap (the lowered sizes compound around a step), so the
      // note says how far it went.
      stop(
          fmt::format("the last round took it to {:.1f} times its unrefined triangle count, past the cap of "
                      "{:g}",
                      double(m.triangles.size()) / double(first_triangles), options.max_refinement_growth));
      return;
    }
    size.settle();
    // The round's triangle count, predicted from the lowered size field over this round's mesh: a round
    // past the cap is not run, since checked after it, it would have cost the most of all rounds first.
    double predicted = 0;
    for (const auto& tri : m.triangles) {
      const Vec2 ua = m.uv[std::size_t(tri[0])];
      predicted += wanted_triangles(
          *surface, size,
          {ua, unwrapped_near(m.uv[std::size_t(tri[1])], ua, period),
           unwrapped_near(m.uv[std::size_t(tri[2])], ua, period)},
          {m.xyz[std::size_t(tri[0])], m.xyz[std::size_t(tri[1])], m.xyz[std::size_t(tri[2])]}, kWantedDepth);
    }
    if (kFrontShareOfWanted * predicted > options.max_refinement_growth * double(first_triangles)) {
      stop(fmt::format(
          "the next round would take it to about {:.1f} times its unrefined triangle count, past "
          "the cap of {:g}",
          kFrontShareOfWanted * predicted / double(first_triangles), options.max_refinement_growth));
      return;
    }
    RegionPart previous = std::move(part);
    valid_front_mesh(region, size, chart);
    ++rounds;
    RegionPart& next = parts[std::size_t(region)];
    next.report.error_bound_mm = bound;
    if (!next.report.meshed) {
      // A denser mesh that cannot be built (the front no longer closes): keep the last one that was.
      const std::string why = next.report.failure;
      parts[std::size_t(region)] = std::move(previous);
      parts[std::size_t(region)].report.refinements = rounds - 1;
      parts[std::size_t(region)].report.error_note = fmt::format(
          "region '{}' (id {}): error {:.2f} mm (sampled every {:.2f} mm) above its bound {:g} mm; "
          "refining further failed ({}), so the mesh before that round is kept",
          reg.name, region, worst, spacing, bound, why);
      return;
    }
  }
}

}  // namespace scanmesh::meshing

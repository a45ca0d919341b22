// Labels, settings, measures and diagnostics of a decomposition.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <unordered_map>

#include "region_internal.hpp"

namespace scanmesh::meshing {

const char* to_string(SegmentKind kind) noexcept {
  switch (kind) {
    case SegmentKind::line:
      return "line";
    case SegmentKind::border:
      return "border";
    case SegmentKind::void_edge:
      return "void-edge";
  }
  return "line";
}

const char* to_string(BoundaryCycle::Kind kind) noexcept {
  switch (kind) {
    case BoundaryCycle::Kind::outer:
      return "outer";
    case BoundaryCycle::Kind::inner:
      return "inner";
    case BoundaryCycle::Kind::wrap:
      return "wrap";
  }
  return "outer";
}

const char* to_string(Diagnostic::Code code) noexcept {
  switch (code) {
    case Diagnostic::Code::close_segments:
      return "close-segments";
    case Diagnostic::Code::small_region:
      return "small-region";
    case Diagnostic::Code::zero_length_piece:
      return "zero-length-piece";
    case Diagnostic::Code::overlapping_lines:
      return "overlapping-lines";
    case Diagnostic::Code::label_outside:
      return "label-outside";
    case Diagnostic::Code::duplicate_label:
      return "duplicate-label";
    case Diagnostic::Code::line_outside:
      return "line-outside";
    case Diagnostic::Code::line_in_void:
      return "line-in-void";
    case Diagnostic::Code::long_way_round:
      return "long-way-round";
    case Diagnostic::Code::snapped_endpoint:
      return "snapped-endpoint";
  }
  return "unknown";
}

int RegionMap::region_at_cell(int iu, int iv) const noexcept {
  if (iv < 0 || iv >= n_height || n_angle <= 0) return -1;
  const int u = ((iu % n_angle) + n_angle) % n_angle;
  return cell_region[std::size_t(iv) * std::size_t(n_angle) + std::size_t(u)];
}

const Region* RegionMap::find_region(std::string_view name) const noexcept {
  for (const auto& r : regions) {
    if (r.name == name) return &r;
  }
  return nullptr;
}

bool RegionMap::has_errors() const noexcept {
  return std::any_of(diagnostics.begin(), diagnostics.end(),
                     [](const Diagnostic& d) { return d.severity == Diagnostic::Severity::error; });
}

std::size_t RegionMap::diagnostics_of(int id) const noexcept {
  return std::size_t(std::count_if(diagnostics.begin(), diagnostics.end(), [id](const Diagnostic& d) {
    return std::find(d.regions.begin(), d.regions.end(), id) != d.regions.end();
  }));
}

namespace detail {
namespace {

// Points along a segment at most `step` grid units apart, u unwrapped.
std::vector<Vec2> densify(const std::vector<Vec2>& pts, double step) {
  std::vector<Vec2> out;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const int n = std::max(1, int(std::ceil((pts[i + 1] - pts[i]).norm() / step)));
    for (int k = 0; k < n; ++k) out.push_back(pts[i] + (pts[i + 1] - pts[i]) * (double(k) / n));
  }
  if (!pts.empty()) out.push_back(pts.back());
  return out;
}

double mean_v(const RegionMap& map, const BoundaryCycle& c) {
  double sum = 0;
  std::size_t n = 0;
  for (const auto& use : c.uses) {
    for (const Vec2& p : map.segments[std::size_t(use.segment)].points) {
      sum += p.y();
      ++n;
    }
  }
  return n ? sum / double(n) : 0.0;
}

}  // namespace

std::optional<double> area_element(const ScanGrid& g, int iu, int iv) {
  if (!g.valid(iu, iv)) return std::nullopt;
  const double r = g.radius(iu, iv);
  const auto& m = g.metadata();
  // Central differences, one-sided at the edge of the valid area (a void's edge is often steep).
  auto diff = [&](bool ok_a, double a, bool ok_b, double b, double span) {
    if (ok_a && ok_b) return (b - a) / span;
    if (ok_b) return (b - r) / (0.5 * span);
    if (ok_a) return (r - a) / (0.5 * span);
    return 0.0;
  };
  const int up = std::min(iv + 1, g.n_height() - 1), down = std::max(iv - 1, 0);
  const double r_u =
      diff(g.valid(iu - 1, iv), g.radius(iu - 1, iv), g.valid(iu + 1, iv), g.radius(iu + 1, iv), 2.0);
  const double r_v = up > down ? diff(g.valid(iu, down) && down < iv, g.radius(iu, down),
                                      g.valid(iu, up) && up > iv, g.radius(iu, up), double(up - down))
                               : 0.0;
  const double E = r_u * r_u + r * r * m.angle_step_rad * m.angle_step_rad;
  const double G = r_v * r_v + m.height_step_mm * m.height_step_mm;
  const double F = r_u * r_v;
  return std::sqrt(std::max(0.0, E * G - F * F));
}

std::vector<BoundaryCycle> split_cycles(const RegionMap& map, const std::vector<SegmentUse>& uses,
                                        double n_angle) {
  std::vector<BoundaryCycle> out;
  if (uses.empty()) return out;
  auto start_of = [&](const SegmentUse& u) {
    const Segment& s = map.segments[std::size_t(u.segment)];
    return u.forward ? s.start : s.end;
  };
  auto end_of = [&](const SegmentUse& u) {
    const Segment& s = map.segments[std::size_t(u.segment)];
    return u.forward ? s.end : s.start;
  };
  // Chains of uses that meet, cut where a removed internal chain left a break; the first chain starts
  // after a break so that chains are in walking order.
  std::size_t first = 0;
  for (std::size_t i = 0; i < uses.size(); ++i) {
    if (end_of(uses[i]) != start_of(uses[(i + 1) % uses.size()])) {
      first = (i + 1) % uses.size();
      break;
    }
  }
  std::vector<std::vector<SegmentUse>> chains(1);
  for (std::size_t k = 0; k < uses.size(); ++k) {
    const SegmentUse& u = uses[(first + k) % uses.size()];
    if (!chains.back().empty() && end_of(chains.back().back()) != start_of(u)) chains.emplace_back();
    chains.back().push_back(u);
  }
  // Join chains into closed cycles, innermost first: a chain closes the run of chains on the stack that
  // begins where it ends.
  std::vector<std::vector<SegmentUse>> stack;
  std::vector<std::vector<SegmentUse>> cycles;
  for (auto& c : chains) {
    stack.push_back(std::move(c));
    const int e = end_of(stack.back().back());
    for (std::size_t j = stack.size(); j-- > 0;) {
      if (start_of(stack[j].front()) != e) continue;
      std::vector<SegmentUse> cycle;
      for (std::size_t k = j; k < stack.size(); ++k)
        cycle.insert(cycle.end(), stack[k].begin(), stack[k].end());
      stack.resize(j);
      cycles.push_back(std::move(cycle));
      break;
    }
  }
  for (auto& c : stack) cycles.push_back(std::move(c));  // cannot happen for a traced face; kept, not lost
  for (auto& c : cycles) {
    double du = 0.0, area2 = 0.0;
    Vec2 at(0, 0);
    for (const auto& u : c) {
      const auto& pts = map.segments[std::size_t(u.segment)].points;
      for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        const Vec2 d =
            u.forward ? Vec2(pts[i + 1] - pts[i]) : Vec2(pts[pts.size() - 2 - i] - pts[pts.size() - 1 - i]);
        area2 += at.x() * d.y() - at.y() * d.x();
        at += d;
        du += d.x();
      }
    }
    BoundaryCycle bc;
    bc.kind = std::lround(du / n_angle) != 0 ? BoundaryCycle::Kind::wrap
              : area2 > 0                    ? BoundaryCycle::Kind::outer
                                             : BoundaryCycle::Kind::inner;
    bc.uses = std::move(c);
    out.push_back(std::move(bc));
  }
  return out;
}

void finish_regions(RegionMap& map, const LineSet& set, const ScanGrid* grid, const Surface* surface,
                    const DecomposeOptions& opt, const std::function<std::optional<int>(Vec2)>& locate) {
  // Void regions: bounded by a void edge, with more samples off the surface than inside it. Void contours
  // run along samples (void_contours), so a sample on one may fall in either region; only samples whose
  // cells are all undefined, or all defined, count.
  if (grid != nullptr) {
    const int na = grid->n_angle(), nh = grid->n_height();
    auto quad = [&](int qu, int qv) { return covered_cell(*grid, qu, qv); };
    std::vector<std::size_t> void_cells(map.regions.size(), 0), solid_cells(map.regions.size(), 0);
    for (int iv = 0; iv < nh; ++iv) {
      for (int iu = 0; iu < na; ++iu) {
        const int r = map.cell_region[std::size_t(iv) * std::size_t(na) + std::size_t(iu)];
        if (r < 0) continue;
        int defined = 0, cells = 0;
        for (int qv = std::max(0, iv - 1); qv <= std::min(iv, nh - 2); ++qv) {
          for (int qu = iu - 1; qu <= iu; ++qu) {
            ++cells;
            defined += quad(qu, qv) ? 1 : 0;
          }
        }
        if (defined == 0) ++void_cells[std::size_t(r)];
        if (cells > 0 && defined == cells) ++solid_cells[std::size_t(r)];
      }
    }
    // Which side of its void edges a region lies on, where it holds no sample to say (a sliver of a void
    // that a line cuts off, thinner than a cell): the quads just beside each piece of the edge, on the
    // region's side, off the surface or on it.
    const auto void_side = [&](const Region& r) {
      int off = 0, on = 0;
      for (const auto& b : r.boundaries)
        for (const auto& use : b.uses) {
          const Segment& seg = map.segments[std::size_t(use.segment)];
          if (seg.kind != SegmentKind::void_edge || seg.left_region == seg.right_region) continue;
          const double side = seg.left_region == r.id ? 1.0 : -1.0;
          for (std::size_t k = 0; k + 1 < seg.points.size(); ++k) {
            const Vec2 d = seg.points[k + 1] - seg.points[k];
            if (!(d.norm() > 1e-9)) continue;
            const Vec2 probe =
                0.5 * (seg.points[k] + seg.points[k + 1]) + 0.3 * side * Vec2(-d.y(), d.x()) / d.norm();
            (covered_cell(*grid, int(std::floor(probe.x())), int(std::floor(probe.y()))) ? on : off) += 1;
          }
        }
      return off > on;
    };
    // A region that holds no sample and has no void edge (lines drawn through a void, or on its edge): it is
    // a void where most of its boundary lies off the surface -- the quads its segments run through.
    const auto lines_off_surface = [&](const Region& r) {
      int off = 0, on = 0;
      for (const auto& b : r.boundaries)
        for (const auto& use : b.uses)
          for (const Vec2& p : densify(map.segments[std::size_t(use.segment)].points, 0.5)) {
            // On the surface where any quad holding the point is covered: a line along the last valid
            // column runs on the edge of its quads, where the surface is still defined.
            bool covered = false;
            for (const double du : {-1e-9, 1e-9})
              for (const double dv : {-1e-9, 1e-9})
                covered =
                    covered || covered_cell(*grid, int(std::floor(p.x() + du)), int(std::floor(p.y() + dv)));
            (covered ? on : off) += 1;
          }
      return off > on;
    };
    for (auto& r : map.regions) {
      bool void_bounded = false;
      for (const auto& b : r.boundaries) {
        for (const auto& use : b.uses)
          void_bounded |= map.segments[std::size_t(use.segment)].kind == SegmentKind::void_edge;
      }
      const std::size_t off = void_cells[std::size_t(r.id)], on = solid_cells[std::size_t(r.id)];
      r.is_void = (void_bounded || on == 0) && off > on;
      if (!r.is_void && void_bounded && on == 0 && off == 0) r.is_void = void_side(r);
      if (!r.is_void && !void_bounded && on == 0 && off == 0) r.is_void = lines_off_surface(r);
    }
  }
  // Lines drawn where the scan has no surface: every segment of the line between two voids (above the top
  // of a head, say), so it shapes no edge of the mesh. Said once per line, since nothing else would.
  for (int l = 0; l < int(set.lines.size()); ++l) {
    std::vector<int> held;
    bool shapes = false;
    for (int sg = 0; sg < int(map.segments.size()); ++sg) {
      const Segment& seg = map.segments[std::size_t(sg)];
      if (seg.kind != SegmentKind::line ||
          std::find(seg.lines.begin(), seg.lines.end(), l) == seg.lines.end())
        continue;
      held.push_back(sg);
      for (const int side : {seg.left_region, seg.right_region}) {
        shapes = shapes || (side >= 0 && !map.regions[std::size_t(side)].is_void);
      }
    }
    if (held.empty() || shapes) continue;
    map.diagnostics.push_back(
        {Diagnostic::Severity::warning,
         Diagnostic::Code::line_in_void,
         fmt::format("line \"{}\" lies in a void area of the scan over its whole length, "
                     "where there is no surface: it shapes no edge of the mesh",
                     set.lines[std::size_t(l)].id),
         {},
         held,
         {l}});
  }
  // Labels.
  for (int k = 0; k < int(set.regions.size()); ++k) {
    const RegionSettings& s = set.regions[std::size_t(k)];
    const std::string what =
        s.name.empty() ? fmt::format("label {}", k) : fmt::format("label \"{}\"", s.name);
    const auto r = locate(s.label);
    if (!r || *r < 0) {
      map.diagnostics.push_back(
          {Diagnostic::Severity::warning,
           Diagnostic::Code::label_outside,
           fmt::format("{} at ({:.1f}, {:.1f}) lies on a line, not inside a region; it is ignored", what,
                       s.label.x(), s.label.y()),
           {},
           {},
           {}});
      continue;
    }
    Region& region = map.regions[std::size_t(*r)];
    if (region.is_void) {
      map.diagnostics.push_back(
          {Diagnostic::Severity::warning,
           Diagnostic::Code::label_outside,
           fmt::format("{} at ({:.1f}, {:.1f}) lies in a void area of the scan; it is ignored", what,
                       s.label.x(), s.label.y()),
           {*r},
           {},
           {}});
      continue;
    }
    if (region.label) {
      const auto& first = set.regions[std::size_t(*region.label)];
      map.diagnostics.push_back(
          {Diagnostic::Severity::warning,
           Diagnostic::Code::duplicate_label,
           fmt::format("{} is in the same region as label \"{}\"; the first label's settings are used", what,
                       first.name),
           {*r},
           {},
           {}});
      continue;
    }
    region.label = k;
  }
  // Settings.
  for (auto& r : map.regions) {
    const RegionSettings* s = r.label ? &set.regions[std::size_t(*r.label)] : nullptr;
    r.name = s && !s->name.empty() ? s->name : (r.is_void ? "void-" : "region-") + std::to_string(r.id);
    r.role = r.is_void ? RegionRole::hole : s && s->role ? *s->role : set.defaults.role;
    r.target_edge_mm = s && s->target_edge_mm ? *s->target_edge_mm : set.defaults.target_edge_mm;
    r.max_error_mm = s && s->max_error_mm ? *s->max_error_mm : set.defaults.max_error_mm;
    r.seed = s && s->seed ? *s->seed : set.defaults.seed;
    // Outer boundary first (wrap cycles lowest first), holes after.
    std::stable_sort(
        r.boundaries.begin(), r.boundaries.end(), [&](const BoundaryCycle& a, const BoundaryCycle& b) {
          auto rank = [](BoundaryCycle::Kind k) { return k == BoundaryCycle::Kind::inner ? 1 : 0; };
          if (rank(a.kind) != rank(b.kind)) return rank(a.kind) < rank(b.kind);
          if (a.kind == BoundaryCycle::Kind::wrap && b.kind == BoundaryCycle::Kind::wrap)
            return mean_v(map, a) < mean_v(map, b);
          return false;
        });
  }
  // Lines drawn on top of each other.
  std::map<std::vector<int>, std::vector<int>> overlaps;
  for (int s = 0; s < int(map.segments.size()); ++s) {
    if (map.segments[std::size_t(s)].lines.size() > 1)
      overlaps[map.segments[std::size_t(s)].lines].push_back(s);
  }
  for (const auto& [lines, segs] : overlaps) {
    std::string names;
    for (int l : lines) names += (names.empty() ? "\"" : ", \"") + set.lines[std::size_t(l)].id + "\"";
    map.diagnostics.push_back({Diagnostic::Severity::warning,
                               Diagnostic::Code::overlapping_lines,
                               fmt::format("lines {} run along the same path in {} segment{}; draw it once",
                                           names, segs.size(), segs.size() == 1 ? "" : "s"),
                               {},
                               segs,
                               lines});
  }
  if (surface == nullptr) return;

  // Measures on the surface.
  auto position = [&](const Vec2& uv) {
    return surface->position(uv.x(), std::clamp(uv.y(), 0.0, double(map.n_height - 1)));
  };
  std::vector<std::vector<std::pair<Vec2, Vec3>>> samples(map.segments.size());
  for (std::size_t s = 0; s < map.segments.size(); ++s) {
    Segment& seg = map.segments[s];
    bool have_last = false;
    Vec3 last = Vec3::Zero();
    for (const Vec2& uv : densify(seg.points, 0.5)) {
      const auto p = position(uv);
      if (p && have_last) seg.length_mm += (*p - last).norm();
      if (p) {
        samples[s].emplace_back(uv, *p);
        last = *p;
      }
      have_last = p.has_value();
    }
  }
  for (auto& r : map.regions) {
    for (const auto& b : r.boundaries) {
      for (const auto& use : b.uses) r.boundary_length_mm += map.segments[std::size_t(use.segment)].length_mm;
    }
  }
  // Area: the area element sqrt(EG - F^2) at each valid cell. On a scan it comes from central differences
  // of the samples (the interpolated surface agrees to O(h^2) and costs a 4 x 4 stencil per cell).
  for (int iv = 0; iv < map.n_height; ++iv) {
    for (int iu = 0; iu < map.n_angle; ++iu) {
      const int r = map.cell_region[std::size_t(iv) * std::size_t(map.n_angle) + std::size_t(iu)];
      if (r < 0) continue;
      std::optional<double> element;
      if (grid != nullptr) {
        element = detail::area_element(*grid, iu, iv);
      } else if (const auto p = surface->evaluate(iu, iv)) {
        element = std::sqrt(std::max(0.0, p->E * p->G - p->F * p->F));
      }
      if (element) map.regions[std::size_t(r)].area_mm2 += *element;
    }
  }
  // A region narrower than a cell holds no cell's centre (two rings half a row apart): its area is its
  // boundary's own in index space, the integral of -v du round its cycles (u kept continuous along each:
  // a segment's points already are, and each segment is shifted by whole turns to start where the one
  // before it ended; so a band's two wrap cycles give the strip between them), times the mean area element
  // where its boundary runs. Counted as no area, it was refused as two segments lying on each other.
  const auto element_at = [&](const Vec2& uv) -> std::optional<double> {
    int iu = int(std::lround(uv.x())) % map.n_angle;
    if (iu < 0) iu += map.n_angle;
    const int iv = std::clamp(int(std::lround(uv.y())), 0, map.n_height - 1);
    if (grid != nullptr) return detail::area_element(*grid, iu, iv);
    if (const auto p = surface->evaluate(iu, iv)) return std::sqrt(std::max(0.0, p->E * p->G - p->F * p->F));
    return std::nullopt;
  };
  // A region's area from its outline, and the mean area of a grid cell along it (mm^2 per cell).
  const auto outline = [&](const Region& r) -> std::pair<double, double> {
    double integral = 0, elements = 0;
    std::size_t counted = 0;
    for (const BoundaryCycle& cycle : r.boundaries) {
      bool have = false;
      Vec2 last = Vec2::Zero();
      for (const SegmentUse& use : cycle.uses) {
        const std::vector<Vec2>& pts = map.segments[std::size_t(use.segment)].points;
        if (pts.empty()) continue;
        const Vec2& start = use.forward ? pts.front() : pts.back();
        const double shift = have ? std::round((last.x() - start.x()) / map.n_angle) * map.n_angle : 0.0;
        for (std::size_t k = 0; k < pts.size(); ++k) {
          Vec2 p = pts[use.forward ? k : pts.size() - 1 - k];
          p.x() += shift;
          if (have) integral -= (p.x() - last.x()) * 0.5 * (p.y() + last.y());
          if (const auto e = element_at(p)) {
            elements += *e;
            ++counted;
          }
          last = p;
          have = true;
        }
      }
    }
    if (counted == 0) return {0.0, 0.0};
    const double cell = elements / double(counted);
    return {std::abs(integral) * cell, cell};
  };
  for (auto& r : map.regions)
    if (!(r.area_mm2 > 0) && !r.is_void) r.area_mm2 = outline(r).first;
  // Slivers of the voids: where a line runs beside a void of the scan, the strip between them is a region
  // of its own, often under a cell wide (the void's edge follows the cells, the line does not). Unnamed,
  // smaller than one triangle of its edge and narrower than a cell and a half (twice its area over its
  // boundary's length; its area from its outline, which the cells it holds cannot measure at that width),
  // it has no triangle worth making: it is left open with the void (a hole), and the operator told so. A
  // wider region keeps its surface, however large its edge.
  for (auto& r : map.regions) {
    if (r.is_void || r.label || r.role == RegionRole::hole) continue;
    const auto [area, cell] = outline(r);
    if (!(area < std::sqrt(3.0) / 4.0 * r.target_edge_mm * r.target_edge_mm)) continue;
    // The boundary's length is measured on the surface, so a part of it off the surface (in the void) adds
    // nothing: it is at least the circumference of a disk of the region's area.
    const double perimeter = std::max(r.boundary_length_mm, 2.0 * std::sqrt(std::numbers::pi * area));
    if (!(perimeter > 0) || !(2 * area / perimeter < 1.5 * std::sqrt(cell))) continue;
    int by_void = -1;
    for (const BoundaryCycle& cycle : r.boundaries)
      for (const SegmentUse& use : cycle.uses) {
        const Segment& seg = map.segments[std::size_t(use.segment)];
        const int other = seg.left_region == r.id ? seg.right_region : seg.left_region;
        if (other >= 0 && map.regions[std::size_t(other)].is_void) by_void = other;
      }
    if (by_void < 0) continue;
    r.role = RegionRole::hole;
    // The cells it holds cannot measure it at that width: the table says what the rule saw.
    r.area_mm2 = area;
    map.diagnostics.push_back(
        {Diagnostic::Severity::warning,
         Diagnostic::Code::small_region,
         fmt::format("region \"{}\" beside the void \"{}\" covers {:.1f} mm^2, less than one "
                     "triangle of its {:.2f} mm edge: it is left open with the void (name it with a label to "
                     "mesh it)",
                     r.name, map.regions[std::size_t(by_void)].name, area, r.target_edge_mm),
         {r.id},
         {},
         {}});
  }
  // Small regions.
  for (const auto& r : map.regions) {
    if (r.is_void || r.role == RegionRole::hole) continue;
    const double triangle = std::sqrt(3.0) / 4.0 * r.target_edge_mm * r.target_edge_mm;
    if (r.area_mm2 < opt.small_region_triangles * triangle) {
      map.diagnostics.push_back(
          {Diagnostic::Severity::warning,
           Diagnostic::Code::small_region,
           fmt::format("region \"{}\" covers {:.1f} mm^2, less than {:.0f} triangles of its {:.2f} mm "
                       "edge; merge it or lower its edge length",
                       r.name, r.area_mm2, opt.small_region_triangles, r.target_edge_mm),
           {r.id},
           {},
           {}});
    }
  }
  // Closely neighboured segments: a spatial hash of 3D samples.
  auto target_of = [&](const Segment& s) {
    double h = std::numeric_limits<double>::infinity();
    for (int r : {s.left_region, s.right_region}) {
      if (r >= 0 && !map.regions[std::size_t(r)].is_void)
        h = std::min(h, map.regions[std::size_t(r)].target_edge_mm);
    }
    return h;
  };
  double cell = 0.0;
  for (const auto& s : map.segments) {
    const double h = target_of(s);
    if (std::isfinite(h)) cell = std::max(cell, opt.close_factor * h);
  }
  if (!(cell > 0.0)) return;
  auto key = [&](const Vec3& p) {
    return std::array<long, 3>{long(std::floor(p.x() / cell)), long(std::floor(p.y() / cell)),
                               long(std::floor(p.z() / cell))};
  };
  struct KeyHash {
    std::size_t operator()(const std::array<long, 3>& k) const noexcept {
      return std::size_t(k[0] * 73856093L ^ k[1] * 19349663L ^ k[2] * 83492791L);
    }
  };
  std::unordered_map<std::array<long, 3>, std::vector<std::pair<int, int>>, KeyHash> hash;
  for (int s = 0; s < int(samples.size()); ++s) {
    for (int i = 0; i < int(samples[std::size_t(s)].size()); ++i)
      hash[key(samples[std::size_t(s)][std::size_t(i)].second)].emplace_back(s, i);
  }
  std::vector<std::optional<Vec3>> endpoint_xyz;
  for (const auto& e : map.endpoints) endpoint_xyz.push_back(position(e.uv));
  std::map<std::pair<int, int>, double> close;
  for (int s = 0; s < int(samples.size()); ++s) {
    const Segment& a = map.segments[std::size_t(s)];
    for (const auto& [uv, p] : samples[std::size_t(s)]) {
      const auto k = key(p);
      for (long dx = -1; dx <= 1; ++dx) {
        for (long dy = -1; dy <= 1; ++dy) {
          for (long dz = -1; dz <= 1; ++dz) {
            auto it = hash.find({k[0] + dx, k[1] + dy, k[2] + dz});
            if (it == hash.end()) continue;
            for (const auto& [t, j] : it->second) {
              if (t <= s) continue;
              const Segment& b = map.segments[std::size_t(t)];
              const double limit = opt.close_factor * std::min(target_of(a), target_of(b));
              const Vec3& q = samples[std::size_t(t)][std::size_t(j)].second;
              const double d = (p - q).norm();
              if (!(d < limit)) continue;
              // Near an endpoint both segments share, closeness is the junction itself.
              bool near_shared = false;
              for (int e : {a.start, a.end}) {
                if (e != b.start && e != b.end) continue;
                const auto& pe = endpoint_xyz[std::size_t(e)];
                if (pe && ((p - *pe).norm() < 2.0 * limit || (q - *pe).norm() < 2.0 * limit))
                  near_shared = true;
              }
              if (near_shared) continue;
              auto [c, fresh] = close.try_emplace({s, t}, d);
              if (!fresh) c->second = std::min(c->second, d);
            }
          }
        }
      }
    }
  }
  for (const auto& [pair, d] : close) {
    const Segment& a = map.segments[std::size_t(pair.first)];
    const Segment& b = map.segments[std::size_t(pair.second)];
    std::vector<int> regions;
    for (int r : {a.left_region, a.right_region, b.left_region, b.right_region}) {
      if (r >= 0 && std::find(regions.begin(), regions.end(), r) == regions.end()) regions.push_back(r);
    }
    std::vector<int> lines = a.lines;
    lines.insert(lines.end(), b.lines.begin(), b.lines.end());
    map.diagnostics.push_back(
        {Diagnostic::Severity::warning,
         Diagnostic::Code::close_segments,
         fmt::format("segments {} and {} come within {:.2f} mm of each other, closer than their "
                     "regions' edge lengths allow; move the lines apart or lower the edge length",
                     pair.first, pair.second, d),
         regions,
         {pair.first, pair.second},
         lines});
  }
}

}  // namespace detail
}  // namespace scanmesh::meshing

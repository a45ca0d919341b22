// The decomposition of animation lines into segments and regions on the cylinder.
//
// The cylinder is cut open along a vertical line u = cut (chosen so that no line vertex lies on it) into the
// strip [cut, cut + n_angle) x [0, n_height - 1]. CGAL's Arrangement_2 with exact constructions splits every
// line at every intersection in that strip; the faces left and right of the cut are then glued back together
// (union-find over matching intervals of the two cut edges), and a half-edge structure over the glued graph
// gives the boundary cycles, which cross the cut freely. So nothing of the cut shows in the result.
#include <CGAL/Arr_consolidated_curve_data_traits_2.h>
#include <CGAL/Arr_extended_dcel.h>
#include <CGAL/Arr_naive_point_location.h>
#include <CGAL/Arr_segment_traits_2.h>
#include <CGAL/Arrangement_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Snap_rounding_2.h>
#include <CGAL/Snap_rounding_traits_2.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <list>
#include <map>
#include <numeric>

#include "region_internal.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing {
namespace {

using K = CGAL::Exact_predicates_exact_constructions_kernel;
using FT = K::FT;
using Pt = K::Point_2;
using SegTraits = CGAL::Arr_segment_traits_2<K>;
using Traits = CGAL::Arr_consolidated_curve_data_traits_2<SegTraits, int>;
using Dcel = CGAL::Arr_extended_dcel<Traits, int, int, int>;
using Arr = CGAL::Arrangement_2<Traits, Dcel>;

// Every arrangement vertex is snapped to a multiple of this (grid units): far below what anyone draws or
// the mesher resolves (a thousandth of a cell, about a micrometre on the head), far above rounding.
constexpr double kPixel = 1.0 / 1024.0;

// Curve data: what an arrangement edge comes from.
constexpr int kSeamSource = 0;
constexpr int kBottomSource = 1;
constexpr int kTopSource = 2;
constexpr int kFirstLineSource = 3;  // line i is kFirstLineSource + i; void contours follow the lines

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(std::size_t(n)) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[std::size_t(x)] != x)
      x = parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::size_t(std::max(a, b))] = std::min(a, b);
  }
};

// A half-edge of the glued (cylinder) graph. Every arrangement edge except the cut's own edges is one pair.
struct CylHalfEdge {
  int from = -1, to = -1;  // cylinder vertices
  int twin = -1;
  int next = -1;    // next half-edge with the same region on the left
  int region = -1;  // region on the left (-1: outside the grid)
  K::Vector_2 dir;  // exact direction leaving `from`
  Vec2 a, b;        // strip coordinates of from and to
  std::vector<int> sources;
  int segment = -1;
  bool forward = true;
};

struct CylVertex {
  Vec2 uv;                // strip coordinates of one of its arrangement vertices
  std::vector<int> out;   // outgoing half-edges, sorted counter-clockwise
  bool line_end = false;  // an open line ends here
  bool endpoint = false;
};

double to_double(const FT& x) { return CGAL::to_double(x); }

}  // namespace

RegionMap decompose_regions(const LineSet& set, const ScanGrid* grid, const Surface* surface,
                            const DecomposeOptions& opt) {
  if (grid != nullptr && !set.drawn_on(*grid)) {
    throw ArgumentError(fmt::format("the lines were drawn on a {} x {} grid but the scan is {} x {}",
                                    set.n_angle, set.n_height, grid->n_angle(), grid->n_height()));
  }
  RegionMap map;
  map.n_angle = set.n_angle;
  map.n_height = set.n_height;
  const double N = set.n_angle, top = set.n_height - 1;

  // 1. Clean polylines, snapped T-junctions, void contours.
  std::vector<detail::Polyline> polylines = detail::prepare_lines(set, opt, map.diagnostics);
  const std::size_t n_line_sources = set.lines.size();
  if (grid != nullptr) {
    for (auto& contour : detail::void_contours(*grid, opt.min_void_cells))
      polylines.push_back(std::move(contour));
  }
  const double cut = detail::choose_cut(polylines, N, kPixel);

  // 2. The arrangement of the strip.
  // The strip's pieces and what each comes from, before snap rounding.
  std::vector<K::Segment_2> strip_pieces;
  std::vector<int> piece_source;
  auto add_piece = [&](const Pt& a, const Pt& b, int source) {
    strip_pieces.emplace_back(a, b);
    piece_source.push_back(source);
  };
  const FT fcut(cut), fN(N), ftop(top), fzero(0);
  add_piece(Pt(fcut, fzero), Pt(fcut, ftop), kSeamSource);
  add_piece(Pt(fcut + fN, fzero), Pt(fcut + fN, ftop), kSeamSource);
  add_piece(Pt(fcut, fzero), Pt(fcut + fN, fzero), kBottomSource);
  add_piece(Pt(fcut, ftop), Pt(fcut + fN, ftop), kTopSource);
  std::vector<Pt> line_ends;  // exact strip positions of open line ends
  for (std::size_t li = 0; li < polylines.size(); ++li) {
    const auto& pl = polylines[li];
    const int source =
        pl.void_edge ? int(kFirstLineSource + n_line_sources + li) : kFirstLineSource + pl.line;
    const std::size_t pieces = pl.closed ? pl.points.size() : pl.points.size() - 1;
    for (std::size_t k = 0; k < pieces; ++k) {
      const Vec2 a2 = pl.points[k];
      const Vec2 b2 =
          k + 1 < pl.points.size() ? pl.points[k + 1] : pl.points[0] + Vec2(pl.closing_shift, 0.0);
      // Shift the piece so that it starts inside the strip, then cut it wherever it leaves the strip.
      const double shift = std::floor((a2.x() - cut) / N) * N;
      Pt a(FT(a2.x()) - FT(shift), FT(a2.y())), b(FT(b2.x()) - FT(shift), FT(b2.y()));
      if (!pl.closed && k == 0) line_ends.push_back(a);
      for (int guard = 0; guard < 8; ++guard) {
        const FT lo = fcut, hi = fcut + fN;
        if (b.x() >= lo && b.x() <= hi) {
          if (a != b) add_piece(a, b, source);
          if (!pl.closed && k + 1 == pieces) {
            line_ends.push_back(b.x() == hi ? Pt(lo, b.y()) : b);
          }
          break;
        }
        const FT x = b.x() > hi ? hi : lo;
        const FT y = a.y() + (x - a.x()) * (b.y() - a.y()) / (b.x() - a.x());
        const Pt c(x, y);
        if (a != c) add_piece(a, c, source);
        const FT wrap = b.x() > hi ? -fN : fN;
        a = Pt(c.x() + wrap, y);
        b = Pt(b.x() + wrap, b.y());
      }
    }
  }
  // Iterated snap rounding (CGAL's Snap_rounding_2) moves every vertex and every crossing to a multiple of
  // kPixel and keeps each vertex at least half a pixel from every edge it is not on. Input that is
  // degenerate to within rounding (an end snapped onto a line, strokes that nearly overlap) becomes exactly
  // degenerate, so the arrangement keeps no sliver thinner than half a pixel. The rounding moves lines by
  // at most 0.71 pixel. Snap_rounding_2 rounds to pixel centres; shifting by half a pixel before and after
  // makes those the multiples of kPixel, so the strip's borders, cut and period stay where they are.
  std::vector<Traits::Curve_2> curves;
  {
    using SrTraits = CGAL::Snap_rounding_traits_2<K>;
    const FT pixel(kPixel), half(kPixel / 2);
    const K::Vector_2 shift(half, half);
    std::vector<K::Segment_2> shifted;
    shifted.reserve(strip_pieces.size());
    for (const auto& p : strip_pieces) shifted.emplace_back(p.source() + shift, p.target() + shift);
    std::list<std::list<Pt>> snapped;
    CGAL::snap_rounding_2<SrTraits>(shifted.begin(), shifted.end(), snapped, pixel, true, false);
    std::size_t i = 0;
    for (const auto& chain : snapped) {
      const int source = piece_source[i++];
      for (auto a = chain.begin(), b = std::next(a); a != chain.end() && b != chain.end(); ++a, ++b) {
        if (*a != *b) curves.emplace_back(SegTraits::Curve_2(*a - shift, *b - shift), source);
      }
    }
    auto snap = [&](const Pt& p) {
      return Pt(FT(std::round(CGAL::to_double(p.x()) / kPixel) * kPixel),
                FT(std::round(CGAL::to_double(p.y()) / kPixel) * kPixel));
    };
    for (Pt& p : line_ends) p = snap(p);
  }
  Arr arr;
  CGAL::insert(arr, curves.begin(), curves.end());

  // 3. Faces, glued across the cut.
  int n_faces = 0;
  for (auto f = arr.faces_begin(); f != arr.faces_end(); ++f) f->set_data(f->is_unbounded() ? -1 : n_faces++);
  UnionFind uf(n_faces);
  struct CutPiece {
    FT lo, hi;
    int face;
  };
  std::vector<CutPiece> left, right;
  auto is_seam_only = [](const Arr::Halfedge_const_handle& h) {
    const auto& d = h->curve().data();
    return std::all_of(d.begin(), d.end(), [](int s) { return s == kSeamSource; });
  };
  for (auto e = arr.edges_begin(); e != arr.edges_end(); ++e) {
    if (!is_seam_only(e)) continue;
    const int face = e->face()->data() >= 0 ? e->face()->data() : e->twin()->face()->data();
    const FT y0 = e->source()->point().y(), y1 = e->target()->point().y();
    CutPiece piece{CGAL::min(y0, y1), CGAL::max(y0, y1), face};
    (e->source()->point().x() == fcut ? left : right).push_back(piece);
  }
  auto by_lo = [](const CutPiece& a, const CutPiece& b) { return a.lo < b.lo; };
  std::sort(left.begin(), left.end(), by_lo);
  std::sort(right.begin(), right.end(), by_lo);
  for (std::size_t i = 0, j = 0; i < left.size() && j < right.size();) {
    if (CGAL::max(left[i].lo, right[j].lo) < CGAL::min(left[i].hi, right[j].hi))
      uf.unite(left[i].face, right[j].face);
    if (left[i].hi < right[j].hi) {
      ++i;
    } else {
      ++j;
    }
  }

  // 4. The glued graph: vertices on the two cut lines are one vertex per height.
  std::vector<CylVertex> verts;
  std::map<FT, int> cut_vertex;
  for (auto v = arr.vertices_begin(); v != arr.vertices_end(); ++v) {
    const Pt& p = v->point();
    int id = -1;
    if (p.x() == fcut || p.x() == fcut + fN) {
      auto [it, fresh] = cut_vertex.try_emplace(p.y(), int(verts.size()));
      if (fresh) verts.push_back({Vec2(cut, to_double(p.y())), {}, false, false});
      id = it->second;
    } else {
      id = int(verts.size());
      verts.push_back({Vec2(to_double(p.x()), to_double(p.y())), {}, false, false});
    }
    v->set_data(id);
  }
  {
    auto less_xy = [](const Pt& a, const Pt& b) { return CGAL::compare_xy(a, b) == CGAL::SMALLER; };
    std::sort(line_ends.begin(), line_ends.end(), less_xy);
    for (auto v = arr.vertices_begin(); v != arr.vertices_end(); ++v) {
      if (std::binary_search(line_ends.begin(), line_ends.end(), v->point(), less_xy)) {
        verts[std::size_t(v->data())].line_end = true;
      }
    }
  }
  std::vector<CylHalfEdge> hes;
  for (auto e = arr.edges_begin(); e != arr.edges_end(); ++e) {
    if (is_seam_only(e)) continue;
    std::vector<int> sources;
    for (int s : e->curve().data()) {
      if (s != kSeamSource) sources.push_back(s);
    }
    std::sort(sources.begin(), sources.end());
    const int id = int(hes.size());
    for (auto h : {Arr::Halfedge_handle(e), e->twin()}) {
      CylHalfEdge c;
      c.from = h->source()->data();
      c.to = h->target()->data();
      c.twin = h == Arr::Halfedge_handle(e) ? id + 1 : id;
      c.region = h->face()->data() >= 0 ? uf.find(h->face()->data()) : -1;
      c.dir = h->target()->point() - h->source()->point();
      c.a = Vec2(to_double(h->source()->point().x()), to_double(h->source()->point().y()));
      c.b = Vec2(to_double(h->target()->point().x()), to_double(h->target()->point().y()));
      c.sources = sources;
      h->set_data(int(hes.size()));
      hes.push_back(std::move(c));
    }
  }
  for (int h = 0; h < int(hes.size()); ++h) verts[std::size_t(hes[std::size_t(h)].from)].out.push_back(h);
  for (auto& v : verts) {
    std::sort(v.out.begin(), v.out.end(), [&](int a, int b) {
      return K::Direction_2(hes[std::size_t(a)].dir) < K::Direction_2(hes[std::size_t(b)].dir);
    });
  }
  for (auto& h : hes) {
    // The next half-edge around the face on the left: clockwise after the twin at the target.
    const auto& out = verts[std::size_t(h.to)].out;
    const auto pos = std::find(out.begin(), out.end(), h.twin) - out.begin();
    h.next = out[std::size_t((pos + long(out.size()) - 1) % long(out.size()))];
  }

  // 5. Segments: maximal chains through vertices where nothing changes.
  for (auto& v : verts) {
    v.endpoint = v.line_end || v.out.size() != 2 ||
                 hes[std::size_t(v.out[0])].sources != hes[std::size_t(v.out[1])].sources;
  }
  std::vector<int> endpoint_of_vertex(verts.size(), -1);
  auto endpoint_id = [&](int v) {
    if (endpoint_of_vertex[std::size_t(v)] < 0) {
      endpoint_of_vertex[std::size_t(v)] = int(map.endpoints.size());
      Vec2 uv = verts[std::size_t(v)].uv;
      uv.x() = std::fmod(uv.x(), N);
      map.endpoints.push_back({uv, {}});
    }
    return endpoint_of_vertex[std::size_t(v)];
  };
  auto walk = [&](int h0) {
    Segment seg;
    const int sid = int(map.segments.size());
    const auto& first = hes[std::size_t(h0)];
    for (int s : first.sources) {
      if (s >= kFirstLineSource && s < int(kFirstLineSource + n_line_sources)) {
        seg.lines.push_back(s - kFirstLineSource);
      }
    }
    const bool any_void = std::any_of(first.sources.begin(), first.sources.end(),
                                      [&](int s) { return s >= int(kFirstLineSource + n_line_sources); });
    seg.kind = !seg.lines.empty() ? SegmentKind::line
               : any_void         ? SegmentKind::void_edge
                                  : SegmentKind::border;
    seg.left_region = first.region;
    seg.right_region = hes[std::size_t(first.twin)].region;
    seg.start = endpoint_id(first.from);
    Vec2 at = first.a;
    at.x() = std::fmod(at.x(), N);
    seg.points.push_back(at);
    int h = h0;
    for (;;) {
      auto& he = hes[std::size_t(h)];
      he.segment = sid;
      he.forward = true;
      hes[std::size_t(he.twin)].segment = sid;
      hes[std::size_t(he.twin)].forward = false;
      at += he.b - he.a;
      seg.points.push_back(at);
      const auto& v = verts[std::size_t(he.to)];
      if (v.endpoint) break;
      h = v.out[0] == he.twin ? v.out[1] : v.out[0];
    }
    seg.end = endpoint_id(hes[std::size_t(h)].to);
    map.endpoints[std::size_t(seg.start)].segments.push_back(sid);
    map.endpoints[std::size_t(seg.end)].segments.push_back(sid);
    map.segments.push_back(std::move(seg));
  };
  for (int v = 0; v < int(verts.size()); ++v) {
    if (!verts[std::size_t(v)].endpoint) continue;
    for (int h : verts[std::size_t(v)].out) {
      if (hes[std::size_t(h)].segment < 0) walk(h);
    }
  }
  for (int h = 0; h < int(hes.size()); ++h) {  // closed chains without any endpoint
    if (hes[std::size_t(h)].segment >= 0) continue;
    // Start at the chain's lowest-left vertex, so the choice does not depend on the arrangement's order.
    int lowest = hes[std::size_t(h)].from;
    int g = h;
    do {
      const Vec2& p = verts[std::size_t(hes[std::size_t(g)].from)].uv;
      const Vec2& q = verts[std::size_t(lowest)].uv;
      if (p.x() < q.x() || (p.x() == q.x() && p.y() < q.y())) lowest = hes[std::size_t(g)].from;
      const auto& v = verts[std::size_t(hes[std::size_t(g)].to)];
      g = v.out[0] == hes[std::size_t(g)].twin ? v.out[1] : v.out[0];
    } while (g != h);
    verts[std::size_t(lowest)].endpoint = true;
    walk(verts[std::size_t(lowest)].out[0]);
  }

  // 6. Regions and their boundary cycles.
  std::vector<int> region_of_root(std::size_t(std::max(n_faces, 1)), -1);
  std::vector<int> roots;
  for (int f = 0; f < n_faces; ++f) {
    const int r = uf.find(f);
    if (region_of_root[std::size_t(r)] < 0) {
      region_of_root[std::size_t(r)] = int(roots.size());
      roots.push_back(r);
    }
  }
  auto region_of = [&](int root) { return root < 0 ? -1 : region_of_root[std::size_t(root)]; };
  for (auto& h : hes) h.region = region_of(h.region);
  for (auto& s : map.segments) {
    s.left_region = region_of(s.left_region);
    s.right_region = region_of(s.right_region);
  }
  map.regions.resize(roots.size());
  for (int r = 0; r < int(roots.size()); ++r) map.regions[std::size_t(r)].id = r;
  std::vector<char> traced(hes.size(), 0);
  for (int h0 = 0; h0 < int(hes.size()); ++h0) {
    if (traced[std::size_t(h0)] || hes[std::size_t(h0)].region < 0) continue;
    std::vector<int> cycle;
    for (int h = h0; !traced[std::size_t(h)]; h = hes[std::size_t(h)].next) {
      traced[std::size_t(h)] = 1;
      cycle.push_back(h);
    }
    Region& region = map.regions[std::size_t(hes[std::size_t(h0)].region)];
    // Rotate to start at a segment start, then one use per segment; internal segments are not boundary.
    const auto start = std::find_if(cycle.begin(), cycle.end(), [&](int h) {
      const auto& he = hes[std::size_t(h)];
      const Segment& s = map.segments[std::size_t(he.segment)];
      return endpoint_of_vertex[std::size_t(he.from)] == (he.forward ? s.start : s.end) &&
             verts[std::size_t(he.from)].endpoint;
    });
    std::rotate(cycle.begin(), start, cycle.end());
    std::vector<SegmentUse> uses;
    for (int h : cycle) {
      const auto& he = hes[std::size_t(h)];
      const SegmentUse use{he.segment, he.forward};
      if (map.segments[std::size_t(he.segment)].internal()) continue;
      if (!uses.empty() && uses.back() == use) continue;
      uses.push_back(use);
    }
    for (auto& bc : detail::split_cycles(map, uses, N)) region.boundaries.push_back(std::move(bc));
  }
  for (int s = 0; s < int(map.segments.size()); ++s) {
    const Segment& seg = map.segments[std::size_t(s)];
    if (seg.internal() && seg.left_region >= 0)
      map.regions[std::size_t(seg.left_region)].internal_segments.push_back(s);
  }

  // 7. Cells: a row-by-row sweep; crossing an edge going down enters the region on its left.
  map.cell_region.assign(std::size_t(set.n_angle) * std::size_t(set.n_height), -1);
  // Edges by the rows they cross (row y crosses an edge when min v <= y < max v, y just above the row).
  auto row_y = [&](int iv) { return std::min(double(iv) + 1e-7, top - 1e-7); };
  std::vector<std::vector<std::size_t>> edges_of_row(std::size_t(set.n_height));
  for (std::size_t h = 0; h < hes.size(); h += 2) {
    const double lo = std::min(hes[h].a.y(), hes[h].b.y()), hi = std::max(hes[h].a.y(), hes[h].b.y());
    for (int iv = std::max(0, int(std::floor(lo)) - 1); iv <= std::min(set.n_height - 1, int(std::ceil(hi)));
         ++iv) {
      if (lo <= row_y(iv) && row_y(iv) < hi) edges_of_row[std::size_t(iv)].push_back(h);
    }
  }
  for (int iv = 0; iv < set.n_height; ++iv) {
    // Just above the row (just below it for the top row), so that a row on a horizontal line or a border is
    // counted in the region above it and no sample point sits exactly on an edge.
    const double y = row_y(iv);
    std::vector<std::pair<double, int>> crossings;
    for (std::size_t h : edges_of_row[std::size_t(iv)]) {
      const auto& he = hes[h];
      const double v0 = he.a.y(), v1 = he.b.y();
      const double u = he.a.x() + (y - v0) * (he.b.x() - he.a.x()) / (v1 - v0);
      crossings.emplace_back(u, v1 < v0 ? he.region : hes[h + 1].region);
    }
    std::sort(crossings.begin(), crossings.end());
    int fill = -1;
    if (crossings.empty()) {
      // A row inside one region (a band): locate one point of it.
      CGAL::Arr_naive_point_location<Arr> locator(arr);
      const auto obj = locator.locate(Pt(fcut + FT(0.5), FT(y)));
      if (const auto* f = boost::get<Arr::Face_const_handle>(&obj); f != nullptr && (*f)->data() >= 0) {
        fill = region_of(uf.find((*f)->data()));
      }
    } else {
      fill = crossings.back().second;
    }
    std::size_t next = 0;
    for (int k = 0; k < set.n_angle; ++k) {
      // Cells in strip order, starting at the cut.
      const int iu = (int(std::ceil(cut)) + k) % set.n_angle;
      const double u = iu >= cut ? iu : iu + N;
      while (next < crossings.size() && crossings[next].first <= u) fill = crossings[next++].second;
      map.cell_region[std::size_t(iv) * std::size_t(set.n_angle) + std::size_t(iu)] = fill;
    }
  }
  for (int c : map.cell_region) {
    if (c >= 0) ++map.regions[std::size_t(c)].cells;
  }

  // 8. Void regions, labels, settings, measures, diagnostics.
  auto locate = [&](Vec2 uv) -> std::optional<int> {
    const double u = uv.x() - std::floor((uv.x() - cut) / N) * N;
    CGAL::Arr_naive_point_location<Arr> locator(arr);
    const auto obj = locator.locate(Pt(FT(u), FT(uv.y())));
    if (const auto* f = boost::get<Arr::Face_const_handle>(&obj); f != nullptr && (*f)->data() >= 0) {
      return region_of(uf.find((*f)->data()));
    }
    return std::nullopt;
  };
  detail::finish_regions(map, set, grid, surface, opt, locate);
  return map;
}

}  // namespace scanmesh::meshing

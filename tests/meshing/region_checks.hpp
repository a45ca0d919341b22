#pragma once
// Invariants every decomposition keeps, shared by the fixture and property tests.
#include <fmt/format.h>

#include <algorithm>
#include <string>

#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing::testing {

/// Empty when the map is consistent, else what is wrong.
inline std::string check_consistent(const RegionMap& m) {
  std::size_t cells = 0;
  for (const auto& r : m.regions) cells += r.cells;
  if (cells != std::size_t(m.n_angle) * std::size_t(m.n_height))
    return fmt::format("regions hold {} cells", cells);
  if (std::any_of(m.cell_region.begin(), m.cell_region.end(),
                  [&](int r) { return r < 0 || r >= int(m.regions.size()); })) {
    return "a cell has no region";
  }
  for (int s = 0; s < int(m.segments.size()); ++s) {
    const Segment& seg = m.segments[std::size_t(s)];
    if (seg.start < 0 || seg.end < 0 || seg.start >= int(m.endpoints.size()) ||
        seg.end >= int(m.endpoints.size())) {
      return fmt::format("segment {} has no endpoints", s);
    }
    for (int e : {seg.start, seg.end}) {
      const auto& list = m.endpoints[std::size_t(e)].segments;
      if (std::find(list.begin(), list.end(), s) == list.end())
        return fmt::format("endpoint {} misses segment {}", e, s);
    }
    if (seg.points.size() < 2) return fmt::format("segment {} has {} points", s, seg.points.size());
    if (seg.kind == SegmentKind::border && seg.left_region != -1 && seg.right_region != -1) {
      return fmt::format("border segment {} has regions on both sides", s);
    }
    if (seg.left_region == -1 && seg.right_region == -1) return fmt::format("segment {} bounds no region", s);
  }
  for (const auto& r : m.regions) {
    if (r.boundaries.empty()) return fmt::format("region {} has no boundary", r.id);
    for (const auto& c : r.boundaries) {
      for (std::size_t i = 0; i < c.uses.size(); ++i) {
        const auto& u = c.uses[i];
        const auto& w = c.uses[(i + 1) % c.uses.size()];
        const Segment& s = m.segments[std::size_t(u.segment)];
        const Segment& t = m.segments[std::size_t(w.segment)];
        if ((u.forward ? s.end : s.start) != (w.forward ? t.start : t.end)) {
          return fmt::format("region {}: segments {} and {} do not meet", r.id, u.segment, w.segment);
        }
        if ((u.forward ? s.left_region : s.right_region) != r.id) {
          return fmt::format("region {}: segment {} does not have it on the walked side", r.id, u.segment);
        }
        if (s.internal()) return fmt::format("region {}: internal segment {} in a boundary", r.id, u.segment);
      }
    }
    for (int s : r.internal_segments) {
      if (!m.segments[std::size_t(s)].internal())
        return fmt::format("region {}: segment {} is not internal", r.id, s);
    }
  }
  // Every non-internal side of every segment is used exactly once by the region on that side.
  std::vector<int> uses(m.segments.size() * 2, 0);
  for (const auto& r : m.regions) {
    for (const auto& c : r.boundaries) {
      for (const auto& u : c.uses) ++uses[std::size_t(u.segment) * 2 + (u.forward ? 0 : 1)];
    }
  }
  for (int s = 0; s < int(m.segments.size()); ++s) {
    const Segment& seg = m.segments[std::size_t(s)];
    if (seg.internal()) continue;
    const int want_fwd = seg.left_region >= 0 ? 1 : 0, want_back = seg.right_region >= 0 ? 1 : 0;
    if (uses[std::size_t(s) * 2] != want_fwd || uses[std::size_t(s) * 2 + 1] != want_back) {
      return fmt::format("segment {} is used {} / {} times by its regions", s, uses[std::size_t(s) * 2],
                         uses[std::size_t(s) * 2 + 1]);
    }
  }
  return "";
}

}  // namespace scanmesh::meshing::testing

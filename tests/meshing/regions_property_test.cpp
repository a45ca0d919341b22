// Property tests: random line sets, including degenerate ones (repeated points, points on other lines,
// overlapping pieces, lines on the borders and across the seam), always decompose consistently.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include "meshing/region_checks.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh {
// How rapidcheck prints a failing line.
inline void showValue(const AnimationLine& l, std::ostream& os) {
  os << (l.closed ? "loop(" : "open_line(") << "{";
  for (const auto& p : l.points) os << "{" << p.x() << ", " << p.y() << "}, ";
  os << "})";
}
}  // namespace scanmesh

namespace scanmesh::meshing {
namespace {

constexpr int kN = 32;

// Coordinates on a half-unit lattice so that coincidences and collinear overlaps are frequent.
rc::Gen<Vec2> lattice_point() {
  return rc::gen::map(rc::gen::pair(rc::gen::inRange(-kN, 3 * kN), rc::gen::inRange(0, 2 * (kN - 1) + 1)),
                      [](std::pair<int, int> p) { return Vec2(p.first / 2.0, p.second / 2.0); });
}

rc::Gen<AnimationLine> random_line() {
  return rc::gen::apply(
      [](bool closed, std::vector<Vec2> pts) {
        AnimationLine l;
        l.closed = closed && pts.size() >= 3;
        l.points = std::move(pts);
        return l;
      },
      rc::gen::arbitrary<bool>(), rc::gen::mapcat(rc::gen::inRange<std::size_t>(2, 7), [](std::size_t n) {
        return rc::gen::container<std::vector<Vec2>>(n, lattice_point());
      }));
}

rc::Gen<std::vector<AnimationLine>> lines_gen(std::size_t max, std::size_t min = 0) {
  return rc::gen::mapcat(rc::gen::inRange<std::size_t>(min, max + 1), [](std::size_t n) {
    return rc::gen::container<std::vector<AnimationLine>>(n, random_line());
  });
}

LineSet line_set(std::vector<AnimationLine> lines) {
  LineSet s;
  s.n_angle = kN;
  s.n_height = kN;
  for (std::size_t i = 0; i < lines.size(); ++i) lines[i].id = fmt::format("l{}", i);
  s.lines = std::move(lines);
  return s;
}

RC_GTEST_PROP(RegionProperties, RandomLineSetsDecomposeConsistently, ()) {
  const auto lines = *lines_gen(7);
  const RegionMap m = decompose_regions(line_set(lines));
  RC_ASSERT(testing::check_consistent(m) == "");
  RC_ASSERT(!m.regions.empty());
}

RC_GTEST_PROP(RegionProperties, DecompositionIsDeterministic, ()) {
  const auto lines = *lines_gen(5);
  const RegionMap a = decompose_regions(line_set(lines));
  const RegionMap b = decompose_regions(line_set(lines));
  RC_ASSERT(a.cell_region == b.cell_region);
  RC_ASSERT(a.segments.size() == b.segments.size());
  RC_ASSERT(a.diagnostics.size() == b.diagnostics.size());
}

// Shifting every line by a whole turn changes nothing: the seam is not a boundary. (Snapping is off here:
// it works in floating point, whose rounding differs between u and u + n_angle.)
RC_GTEST_PROP(RegionProperties, AWholeTurnChangesNothing, ()) {
  auto lines = *lines_gen(5, 1);
  DecomposeOptions exact;
  exact.snap_tolerance = 0.0;
  const RegionMap a = decompose_regions(line_set(lines), nullptr, nullptr, exact);
  for (auto& l : lines) {
    // The whole line moves by one turn, in the direction that keeps it inside the written range.
    double lo = 1e9, hi = -1e9;
    for (const auto& p : l.points) {
      lo = std::min(lo, p.x());
      hi = std::max(hi, p.x());
    }
    const double shift = hi <= kN ? kN : lo >= 0 ? -kN : 0.0;
    for (auto& p : l.points) p.x() += shift;
  }
  const RegionMap b = decompose_regions(line_set(lines), nullptr, nullptr, exact);
  RC_ASSERT(a.regions.size() == b.regions.size());
  RC_ASSERT(a.segments.size() == b.segments.size());
  std::vector<std::size_t> ca, cb;
  for (const auto& r : a.regions) ca.push_back(r.cells);
  for (const auto& r : b.regions) cb.push_back(r.cells);
  std::sort(ca.begin(), ca.end());
  std::sort(cb.begin(), cb.end());
  RC_ASSERT(ca == cb);
}

}  // namespace
}  // namespace scanmesh::meshing

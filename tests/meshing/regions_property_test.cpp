// Property tests: random line sets (line_gen.hpp) always decompose consistently.
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include "meshing/line_gen.hpp"
#include "meshing/region_checks.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::meshing {
namespace {

using testing::kN;
using testing::line_set;
using testing::lines_gen;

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

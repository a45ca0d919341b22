#pragma once
// Random line sets for the property tests, including degenerate ones (repeated points, points on other
// lines, overlapping pieces, lines on the borders and across the seam), on a small kN x kN grid.
#include <fmt/format.h>
#include <rapidcheck.h>

#include <ostream>
#include <vector>

#include "scanmesh/meshing/regions.hpp"

namespace scanmesh {
// How rapidcheck prints a failing line.
inline void showValue(const AnimationLine& l, std::ostream& os) {
  os << (l.closed ? "loop(" : "open_line(") << "{";
  for (const auto& p : l.points) os << "{" << p.x() << ", " << p.y() << "}, ";
  os << "})";
}
}  // namespace scanmesh

namespace scanmesh::meshing::testing {

inline constexpr int kN = 32;

// Coordinates on a half-unit lattice so that coincidences and collinear overlaps are frequent.
inline rc::Gen<Vec2> lattice_point() {
  return rc::gen::map(rc::gen::pair(rc::gen::inRange(-kN, 3 * kN), rc::gen::inRange(0, 2 * (kN - 1) + 1)),
                      [](std::pair<int, int> p) { return Vec2(p.first / 2.0, p.second / 2.0); });
}

inline rc::Gen<AnimationLine> random_line() {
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

inline rc::Gen<std::vector<AnimationLine>> lines_gen(std::size_t max, std::size_t min = 0) {
  return rc::gen::mapcat(rc::gen::inRange<std::size_t>(min, max + 1), [](std::size_t n) {
    return rc::gen::container<std::vector<AnimationLine>>(n, random_line());
  });
}

inline LineSet line_set(std::vector<AnimationLine> lines) {
  LineSet s;
  s.n_angle = kN;
  s.n_height = kN;
  for (std::size_t i = 0; i < lines.size(); ++i) lines[i].id = fmt::format("l{}", i);
  s.lines = std::move(lines);
  return s;
}

}  // namespace scanmesh::meshing::testing

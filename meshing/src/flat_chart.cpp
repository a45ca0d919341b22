// The conformal chart (docs/meshing.md, "The conformal chart"): a least-squares conformal flattening of the
// scan's surface over a region's box of whole (u, v).
//
// The flattening is written here rather than taken from CGAL's Surface_mesh_parameterization: that package
// wants a halfedge mesh of a topological disk with its border parametrized first, while the box is a regular
// grid with voids and several holes in it, whose energy is a handful of rows per cell. Eigen does the
// solving.
#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>

#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "region_cdt.hpp"
#include "size_field.hpp"

namespace scanmesh::meshing {

namespace {

// A box with more whole (u, v) than this is flattened on every second (third, ...) of them, the chart
// bilinear over the larger cells, and one that needs a step of more than kLargestStep not at all. The
// solve at every whole (u, v) takes 10-20 ms for a head's ear (a 45 x 136 box, 4,900 samples flattened);
// a cheek (122 x 170) is flattened on every second. On every second even for the ears, a 20 mm wall one
// column wide (the tests' block) is spread over two columns in the chart, and its mesh no better than
// the arc chart's.
constexpr std::size_t kMostFlatSamples = 8'000;
constexpr int kLargestStep = 6;
// The conformal energy leaves the map's position, rotation and scale free: two samples far apart are held
// at their places in the plain chart with a weight like a cell's, which fixes those. Every sample is also
// pulled there with a weight far below a cell's, which only places the void samples inside the cells
// flattened (in no triangle). Pulling every sample with a weight that also fixed the scale made the map
// shrink wherever the surface is not conformally flat: a scaled-down map has less energy, and round the
// nose's nostrils its cells came out 10^-4 of their size and some inverted.
constexpr double kPinWeight = 1.0, kAnchorWeight = 1e-10;
// The mean squared log anisotropy of the plain chart below which it counts as conformal: (log 1.01)^2.
constexpr double kConformalAlready = 1e-4;

}  // namespace

std::shared_ptr<const FlatGrid> flat_grid_for(const RegionMap& map, const Region& reg,
                                              const SampleCache& cache, const Chart& chart,
                                              const std::vector<LocalNode>& nodes) {
  if (nodes.empty() || chart.annulus) return nullptr;
  const std::vector<std::pair<int, int>> cells = region_cell_spread(map, reg);
  const double unit = median_u_step(cells, cache);
  if (!(unit > 0)) return nullptr;
  // Where the plain chart is already conformal to within 1 % (a cylinder's development), flattening
  // would only perturb it by rounding.
  if (plain_chart_shape(cells, cache, chart.stretch) < kConformalAlready) return nullptr;
  const GridBox box = chart_box(map, chart, nodes);
  // The step between the samples flattened: every whole (u, v) where the box has few enough, else every
  // second or third, the chart bilinear over the larger cells.
  int step = 1;
  while ((box.w / step + 2) * (box.h / step + 2) > int(kMostFlatSamples)) {
    if (++step > kLargestStep) return nullptr;
  }
  const int w = (box.w + step - 1) / step;
  int h = (box.h + step - 1) / step;
  int j0 = box.j0;
  if (j0 + step * h > map.n_height - 1) j0 = std::max(0, map.n_height - 1 - step * h);
  if (j0 + step * h > map.n_height - 1) h = (map.n_height - 1 - j0) / step;
  if (w < 1 || h < 1) return nullptr;
  const int i0 = box.i0;
  const std::size_t row = std::size_t(w) + 1;
  const std::size_t samples = row * (std::size_t(h) + 1);
  const auto index = [&](int i, int j) { return std::size_t(j) * row + std::size_t(i); };

  // The cells flattened: those holding one of the region's own cells or one within two cells of them,
  // where its boundary nodes lie. The rest of the box (other regions, a mouth's cavity beyond the lips) is
  // left out: a conformal map shrinks a deep cavity without bound, and the region's cells beside it with
  // it.
  const int fine_w = w * step, fine_h = h * step;
  std::vector<std::uint8_t> domain(std::size_t(w) * std::size_t(h), 0);
  {
    std::vector<std::uint8_t> own(std::size_t(fine_w) * std::size_t(fine_h), 0);
    const bool have_map = map.cell_region.size() == std::size_t(map.n_angle) * std::size_t(map.n_height);
    for (int j = 0; j < fine_h; ++j) {
      for (int i = 0; i < fine_w; ++i) {
        int column = (i0 + i) % map.n_angle;
        if (column < 0) column += map.n_angle;
        const std::size_t c = std::size_t(j0 + j) * std::size_t(map.n_angle) + std::size_t(column);
        own[std::size_t(j) * std::size_t(fine_w) + std::size_t(i)] =
            !have_map || map.cell_region[c] == reg.id ? 1 : 0;
      }
    }
    constexpr int kReach = 2;
    for (int j = 0; j < fine_h; ++j) {
      for (int i = 0; i < fine_w; ++i) {
        if (own[std::size_t(j) * std::size_t(fine_w) + std::size_t(i)] == 0) continue;
        for (int b = std::max(0, j - kReach) / step; b <= std::min(fine_h - 1, j + kReach) / step; ++b) {
          for (int a = std::max(0, i - kReach) / step; a <= std::min(fine_w - 1, i + kReach) / step; ++a)
            domain[std::size_t(b) * std::size_t(w) + std::size_t(a)] = 1;
        }
      }
    }
  }
  const auto in_domain = [&](int i, int j) {
    return domain[std::size_t(j) * std::size_t(w) + std::size_t(i)] != 0;
  };

  std::vector<const Vec3*> at(samples, nullptr);
  for (int j = 0; j <= h; ++j) {
    for (int i = 0; i <= w; ++i) at[index(i, j)] = cache.position(i0 + step * i, j0 + step * j);
  }

  // The unknowns: the samples of the flattened cells, numbered in grid order. The others keep their place
  // in the plain chart.
  constexpr std::size_t kNone = ~std::size_t(0);
  std::vector<std::size_t> unknown(samples, kNone);
  std::size_t unknowns = 0;
  for (int j = 0; j <= h; ++j) {
    for (int i = 0; i <= w; ++i) {
      bool used = false;
      for (int b = std::max(0, j - 1); b <= std::min(h - 1, j) && !used; ++b) {
        for (int a = std::max(0, i - 1); a <= std::min(w - 1, i) && !used; ++a) used = in_domain(a, b);
      }
      if (used) unknown[index(i, j)] = unknowns++;
    }
  }
  if (unknowns == 0) return nullptr;
  const auto plain = [&](std::size_t k) {
    return std::array<double, 2>{double(i0 + step * int(k % row)),
                                 chart.stretch * double(j0 + step * int(k / row))};
  };

  // The least-squares conformal energy (Levy et al. 2002) of each cell's two triangles, counter-clockwise
  // in (u, v): with z_k a triangle's corners in its own plane and U_k their chart points, both complex,
  // sum_k (z_{k+2} - z_{k+1}) U_k vanishes exactly for a map that is a similarity on it; its squared
  // modulus over the area is the triangle's departure from one. The energy is a Hermitian form in the U_k,
  // so its minimum solves a complex system of one unknown per sample (half the size of the real one).
  using Complex = std::complex<double>;
  std::vector<Eigen::Triplet<Complex>> terms;
  terms.reserve(unknowns + std::size_t(w) * std::size_t(h) * 18);
  Eigen::VectorXcd rhs = Eigen::VectorXcd::Zero(Eigen::Index(unknowns));
  // The pins: the valid flattened samples with the least and the most u + v.
  std::size_t first = kNone, last = kNone;
  for (std::size_t k = 0; k < samples; ++k) {
    if (unknown[k] == kNone || at[k] == nullptr) continue;
    const auto key = [&](std::size_t q) { return q % row + q / row; };
    if (first == kNone || key(k) < key(first)) first = k;
    if (last == kNone || key(k) > key(last)) last = k;
  }
  if (first == kNone || first == last) return nullptr;
  for (std::size_t k = 0; k < samples; ++k) {
    if (unknown[k] == kNone) continue;
    const auto x = Eigen::Index(unknown[k]);
    const std::array<double, 2> p = plain(k);
    const double weight = k == first || k == last ? kPinWeight : kAnchorWeight;
    terms.emplace_back(x, x, weight);
    rhs[x] = weight * Complex(p[0], p[1]);
  }
  const auto add_triangle = [&](std::array<std::size_t, 3> v) {
    const Vec3* p0 = at[v[0]];
    const Vec3* p1 = at[v[1]];
    const Vec3* p2 = at[v[2]];
    if (p0 == nullptr || p1 == nullptr || p2 == nullptr) return;
    const Vec3 e1 = (*p1 - *p0) / unit, e2 = (*p2 - *p0) / unit;
    const Vec3 n = e1.cross(e2);
    const double l1 = e1.norm(), area2 = n.norm();
    if (!(l1 > 0) || !(area2 > 1e-12 * l1 * l1)) return;
    const Vec3 x = e1 / l1, y = n.cross(e1) / (area2 * l1);  // y: in the plane, towards p2
    const std::array<Complex, 3> z{Complex(0, 0), Complex(l1, 0), Complex(e2.dot(x), e2.dot(y))};
    std::array<Complex, 3> r{};
    for (std::size_t c = 0; c < 3; ++c) r[c] = (z[(c + 2) % 3] - z[(c + 1) % 3]) / std::sqrt(area2);
    // |sum_k r_k U_k|^2 = sum_ab conj(U_a) conj(r_a) r_b U_b.
    for (std::size_t a = 0; a < 3; ++a) {
      for (std::size_t b = 0; b < 3; ++b) {
        terms.emplace_back(Eigen::Index(unknown[v[a]]), Eigen::Index(unknown[v[b]]), std::conj(r[a]) * r[b]);
      }
    }
  };
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      if (!in_domain(i, j)) continue;
      add_triangle({index(i, j), index(i + 1, j), index(i + 1, j + 1)});
      add_triangle({index(i, j), index(i + 1, j + 1), index(i, j + 1)});
    }
  }
  const auto n_unknowns = Eigen::Index(unknowns);
  Eigen::SparseMatrix<Complex> normal(n_unknowns, n_unknowns);
  normal.setFromTriplets(terms.begin(), terms.end());
  terms = {};
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<Complex>> solver(normal);
  if (solver.info() != Eigen::Success) return nullptr;
  const Eigen::VectorXcd st = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !st.allFinite()) return nullptr;

  auto grid = std::make_shared<FlatGrid>();
  grid->i0 = i0;
  grid->j0 = j0;
  grid->w = w;
  grid->h = h;
  grid->step = step;
  grid->p.resize(samples);
  for (std::size_t k = 0; k < samples; ++k) {
    grid->p[k] = unknown[k] == kNone ? plain(k)
                                     : std::array<double, 2>{st[Eigen::Index(unknown[k])].real(),
                                                             st[Eigen::Index(unknown[k])].imag()};
  }
  // A flattening that folds a cell would let the chart's straight edges cross where the surface's do not.
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      if (!in_domain(i, j)) continue;
      if (at[index(i, j)] == nullptr || at[index(i + 1, j)] == nullptr || at[index(i, j + 1)] == nullptr ||
          at[index(i + 1, j + 1)] == nullptr)
        continue;  // a void's samples are placed by their anchors only; no node lies there
      const auto& a = grid->p[index(i, j)];
      const auto& b = grid->p[index(i + 1, j)];
      const auto& c = grid->p[index(i + 1, j + 1)];
      const auto& d = grid->p[index(i, j + 1)];
      const auto turn = [](const std::array<double, 2>& p, const std::array<double, 2>& q,
                           const std::array<double, 2>& r) {
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
      };
      if (!(turn(a, b, c) > 0) || !(turn(a, c, d) > 0)) return nullptr;
    }
  }
  return grid;
}

}  // namespace scanmesh::meshing

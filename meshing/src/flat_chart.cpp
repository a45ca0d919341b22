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
#include <cstdint>
#include <memory>
#include <vector>

#include "region_cdt.hpp"
#include "size_field.hpp"

namespace scanmesh::meshing {

namespace {

// A box with more whole (u, v) than this is not flattened: Eigen's simplicial factorization of a head's
// ear (a 45 x 136 box, 4,900 samples flattened) takes about 20 ms, of a cheek (122 x 170, 13,600) about
// 150 ms, more than the cheek's whole front and refinement.
constexpr std::size_t kMostFlatSamples = 8'000;
// The pull of every sample towards its place in the plain chart, against the conformal energy's unit
// weight per cell: weak enough that the map is the surface's conformal one, strong enough to fix its
// position, rotation and scale (the conformal energy leaves those free) and to place void samples.
constexpr double kAnchorWeight = 1e-8;

}  // namespace

std::shared_ptr<const FlatGrid> flat_grid_for(const RegionMap& map, const Region& reg,
                                              const SampleCache& cache, const Chart& chart,
                                              const std::vector<LocalNode>& nodes) {
  if (nodes.empty() || chart.annulus) return nullptr;
  const double unit = median_u_step(map, reg, cache);
  if (!(unit > 0)) return nullptr;
  const GridBox box = chart_box(map, chart, nodes);
  const std::size_t row = std::size_t(box.w) + 1;
  const std::size_t samples = row * (std::size_t(box.h) + 1);
  if (samples > kMostFlatSamples) return nullptr;
  const auto index = [&](int i, int j) { return std::size_t(j) * row + std::size_t(i); };

  // The cells flattened: the region's own, and those within two cells of them, where its boundary nodes
  // lie. The rest of the box (other regions, a mouth's cavity beyond the lips) is left out: a conformal map
  // shrinks a deep cavity without bound, and the region's cells beside it with it.
  const std::size_t cells_row = std::size_t(box.w);
  std::vector<std::uint8_t> domain(cells_row * std::size_t(box.h), 0);
  {
    std::vector<std::uint8_t> own(domain.size(), 0);
    const bool have_map = map.cell_region.size() == std::size_t(map.n_angle) * std::size_t(map.n_height);
    for (int j = 0; j < box.h; ++j) {
      for (int i = 0; i < box.w; ++i) {
        int column = (box.i0 + i) % map.n_angle;
        if (column < 0) column += map.n_angle;
        const std::size_t c = std::size_t(box.j0 + j) * std::size_t(map.n_angle) + std::size_t(column);
        own[std::size_t(j) * cells_row + std::size_t(i)] = !have_map || map.cell_region[c] == reg.id ? 1 : 0;
      }
    }
    constexpr int kReach = 2;
    for (int j = 0; j < box.h; ++j) {
      for (int i = 0; i < box.w; ++i) {
        if (own[std::size_t(j) * cells_row + std::size_t(i)] == 0) continue;
        for (int b = std::max(0, j - kReach); b <= std::min(box.h - 1, j + kReach); ++b) {
          for (int a = std::max(0, i - kReach); a <= std::min(box.w - 1, i + kReach); ++a)
            domain[std::size_t(b) * cells_row + std::size_t(a)] = 1;
        }
      }
    }
  }
  const auto in_domain = [&](int i, int j) {
    return domain[std::size_t(j) * cells_row + std::size_t(i)] != 0;
  };

  std::vector<const Vec3*> at(samples, nullptr);
  for (int j = 0; j <= box.h; ++j) {
    for (int i = 0; i <= box.w; ++i) at[index(i, j)] = cache.position(box.i0 + i, box.j0 + j);
  }

  // The unknowns: the samples of the flattened cells, numbered in grid order. The others keep their place
  // in the plain chart.
  constexpr std::size_t kNone = ~std::size_t(0);
  std::vector<std::size_t> unknown(samples, kNone);
  std::size_t unknowns = 0;
  for (int j = 0; j <= box.h; ++j) {
    for (int i = 0; i <= box.w; ++i) {
      bool used = false;
      for (int b = std::max(0, j - 1); b <= std::min(box.h - 1, j) && !used; ++b) {
        for (int a = std::max(0, i - 1); a <= std::min(box.w - 1, i) && !used; ++a) used = in_domain(a, b);
      }
      if (used) unknown[index(i, j)] = unknowns++;
    }
  }
  if (unknowns == 0) return nullptr;
  const auto plain = [&](std::size_t k) {
    return std::array<double, 2>{double(box.i0) + double(k % row),
                                 chart.stretch * double(box.j0 + int(k / row))};
  };

  // The least-squares conformal energy (Levy et al. 2002) of each cell's two triangles, counter-clockwise
  // in (u, v): with z_k a triangle's corners in its own plane (complex) and U_k = s_k + i t_k their chart
  // points, sum_k (z_{k+2} - z_{k+1}) U_k vanishes exactly for a map that is a similarity on it; its
  // squared modulus over the area is the triangle's departure from one. Unknowns interleaved (s_k, t_k).
  std::vector<Eigen::Triplet<double>> terms;
  terms.reserve(unknowns * 2 + unknowns * 72);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(Eigen::Index(2 * unknowns));
  for (std::size_t k = 0; k < samples; ++k) {
    if (unknown[k] == kNone) continue;
    const auto x = Eigen::Index(2 * unknown[k]);
    const std::array<double, 2> p = plain(k);
    terms.emplace_back(x, x, kAnchorWeight);
    terms.emplace_back(x + 1, x + 1, kAnchorWeight);
    rhs[x] = kAnchorWeight * p[0];
    rhs[x + 1] = kAnchorWeight * p[1];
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
    const std::array<std::array<double, 2>, 3> z{{{0.0, 0.0}, {l1, 0.0}, {e2.dot(x), e2.dot(y)}}};
    // Rows: real part sum(w_re s - w_im t), imaginary part sum(w_im s + w_re t), w_k = z_{k+2} - z_{k+1}.
    std::array<std::array<double, 6>, 2> rows{};
    for (std::size_t c = 0; c < 3; ++c) {
      const auto& a = z[(c + 2) % 3];
      const auto& b = z[(c + 1) % 3];
      const double re = (a[0] - b[0]) / std::sqrt(area2), im = (a[1] - b[1]) / std::sqrt(area2);
      rows[0][2 * c] = re;
      rows[0][2 * c + 1] = -im;
      rows[1][2 * c] = im;
      rows[1][2 * c + 1] = re;
    }
    for (std::size_t a = 0; a < 6; ++a) {
      for (std::size_t b = 0; b < 6; ++b) {
        terms.emplace_back(Eigen::Index(2 * unknown[v[a / 2]] + a % 2),
                           Eigen::Index(2 * unknown[v[b / 2]] + b % 2),
                           rows[0][a] * rows[0][b] + rows[1][a] * rows[1][b]);
      }
    }
  };
  for (int j = 0; j < box.h; ++j) {
    for (int i = 0; i < box.w; ++i) {
      if (!in_domain(i, j)) continue;
      add_triangle({index(i, j), index(i + 1, j), index(i + 1, j + 1)});
      add_triangle({index(i, j), index(i + 1, j + 1), index(i, j + 1)});
    }
  }
  Eigen::SparseMatrix<double> normal(Eigen::Index(2 * unknowns), Eigen::Index(2 * unknowns));
  normal.setFromTriplets(terms.begin(), terms.end());
  terms = {};
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
  if (solver.info() != Eigen::Success) return nullptr;
  const Eigen::VectorXd st = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !st.allFinite()) return nullptr;

  auto grid = std::make_shared<FlatGrid>();
  grid->i0 = box.i0;
  grid->j0 = box.j0;
  grid->w = box.w;
  grid->h = box.h;
  grid->p.resize(samples);
  for (std::size_t k = 0; k < samples; ++k) {
    grid->p[k] = unknown[k] == kNone ? plain(k)
                                     : std::array<double, 2>{st[Eigen::Index(2 * unknown[k])],
                                                             st[Eigen::Index(2 * unknown[k] + 1)]};
  }
  // A flattening that folds a cell would let the chart's straight edges cross where the surface's do not.
  for (int j = 0; j < box.h; ++j) {
    for (int i = 0; i < box.w; ++i) {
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

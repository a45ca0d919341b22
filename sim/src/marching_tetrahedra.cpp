// Marching tetrahedra, written here rather than taken from a library: CGAL's implicit surface mesher (in
// Debian's CGAL 5.5) is slow to compile and far too slow to run for a figure that is rebuilt for every
// simulated scan, and marching cubes needs case tables and has ambiguous faces. Splitting every cube into the
// same six tetrahedra (the Freudenthal/Kuhn split along the 000-111 diagonal) makes neighbouring cubes agree
// on every face diagonal, so the piecewise-linear zero set is closed without any table, and it is
// deterministic.
#include "marching_tetrahedra.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <unordered_map>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim::detail {
namespace {

// Cube corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Each tetrahedron walks from corner 0 to
// corner 7 adding one axis at a time, so each of its edges goes "up" by a non-empty subset of the axes.
constexpr std::array<std::array<int, 4>, 6> kTets = {{
    {0, 1, 3, 7},
    {0, 1, 5, 7},
    {0, 2, 3, 7},
    {0, 2, 6, 7},
    {0, 4, 5, 7},
    {0, 4, 6, 7},
}};

template <typename Body>
void parallel_for(int n, int threads, const Body& body) {
  threads = std::clamp(threads, 1, std::max(1, n));
  if (threads == 1) {
    body(0, n);
    return;
  }
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    const int begin = int(std::int64_t(n) * t / threads);
    const int end = int(std::int64_t(n) * (t + 1) / threads);
    pool.emplace_back([&body, begin, end] { body(begin, end); });
  }
  for (auto& th : pool) th.join();
}

}  // namespace

ImplicitMesh marching_tetrahedra(const std::function<double(const Vec3&)>& f, const Vec3& lo, const Vec3& hi,
                                 double cell, int threads) {
  if (!(cell > 0) || !((hi - lo).array() > cell).all()) {
    throw ArgumentError("marching_tetrahedra: the box must be larger than one positive cell");
  }
  const int nx = int(std::ceil((hi.x() - lo.x()) / cell)) + 1;
  const int ny = int(std::ceil((hi.y() - lo.y()) / cell)) + 1;
  const int nz = int(std::ceil((hi.z() - lo.z()) / cell)) + 1;
  const auto node = [&](int i, int j, int k) { return (std::size_t(k) * ny + j) * nx + i; };
  const auto position = [&](int i, int j, int k) { return Vec3(lo + cell * Vec3(i, j, k)); };

  // Blocks of kBlock^3 cells far from the surface are skipped: those whose centre is farther than twice the
  // half diagonal (the distance estimates are not exact, so with a safety factor) and whose corners all have
  // the sign of the centre.
  constexpr int kBlock = 4;
  const int bx = (nx - 2) / kBlock + 1, by = (ny - 2) / kBlock + 1, bz = (nz - 2) / kBlock + 1;
  const double reach = 2.0 * 0.5 * std::sqrt(3.0) * kBlock * cell + cell;
  const auto lattice = [&](int ib, int jb, int kb) {
    return (std::size_t(kb) * (by + 1) + jb) * (bx + 1) + ib;
  };
  std::vector<float> corner_value(std::size_t(bx + 1) * (by + 1) * (bz + 1));
  parallel_for(bz + 1, threads, [&](int begin, int end) {
    for (int kb = begin; kb < end; ++kb)
      for (int jb = 0; jb <= by; ++jb)
        for (int ib = 0; ib <= bx; ++ib)
          corner_value[lattice(ib, jb, kb)] = float(f(lo + cell * kBlock * Vec3(ib, jb, kb)));
  });
  std::vector<std::uint8_t> active(std::size_t(bx) * by * bz, 0);
  parallel_for(bz, threads, [&](int begin, int end) {
    for (int kb = begin; kb < end; ++kb)
      for (int jb = 0; jb < by; ++jb)
        for (int ib = 0; ib < bx; ++ib) {
          const double d = f(lo + cell * kBlock * Vec3(ib + 0.5, jb + 0.5, kb + 0.5));
          bool near = std::abs(d) <= reach;
          for (int c = 0; c < 8 && !near; ++c) {
            near = (corner_value[lattice(ib + (c & 1), jb + ((c >> 1) & 1), kb + ((c >> 2) & 1))] < 0) !=
                   (d < 0);
          }
          active[(std::size_t(kb) * by + jb) * bx + ib] = near;
        }
  });

  // Values at every node of an active block (the only nodes any processed cube reads).
  std::vector<std::uint8_t> needed(std::size_t(nx) * ny * nz, 0);
  for (int kb = 0; kb < bz; ++kb)
    for (int jb = 0; jb < by; ++jb)
      for (int ib = 0; ib < bx; ++ib) {
        if (!active[(std::size_t(kb) * by + jb) * bx + ib]) continue;
        for (int k = kb * kBlock; k <= std::min(nz - 1, (kb + 1) * kBlock); ++k)
          for (int j = jb * kBlock; j <= std::min(ny - 1, (jb + 1) * kBlock); ++j)
            for (int i = ib * kBlock; i <= std::min(nx - 1, (ib + 1) * kBlock); ++i)
              needed[node(i, j, k)] = 1;
      }
  std::vector<float> value(needed.size(), std::numeric_limits<float>::quiet_NaN());
  parallel_for(nz, threads, [&](int begin, int end) {
    for (int k = begin; k < end; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          if (needed[node(i, j, k)]) value[node(i, j, k)] = float(f(position(i, j, k)));
  });

  // Triangles per tetrahedron. A surface vertex is identified by its grid edge: lower node * 7 + direction
  // (direction = the set of axes the edge climbs, 1..7), so neighbours share it.
  struct EdgeVertex {
    std::uint32_t n0, n1;  // lower and upper node
  };
  std::unordered_map<std::uint64_t, std::uint32_t> vertex_of_edge;
  std::vector<EdgeVertex> edges;
  std::vector<Eigen::Vector3f> linear_pos;
  ImplicitMesh mesh;
  const auto corner_node = [&](int i, int j, int k, int c) {
    return node(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
  };
  const auto edge_vertex = [&](int i, int j, int k, int ca, int cb) -> std::uint32_t {
    const std::size_t na = corner_node(i, j, k, ca), nb = corner_node(i, j, k, cb);
    const std::uint64_t key = std::uint64_t(na) * 7 + std::uint64_t((ca ^ cb) - 1);
    auto [it, inserted] = vertex_of_edge.try_emplace(key, std::uint32_t(edges.size()));
    if (inserted) {
      edges.push_back({std::uint32_t(na), std::uint32_t(nb)});
      const double fa = value[na], fb = value[nb];
      const double t = std::clamp(fa / (fa - fb), 0.02, 0.98);
      const Vec3 pa = position(i + (ca & 1), j + ((ca >> 1) & 1), k + ((ca >> 2) & 1));
      const Vec3 pb = position(i + (cb & 1), j + ((cb >> 1) & 1), k + ((cb >> 2) & 1));
      linear_pos.push_back((pa + t * (pb - pa)).cast<float>());
    }
    return it->second;
  };

  for (int kb = 0; kb < bz; ++kb)
    for (int jb = 0; jb < by; ++jb)
      for (int ib = 0; ib < bx; ++ib) {
        if (!active[(std::size_t(kb) * by + jb) * bx + ib]) continue;
        for (int k = kb * kBlock; k < std::min(nz - 1, (kb + 1) * kBlock); ++k)
          for (int j = jb * kBlock; j < std::min(ny - 1, (jb + 1) * kBlock); ++j)
            for (int i = ib * kBlock; i < std::min(nx - 1, (ib + 1) * kBlock); ++i) {
              std::array<float, 8> fc;
              int inside = 0;
              for (int c = 0; c < 8; ++c) {
                fc[c] = value[corner_node(i, j, k, c)];
                inside += fc[c] < 0;
              }
              if (inside == 0 || inside == 8) continue;
              for (const auto& tet : kTets) {
                int in[4], out[4], n_in = 0, n_out = 0;
                for (int c : tet) (fc[c] < 0 ? in[n_in++] : out[n_out++]) = c;
                if (n_in == 0 || n_out == 0) continue;
                // Gradient of the linear interpolant in this tetrahedron: one axis per step of the walk.
                Vec3 grad;
                for (int s = 0; s < 3; ++s) {
                  const int step = tet[s] ^ tet[s + 1];
                  const int axis = step == 1 ? 0 : step == 2 ? 1 : 2;
                  grad[axis] = double(fc[tet[s + 1]]) - double(fc[tet[s]]);
                }
                std::uint32_t poly[4];
                int n_poly = 0;
                if (n_in == 1 || n_out == 1) {
                  const int lone = n_in == 1 ? in[0] : out[0];
                  const int* others = n_in == 1 ? out : in;
                  for (int o = 0; o < 3; ++o)
                    poly[n_poly++] =
                        edge_vertex(i, j, k, std::min(lone, others[o]), std::max(lone, others[o]));
                } else {
                  const int cyc[4][2] = {{in[0], out[0]}, {in[0], out[1]}, {in[1], out[1]}, {in[1], out[0]}};
                  for (const auto& e : cyc)
                    poly[n_poly++] = edge_vertex(i, j, k, std::min(e[0], e[1]), std::max(e[0], e[1]));
                }
                for (int t = 1; t + 1 < n_poly; ++t) {
                  std::array<std::uint32_t, 3> tri = {poly[0], poly[t], poly[t + 1]};
                  const Vec3 p0 = linear_pos[tri[0]].cast<double>();
                  const Vec3 normal =
                      (linear_pos[tri[1]].cast<double>() - p0).cross(linear_pos[tri[2]].cast<double>() - p0);
                  if (normal.dot(grad) < 0) std::swap(tri[1], tri[2]);
                  mesh.triangles.push_back(tri);
                }
              }
            }
      }

  // Vertices: the linear crossing refined by two regula falsi (Illinois) steps on f along the edge.
  const auto node_position = [&](std::uint32_t n) {
    const int i = int(n % std::uint32_t(nx));
    const int j = int((n / std::uint32_t(nx)) % std::uint32_t(ny));
    const int k = int(n / (std::uint32_t(nx) * std::uint32_t(ny)));
    return position(i, j, k);
  };
  mesh.vertices.resize(edges.size());
  parallel_for(int(edges.size()), threads, [&](int begin, int end) {
    for (int v = begin; v < end; ++v) {
      const Vec3 pa = node_position(edges[v].n0), pb = node_position(edges[v].n1);
      double ta = 0, tb = 1, fa = value[edges[v].n0], fb = value[edges[v].n1];
      int last_side = 0;
      for (int it = 0; it < 2; ++it) {
        const double t = ta - fa * (tb - ta) / (fb - fa);
        const double ft = f(pa + t * (pb - pa));
        if ((ft < 0) == (fa < 0)) {
          ta = t, fa = ft;
          if (last_side == -1) fb *= 0.5;
          last_side = -1;
        } else {
          tb = t, fb = ft;
          if (last_side == 1) fa *= 0.5;
          last_side = 1;
        }
      }
      const double t = std::clamp(ta - fa * (tb - ta) / (fb - fa), 0.02, 0.98);
      mesh.vertices[v] = (pa + t * (pb - pa)).cast<float>();
    }
  });
  return mesh;
}

}  // namespace scanmesh::sim::detail

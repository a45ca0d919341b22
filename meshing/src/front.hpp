#pragma once
// The advancing front of one region: directed edges with the unmeshed area on their left, in layers.
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::meshing {

/// Edges live in stable slots (ids stay valid until the edge leaves the front). Each edge has a layer: the
/// region's boundary is layer 0 and a triangle's new edges lie one layer beyond the edge it was built on.
/// The next edge is drawn at random from the oldest layer still on the front, so the front advances as
/// layers of triangles along the lines (DESIGN.md 4.1) while the choice inside a layer stays random.
class Front {
 public:
  explicit Front(std::size_t nodes) : out_(nodes) {}

  bool empty() const noexcept { return alive_ == 0; }
  std::size_t size() const noexcept { return alive_; }
  const std::array<int, 2>& edge(int e) const { return slots_[std::size_t(e)].nodes; }
  int layer(int e) const { return slots_[std::size_t(e)].layer; }
  /// Makes room for nodes added since.
  void grow(std::size_t nodes) {
    if (out_.size() < nodes) out_.resize(nodes);
  }

  int find(int p, int q) const {
    for (int e : out_[std::size_t(p)]) {
      if (slots_[std::size_t(e)].nodes[1] == q) return e;
    }
    return -1;
  }
  bool has(int p, int q) const { return find(p, q) >= 0; }

  /// Adds p->q in `layer`, or cancels it against q->p where the front meets itself. False when p->q is
  /// already on the front.
  bool add(int p, int q, int layer) {
    if (const int back = find(q, p); back >= 0) {
      remove(back);
      return true;
    }
    return add_side(p, q, layer);
  }
  /// Adds p->q even when q->p is on the front: the two sides of an internal segment, a line that ends
  /// inside the region, each face unmeshed area of their own. False when p->q is already on the front.
  bool add_side(int p, int q, int layer) {
    if (has(p, q)) return false;
    int e = 0;
    if (!free_.empty()) {
      e = free_.back();
      free_.pop_back();
    } else {
      e = int(slots_.size());
      slots_.emplace_back();
    }
    Slot& s = slots_[std::size_t(e)];
    s.nodes = {p, q};
    s.layer = layer;
    s.alive = true;
    ++s.stamp;
    out_[std::size_t(p)].push_back(e);
    if (std::size_t(layer) >= layers_.size()) layers_.resize(std::size_t(layer) + 1);
    layers_[std::size_t(layer)].push_back({e, s.stamp});
    ++alive_;
    return true;
  }

  void remove(int e) {
    Slot& s = slots_[std::size_t(e)];
    auto& list = out_[std::size_t(s.nodes[0])];
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (list[i] == e) {
        list[i] = list.back();
        list.pop_back();
        break;
      }
    }
    s.alive = false;
    free_.push_back(e);
    --alive_;
  }

  /// A random edge of the oldest layer on the front. Precondition: !empty().
  int draw(std::mt19937_64& rng) {
    for (;;) {
      while (layers_[oldest_].empty()) ++oldest_;
      auto& bucket = layers_[oldest_];
      // An index below the bucket size, the same on every platform (std::uniform_int_distribution's
      // algorithm is left open by the standard; mt19937_64's sequence is not). The modulo bias is below
      // 2^-40 and does not matter for the choice of an edge.
      const std::size_t i = std::size_t(rng() % bucket.size());
      const auto [e, stamp] = bucket[i];
      const Slot& s = slots_[std::size_t(e)];
      if (s.alive && s.stamp == stamp) return e;
      bucket[i] = bucket.back();  // an edge that left the front since: forget it
      bucket.pop_back();
    }
  }

  /// The edge that follows `e` where the front goes on from its end node: at a node the front touches more
  /// than once, the paper's maximum-angle rule -- the outgoing edge turned farthest counter-clockwise from
  /// the incoming edge's reverse direction, so the unmeshed sector between them holds no other front edge.
  /// `nodes[i].uv` gives positions in index space; `period` unwraps u.
  template <class Nodes>
  int successor(int e, const Nodes& nodes, double period) const {
    const int v = slots_[std::size_t(e)].nodes[1];
    const auto& list = out_[std::size_t(v)];
    if (list.size() == 1) return list[0];
    const Vec2 pv = nodes[std::size_t(v)].uv;
    auto dir = [&](int n) {
      Vec2 d = nodes[std::size_t(n)].uv - pv;
      d.x() -= std::round(d.x() / period) * period;
      return d;
    };
    const Vec2 back = dir(slots_[std::size_t(e)].nodes[0]);
    int best = -1;
    double best_angle = -1;
    for (int c : list) {
      const Vec2 d = dir(slots_[std::size_t(c)].nodes[1]);
      double angle = std::atan2(back.x() * d.y() - back.y() * d.x(), back.dot(d));
      if (angle <= 0) angle += 2 * std::numbers::pi;
      if (angle > best_angle) {
        best_angle = angle;
        best = c;
      }
    }
    return best;
  }

  /// The front's components: closed chains of edges followed by successor(). Each edge is in one.
  template <class Nodes>
  std::size_t parts(const Nodes& nodes, double period) const {
    std::vector<char> seen(slots_.size(), 0);
    std::size_t count = 0;
    for (std::size_t start = 0; start < slots_.size(); ++start) {
      if (seen[start] || !slots_[start].alive) continue;
      ++count;
      int e = int(start);
      while (e >= 0 && !seen[std::size_t(e)]) {
        seen[std::size_t(e)] = 1;
        e = successor(e, nodes, period);
      }
    }
    return count;
  }

  /// Every edge on the front, for reports.
  std::vector<std::array<int, 2>> edges() const {
    std::vector<std::array<int, 2>> out;
    for (const Slot& s : slots_) {
      if (s.alive) out.push_back(s.nodes);
    }
    return out;
  }

 private:
  struct Slot {
    std::array<int, 2> nodes{};
    int layer = 0;
    std::uint32_t stamp = 0;
    bool alive = false;
  };
  std::vector<Slot> slots_;
  std::vector<int> free_;
  std::vector<std::vector<int>> out_;  // per node: the edges starting there
  std::vector<std::vector<std::pair<int, std::uint32_t>>> layers_;
  std::size_t oldest_ = 0;
  std::size_t alive_ = 0;
};

}  // namespace scanmesh::meshing

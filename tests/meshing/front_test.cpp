// The front's own rules: cancelling where it meets itself, layers, and the maximum-angle successor.
#include "front.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <vector>

namespace scanmesh::meshing {
namespace {

struct Node {
  Vec2 uv;
};

// Two unit squares touching at one corner (node 2), both counter-clockwise: a front of 8 edges in two parts.
std::vector<Node> bow_tie() { return {{{0, 0}}, {{1, 0}}, {{1, 1}}, {{0, 1}}, {{2, 1}}, {{2, 2}}, {{1, 2}}}; }

TEST(Front, MaximumAngleSuccessorKeepsPartsTouchingAtANodeApart) {
  const auto nodes = bow_tie();
  Front f(nodes.size());
  for (auto [p, q] :
       std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {2, 3}, {3, 0}, {2, 4}, {4, 5}, {5, 6}, {6, 2}})
    ASSERT_TRUE(f.add(p, q, 0));
  EXPECT_EQ(f.size(), 8U);
  EXPECT_EQ(f.parts(nodes, 100.0), 2U);
  // At node 2, the edge arriving from 1 goes on to 3 (its own square), the one from 6 goes on to 4.
  EXPECT_EQ(f.edge(f.successor(f.find(1, 2), nodes, 100.0))[1], 3);
  EXPECT_EQ(f.edge(f.successor(f.find(6, 2), nodes, 100.0))[1], 4);
}

TEST(Front, SuccessorUnwrapsAcrossTheSeam) {
  // A triangle across u = 0 of a period-10 cylinder, and another touching it at node 0.
  const std::vector<Node> nodes = {{{0, 0}}, {{1, 1}}, {{9, 1}}, {{1, -1}}, {{9, -1}}};
  Front f(nodes.size());
  for (auto [p, q] : std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {2, 0}, {0, 4}, {4, 3}, {3, 0}})
    ASSERT_TRUE(f.add(p, q, 0));
  EXPECT_EQ(f.parts(nodes, 10.0), 2U);
  EXPECT_EQ(f.edge(f.successor(f.find(2, 0), nodes, 10.0))[1], 1);
}

TEST(Front, MeetingEdgesCancelAndDuplicatesAreRefused) {
  Front f(3);
  EXPECT_TRUE(f.add(0, 1, 0));
  EXPECT_FALSE(f.add(0, 1, 0));
  EXPECT_TRUE(f.add(1, 0, 1));  // the front meets itself: both leave
  EXPECT_TRUE(f.empty());
}

TEST(Front, DrawsFromTheOldestLayerOnly) {
  Front f(8);
  f.add(0, 1, 0);
  f.add(1, 2, 1);
  f.add(2, 3, 1);
  std::mt19937_64 rng(1);
  EXPECT_EQ(f.layer(f.draw(rng)), 0);
  f.remove(f.find(0, 1));
  std::set<int> seen;
  for (int i = 0; i < 50; ++i) seen.insert(f.edge(f.draw(rng))[0]);
  EXPECT_EQ(seen, (std::set<int>{1, 2}));  // both layer-1 edges come up
}

}  // namespace
}  // namespace scanmesh::meshing

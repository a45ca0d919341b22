#include "scanmesh/base/progress.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

namespace scanmesh {
namespace {

TEST(Progress, StagesNestAndEndWithTheirScope) {
  std::vector<ProgressState> seen;
  Progress p([&](const ProgressState& s) { seen.push_back(s); });
  {
    const auto outer = p.stage("mesh", 1, 2);
    {
      const auto inner = p.stage("regions", 2, 4);
      p.advance(0.5, "region 'nose'");
      p.advance(7.0);           // clamped
      p.advance(std::nan(""));  // not a fraction: none
    }
    EXPECT_EQ(p.state().stages.size(), 1U);
  }
  EXPECT_TRUE(p.state().stages.empty());
  ASSERT_EQ(seen.size(), 5U);
  EXPECT_EQ(seen[0].stages.size(), 1U);
  EXPECT_EQ(seen[1].stages.back().name, "regions");
  EXPECT_EQ(seen[1].stages.back().index, 2);
  EXPECT_EQ(seen[1].stages.back().count, 4);
  EXPECT_EQ(seen[2].stages.back().fraction, 0.5);
  EXPECT_EQ(seen[2].stages.back().detail, "region 'nose'");
  EXPECT_EQ(seen[2].stages.front().name, "mesh");
  EXPECT_EQ(seen[3].stages.back().fraction, 1.0);
  EXPECT_EQ(seen[4].stages.back().fraction, 0.0);
  p.advance(0.3);  // no stage running: nothing to report
  EXPECT_EQ(seen.size(), 5U);
}

TEST(Progress, ACancelStopsTheNextCheckFromAnyThread) {
  Progress p;
  EXPECT_NO_THROW(p.check());
  std::thread([&] { p.cancel(); }).join();
  EXPECT_TRUE(p.cancelled());
  EXPECT_THROW(p.check(), Cancelled);
  EXPECT_THROW(p.advance(0.1), Cancelled);
  EXPECT_THROW((void)p.stage("write", 1, 1), Cancelled);
  EXPECT_THROW(check_progress(&p), Cancelled);
  EXPECT_NO_THROW(check_progress(nullptr));
  try {
    p.check();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "cancelled");
  }
}

}  // namespace
}  // namespace scanmesh

#include <gtest/gtest.h>

#include "schedule.hpp"

namespace pathkd::bench {
namespace {

TEST(Schedule, NoLimitMeansTheCapOnly) {
  Schedule s(0, {1, 1, 1}, 8.0);
  s.start_scene(10);
  EXPECT_DOUBLE_EQ(s.batch_budget_s(), 8.0);
  EXPECT_FALSE(s.scene_over_share());
  EXPECT_DOUBLE_EQ(s.scene_share_s(), 0.0);
  Schedule none(0, {1, 1, 1}, 0.0);
  none.start_scene(10);
  EXPECT_DOUBLE_EQ(none.batch_budget_s(), 0.0);
}

TEST(Schedule, SharesSplitTheLimit) {
  Schedule s(100, {2, 1, 1}, 0.0);
  s.start_scene(10);
  EXPECT_NEAR(s.scene_share_s(), 50.0, 0.1);
  // 60% of the share over 10 batches.
  EXPECT_NEAR(s.batch_budget_s(), 3.0, 0.05);
  for (int i = 0; i < 9; ++i) s.batch_done();
  EXPECT_NEAR(s.batch_budget_s(), 30.0, 0.1);
  EXPECT_FALSE(s.scene_over_share());
  // A tenth of the 50 s share for rebuilds: 5 s.
  EXPECT_EQ(s.rebuilds(10, 100.0), 10u);
  EXPECT_EQ(s.rebuilds(10, 900.0), 5u);
  EXPECT_EQ(s.rebuilds(10, 1e5), Schedule::kMinRebuilds);
}

TEST(Schedule, CapAndFloorBoundTheBudget) {
  Schedule capped(1000, {1}, 2.0);
  capped.start_scene(1);
  EXPECT_DOUBLE_EQ(capped.batch_budget_s(), 2.0);
  Schedule late(0.001, {1}, 0.0);
  late.start_scene(100);
  EXPECT_DOUBLE_EQ(late.batch_budget_s(), 0.3);
}

}  // namespace
}  // namespace pathkd::bench

// The per-scene double buffer: queries take the current frame while the next
// one builds, wait for frames asked for, and never go back in time.
#include <gtest/gtest.h>

#include "scene_state.hpp"
#include "test_support.hpp"

namespace pathkd::server {
namespace {

struct Got {
  std::shared_ptr<const Frame> frame;
  uint64_t number = 0;
  int calls = 0;
};

SceneState::FrameHandler into(Got& got) {
  return [&got](std::shared_ptr<const Frame> frame, uint64_t number) {
    got.frame = std::move(frame);
    got.number = number;
    ++got.calls;
  };
}

class SceneStateTest : public ::testing::Test {
 protected:
  SceneStateTest() : pool_("test", 1) {
    auto meshes = test::test_scene(8, 12);
    scene_ = std::make_unique<Scene>(test::engine(), meshes);
    frame0_ = scene_->build();
    scene_->set_positions(0, test::ripple(meshes[0], 1));
    frame1_ = scene_->build();
    state_ = std::make_shared<SceneState>(1, 0, std::vector<uint32_t>{1, 1}, 2, pool_);
  }
  WorkerPool pool_;
  std::unique_ptr<Scene> scene_;
  std::shared_ptr<const Frame> frame0_, frame1_;
  std::shared_ptr<SceneState> state_;
};

TEST_F(SceneStateTest, QueriesBeforeTheFirstFrameWaitForIt) {
  Got got;
  uint64_t latest = 0;
  EXPECT_EQ(state_->acquire(0, into(got), latest), SceneState::Acquire::kWaiting);
  EXPECT_EQ(got.calls, 0);
  state_->publish(0, frame0_);
  EXPECT_EQ(got.calls, 1);
  EXPECT_EQ(got.frame, frame0_);
}

TEST_F(SceneStateTest, APendingBuildDoesNotBlockQueriesOnThePreviousFrame) {
  state_->publish(0, frame0_);
  uint64_t last = 0;
  ASSERT_TRUE(state_->claim_frame(1, last));  // frame 1 is "building"
  Got got;
  uint64_t latest = 0;
  EXPECT_EQ(state_->acquire(0, into(got), latest), SceneState::Acquire::kNow);
  EXPECT_EQ(got.number, 0u);
  EXPECT_EQ(got.frame, frame0_);
  EXPECT_EQ(latest, 1u);
  // Publishing frame 1 leaves the query's frame intact and traceable.
  const auto rays = test::random_rays(200, 9);
  const auto before = got.frame->trace(rays, TraceMode::kClosest);
  state_->publish(1, frame1_);
  frame0_.reset();  // the query's reference is now the only one
  test::expect_same_hits(before, got.frame->trace(rays, TraceMode::kClosest));
}

TEST_F(SceneStateTest, MinFrameWaitsAndLaterQueriesDoNotGoBack) {
  state_->publish(0, frame0_);
  uint64_t last = 0;
  ASSERT_TRUE(state_->claim_frame(1, last));
  Got waiting, after;
  uint64_t latest = 0;
  EXPECT_EQ(state_->acquire(1, into(waiting), latest), SceneState::Acquire::kWaiting);
  // A query without min_frame after it must not trace frame 0 any more.
  EXPECT_EQ(state_->acquire(0, into(after), latest), SceneState::Acquire::kWaiting);
  state_->publish(1, frame1_);
  EXPECT_EQ(waiting.number, 1u);
  EXPECT_EQ(after.number, 1u);
  // Frame numbers must grow; a frame never claimed is unavailable.
  EXPECT_FALSE(state_->claim_frame(1, last));
  EXPECT_EQ(last, 1u);
  Got never;
  EXPECT_EQ(state_->acquire(5, into(never), latest), SceneState::Acquire::kUnavailable);
  EXPECT_EQ(never.calls, 0);
}

TEST_F(SceneStateTest, AFailedBuildReleasesItsWaitersAndTheFloor) {
  state_->publish(0, frame0_);
  uint64_t last = 0;
  ASSERT_TRUE(state_->claim_frame(3, last));
  Got waiting;
  uint64_t latest = 0;
  EXPECT_EQ(state_->acquire(3, into(waiting), latest), SceneState::Acquire::kWaiting);
  state_->abandon(3, false);
  EXPECT_EQ(waiting.calls, 1);
  EXPECT_EQ(waiting.frame, nullptr);  // told: frame 3 will not come
  Got now;
  EXPECT_EQ(state_->acquire(0, into(now), latest), SceneState::Acquire::kNow);
  EXPECT_EQ(now.number, 0u);
  EXPECT_FALSE(state_->claim_frame(3, last));  // numbers are not reused
  EXPECT_TRUE(state_->claim_frame(4, last));
}

TEST_F(SceneStateTest, AFailedCreationFailsEveryone) {
  Got waiting;
  uint64_t latest = 0;
  EXPECT_EQ(state_->acquire(0, into(waiting), latest), SceneState::Acquire::kWaiting);
  state_->abandon(0, true);
  EXPECT_EQ(waiting.calls, 1);
  EXPECT_EQ(waiting.frame, nullptr);
  EXPECT_TRUE(state_->creation_failed());
  uint64_t last = 0;
  EXPECT_FALSE(state_->claim_frame(1, last));
  Got later;
  EXPECT_EQ(state_->acquire(0, into(later), latest), SceneState::Acquire::kUnavailable);
}

}  // namespace
}  // namespace pathkd::server

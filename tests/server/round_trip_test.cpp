// Round trips through the real server, checked against the same engine
// called in-process on the same positions and rays.
#include <gtest/gtest.h>

#include <chrono>

#include "test_support.hpp"

namespace pathkd::test {
namespace {

using client::FrameUpdate;

TEST(RoundTrip, ClosestAndAnyHitsEqualInProcessEngine) {
  TestServer server(test_config());
  auto c = server.connect_and_hello("round-trip");
  auto meshes = test_scene();
  Scene local(engine(), meshes);
  const auto rays = random_rays(4096, 11);

  const auto created = c.create_scene(meshes);
  EXPECT_EQ(created.frame, 0u);
  EXPECT_EQ(created.stats.triangles, local.triangle_count());
  auto frame = local.build();
  {
    const auto hits = c.trace(created.scene_id, rays);
    EXPECT_EQ(hits.frame(), 0u);
    EXPECT_EQ(hits.mode(), TraceMode::kClosest);
    expect_same_hits(frame->trace(rays, TraceMode::kClosest), hits.hits());
  }
  for (uint64_t f = 1; f <= 3; ++f) {
    const auto sphere = ripple(meshes[0], f);
    FrameUpdate update;
    update.positions.push_back({0, sphere});
    update.transforms.push_back({1, slide(f)});
    const auto built = c.update_frame(created.scene_id, f, update);
    EXPECT_EQ(built.frame, f);
    EXPECT_GT(built.build_ms, 0.0);
    local.set_positions(0, sphere);
    local.set_transform(1, slide(f));
    frame = local.build();
    EXPECT_EQ(built.stats.triangles, frame->stats().triangles);
    EXPECT_EQ(built.stats.nodes, frame->stats().nodes);
    EXPECT_EQ(built.stats.references, frame->stats().references);
    EXPECT_EQ(built.stats.rebuilt_triangles, frame->stats().rebuilt_triangles);
    EXPECT_EQ(built.stats.instances, frame->stats().instances);

    const auto hits = c.trace(created.scene_id, rays);
    EXPECT_EQ(hits.frame(), f);
    expect_same_hits(frame->trace(rays, TraceMode::kClosest), hits.hits());

    const auto any = c.trace(created.scene_id, rays, TraceMode::kAny);
    ASSERT_EQ(any.occluded().size(), rays.size());
    EXPECT_TRUE(any.hits().empty());
    const auto expected = frame->trace(rays, TraceMode::kAny);
    size_t differ = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      differ += (expected[i].prim != kInvalidId) != bool(any.occluded()[i]);
    }
    EXPECT_EQ(differ, 0u);
  }
}

TEST(RoundTrip, TransformOnlyUpdateMovesTheMesh) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  auto meshes = test_scene(8, 12);
  const auto id = c.create_scene(meshes).scene_id;
  // A ray straight down at the grid (y = -1) beside the sphere.
  const std::vector<Ray> ray = {Ray{{1.8f, 5, 1.8f}, 0, {0, -1, 0}, 100}};
  const float t0 = c.trace(id, ray).hits()[0].t;
  EXPECT_NEAR(t0, 6.0f, 1e-4f);
  FrameUpdate update;
  Transform up = kIdentityTransform;
  up[7] = 0.5f;  // lift the grid by 0.5
  update.transforms.push_back({1, up});
  c.update_frame(id, 1, update);
  const auto hits = c.trace(id, ray);
  EXPECT_EQ(hits.frame(), 1u);
  EXPECT_NEAR(hits.hits()[0].t, 5.5f, 1e-4f);
  EXPECT_EQ(hits.hits()[0].mesh, 1u);
}

TEST(RoundTrip, EmptyBatchAndFirstFrameNumber) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const auto created = c.create_scene(test_scene(6, 8), 41);
  EXPECT_EQ(created.frame, 41u);
  const auto hits = c.trace(created.scene_id, {});
  EXPECT_EQ(hits.size(), 0u);
  EXPECT_EQ(hits.frame(), 41u);
}

TEST(RoundTrip, MinFrameWaitsForAPipelinedUpdate) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  auto meshes = test_scene(16, 24);
  const auto id = c.create_scene(meshes).scene_id;
  const auto rays = random_rays(512, 3);
  std::vector<std::vector<float>> frames;
  for (uint64_t f = 1; f <= 5; ++f) frames.push_back(ripple(meshes[0], f));
  for (uint64_t f = 1; f <= 5; ++f) {
    FrameUpdate update;
    update.positions.push_back({0, frames[f - 1]});
    c.send_update_frame(id, f, update);
  }
  c.send_trace(id, rays, TraceMode::kClosest, 5);  // must see frame 5 exactly
  for (uint64_t f = 1; f <= 5; ++f) EXPECT_EQ(c.read_reply().get<client::FrameBuilt>().frame, f);
  auto reply = c.read_reply();
  const auto& hits = reply.get<client::Hits>();
  EXPECT_EQ(hits.frame(), 5u);
  Scene local(engine(), meshes);
  local.set_positions(0, frames[4]);
  expect_same_hits(local.build()->trace(rays, TraceMode::kClosest), hits.hits());
}

// FrameBuilt.wait_ms and build_ms, Hits.wait_ms and trace_ms are intervals on the
// server between its receipt of a request and its reply, so each sum fits inside the
// client's own round trip (the test server shares the client's steady clock).
TEST(RoundTrip, ServerStageTimesFitInsideTheClientsRoundTrips) {
  using Clock = std::chrono::steady_clock;
  const auto ms_between = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  auto meshes = test_scene(24, 32);
  const auto id = c.create_scene(meshes).scene_id;
  const auto rays = random_rays(4096, 5);
  // Three updates and a trace of the last, pipelined: each queues behind the one before.
  std::vector<std::vector<float>> frames;  // the updates view them
  for (uint64_t f = 1; f <= 3; ++f) frames.push_back(ripple(meshes[0], f));
  std::vector<Clock::time_point> sent;
  for (uint64_t f = 1; f <= 3; ++f) {
    FrameUpdate update;
    update.positions.push_back({0, frames[f - 1]});
    sent.push_back(Clock::now());
    c.send_update_frame(id, f, update);
  }
  const auto trace_sent = Clock::now();
  c.send_trace(id, rays, TraceMode::kClosest, 3);
  for (uint64_t f = 1; f <= 3; ++f) {
    auto reply = c.read_reply();
    const double round_trip = ms_between(sent[f - 1], Clock::now());
    const auto& built = reply.get<client::FrameBuilt>();
    EXPECT_EQ(built.frame, f);
    EXPECT_GE(built.wait_ms, 0.0) << "frame " << f;
    EXPECT_GT(built.build_ms, 0.0) << "frame " << f;
    EXPECT_LE(built.wait_ms + built.build_ms, round_trip) << "frame " << f;
  }
  auto reply = c.read_reply();
  const double round_trip = ms_between(trace_sent, Clock::now());
  const auto& hits = reply.get<client::Hits>();
  EXPECT_EQ(hits.frame(), 3u);
  EXPECT_GE(hits.wait_ms(), 0.0);
  EXPECT_GT(hits.trace_ms(), 0.0);
  EXPECT_LE(hits.wait_ms() + hits.trace_ms(), round_trip);
}

TEST(RoundTrip, StatsCountFramesRaysAndErrors) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const auto id = c.create_scene(test_scene(6, 8)).scene_id;
  const auto rays = random_rays(1000, 5);
  c.trace(id, rays);
  c.trace(id, rays, TraceMode::kAny);
  EXPECT_THROW(c.trace(id + 1000, rays), client::ServerError);
  const auto s = c.stats();
  EXPECT_EQ(s.frames_built, 1u);
  EXPECT_EQ(s.rays_traced, 2000u);
  EXPECT_GT(s.rays_per_second, 0.0);
  EXPECT_GT(s.build_ms_p50, 0.0);
  EXPECT_GE(s.build_ms_p99, s.build_ms_p50);
  EXPECT_EQ(s.connections_open, 1u);
  EXPECT_EQ(s.scenes_open, 1u);
  ASSERT_EQ(s.errors.count(uint32_t(wire::ErrorCode::NotFound)), 1u);
  EXPECT_EQ(s.errors.at(uint32_t(wire::ErrorCode::NotFound)), 1u);
}

TEST(RoundTrip, DropSceneFreesItsSlot) {
  auto config = test_config();
  config.limits.max_scenes_per_connection = 1;
  TestServer server(config);
  auto c = server.connect_and_hello();
  const auto a = c.create_scene(test_scene(6, 8)).scene_id;
  c.drop_scene(a);
  try {
    c.trace(a, random_rays(4, 1));
    FAIL() << "trace on a dropped scene succeeded";
  } catch (const client::ServerError& e) {
    EXPECT_EQ(e.code(), uint32_t(wire::ErrorCode::NotFound));
  }
  EXPECT_NO_THROW(c.create_scene(test_scene(6, 8)));
}

}  // namespace
}  // namespace pathkd::test

// Many connections at once: isolation, pipelining under load, timeouts and
// shutdown with clients connected.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "test_support.hpp"

namespace pathkd::test {
namespace {

using client::FrameUpdate;
using client::ServerError;
using wire::ErrorCode;

uint32_t code_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const ServerError& e) {
    return e.code();
  }
  return 0;
}

TEST(Sessions, ClientsCannotTouchEachOthersScenes) {
  TestServer server(test_config());
  auto a = server.connect_and_hello("a");
  auto b = server.connect_and_hello("b");
  const auto meshes = test_scene(8, 12);
  const auto scene = a.create_scene(meshes).scene_id;
  const auto rays = random_rays(128, 8);
  const auto before = a.trace(scene, rays);

  FrameUpdate update;
  update.transforms.push_back({1, slide(3)});
  EXPECT_EQ(code_of([&] { b.trace(scene, rays); }), uint32_t(ErrorCode::NotFound));
  EXPECT_EQ(code_of([&] { b.update_frame(scene, 1, update); }), uint32_t(ErrorCode::NotFound));
  EXPECT_EQ(code_of([&] { b.drop_scene(scene); }), uint32_t(ErrorCode::NotFound));
  // b's own scene is independent of a's.
  const auto own = b.create_scene(meshes).scene_id;
  EXPECT_NE(own, scene);
  b.update_frame(own, 1, update);

  const auto after = a.trace(scene, rays);
  EXPECT_EQ(after.frame(), 0u);
  expect_same_hits(before.hits(), after.hits());
  // a's scenes end with a's connection.
  a.close();
  for (int i = 0; i < 100 && server.server().stats().scenes_open != 1; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(server.server().stats().scenes_open, 1u);
}

// 8 clients, each its own scene, each pipelining 100 frames with a query
// after each: every reply present, in order, frames never going back.
TEST(Sessions, EightClientsPipelineHundredFramesWithQueries) {
  constexpr int kClients = 8;
  constexpr uint64_t kFrames = 100;
  TestServer server(test_config());
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int k = 0; k < kClients; ++k) {
    threads.emplace_back([&, k] {
      try {
        auto c = server.connect_and_hello("client " + std::to_string(k));
        auto meshes = test_scene(12, 16 + 2 * uint32_t(k));
        const auto scene = c.create_scene(meshes).scene_id;
        const auto rays = random_rays(64, 100 + k);
        std::vector<std::vector<float>> positions(kFrames + 1);
        std::vector<uint64_t> ids;
        for (uint64_t f = 1; f <= kFrames; ++f) {
          positions[f] = ripple(meshes[0], f);
          FrameUpdate update;
          update.positions.push_back({0, positions[f]});
          if (f % 3 == 0) update.transforms.push_back({1, slide(f)});
          ids.push_back(c.send_update_frame(scene, f, update));
          // Half the queries insist on the frame just sent, half take the latest.
          ids.push_back(c.send_trace(scene, rays, f % 2 ? TraceMode::kClosest : TraceMode::kAny,
                                     f % 2 ? f : 0));
        }
        uint64_t last_frame = 0;
        for (uint64_t i = 0; i < ids.size(); ++i) {
          auto reply = c.read_reply();
          if (reply.request_id != ids[i]) throw std::runtime_error("reply out of order");
          const uint64_t f = i / 2 + 1;
          if (i % 2 == 0) {
            if (reply.get<client::FrameBuilt>().frame != f)
              throw std::runtime_error("wrong frame built");
          } else {
            const auto& hits = reply.get<client::Hits>();
            if (hits.size() != rays.size()) throw std::runtime_error("hit count");
            if (hits.frame() < last_frame) throw std::runtime_error("frame went back");
            if (f % 2 && hits.frame() < f) throw std::runtime_error("min_frame not honoured");
            last_frame = hits.frame();
          }
        }
        if (c.outstanding() != 0) throw std::runtime_error("replies left over");
        // The last frame is the one served now.
        const auto hits = c.trace(scene, rays);
        if (hits.frame() != kFrames) throw std::runtime_error("latest frame not served");
      } catch (const std::exception& e) {
        ++failures;
        ADD_FAILURE() << "client " << k << ": " << e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  const auto stats = server.server().stats();
  EXPECT_EQ(stats.frames_built, uint64_t(kClients) * (kFrames + 1));
  EXPECT_EQ(stats.rays_traced, uint64_t(kClients) * (kFrames + 1) * 64);
}

TEST(Sessions, ShutdownWithClientsConnectedAndWorkInFlight) {
  auto server = std::make_unique<TestServer>(test_config());
  std::vector<client::Connection> clients;
  for (int k = 0; k < 4; ++k) clients.push_back(server->connect_and_hello());
  auto meshes = test_scene(16, 24);
  for (int k = 0; k < 2; ++k) {
    const auto scene = clients[k].create_scene(meshes).scene_id;
    for (uint64_t f = 1; f <= 20; ++f) {
      const auto p = ripple(meshes[0], f);
      FrameUpdate update;
      update.positions.push_back({0, p});
      clients[k].send_update_frame(scene, f, update);
      clients[k].send_trace(scene, random_rays(2000, uint32_t(f)));
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  server->stop();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(seconds, 10.0);
  // Every client sees the connection end (after whatever replies made it).
  for (auto& c : clients) {
    bool ended = false;
    for (int i = 0; i < 100 && !ended; ++i) {
      try {
        c.read_reply();
      } catch (const client::ConnectionError&) {
        ended = true;
      }
    }
    EXPECT_TRUE(ended);
  }
  server.reset();
}

TEST(Sessions, IdleConnectionsAreClosed) {
  auto config = test_config();
  config.idle_timeout_s = 0.3;
  TestServer server(config);
  auto c = server.connect_and_hello();
  std::this_thread::sleep_for(std::chrono::milliseconds(900));
  EXPECT_THROW(c.stats(), client::ConnectionError);
}

TEST(Sessions, ReaderThatNeverReadsIsDisconnected) {
  auto config = test_config();
  config.write_timeout_s = 0.5;
  TestServer server(config);
  auto slow = server.connect_and_hello("slow");
  const auto scene = slow.create_scene(test_scene(6, 8)).scene_id;
  // 20 replies of 100k hits (2 MB each) cannot all fit in socket buffers.
  const auto rays = random_rays(100000, 3);
  try {
    for (int i = 0; i < 20; ++i) slow.send_trace(scene, rays, TraceMode::kClosest);
  } catch (const client::ConnectionError&) {
    // The server may already have hung up on us.
  }
  bool closed = false;
  for (int i = 0; i < 300 && !closed; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    closed = server.server().stats().connections_open == 0;
  }
  EXPECT_TRUE(closed) << "the slow reader is still connected";
  // Others are served meanwhile and after.
  auto fine = server.connect_and_hello("fine");
  EXPECT_NO_THROW(fine.stats());
}

TEST(Sessions, ServerStopsReadingAtThePipelineLimit) {
  auto config = test_config();
  config.limits.max_pipelined_requests = 4;
  TestServer server(config);
  auto c = server.connect_and_hello();
  const auto scene = c.create_scene(test_scene(6, 8)).scene_id;
  const auto rays = random_rays(16, 1);
  // More than the limit still completes: the server resumes reading as
  // replies leave, so the pipeline just runs slower.
  for (int i = 0; i < 50; ++i) c.send_trace(scene, rays);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(c.read_reply().get<client::Hits>().size(), 16u);
}

}  // namespace
}  // namespace pathkd::test

namespace pathkd::test {
namespace {

TEST(Sessions, ConnectionsOverTheLimitAreRefused) {
  auto config = test_config();
  config.max_connections = 2;
  TestServer server(config);
  auto a = server.connect_and_hello("a");
  auto b = server.connect_and_hello("b");
  auto c = server.connect();
  auto reply = c.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<client::ErrorReply>(reply.body).code,
            uint32_t(wire::ErrorCode::LimitExceeded));
  EXPECT_THROW(c.read_reply(), client::ConnectionError);
  // A slot frees when a connection closes.
  a.close();
  bool admitted = false;
  for (int i = 0; i < 100 && !admitted; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    try {
      auto d = server.connect_and_hello("d");
      admitted = true;
    } catch (const std::exception&) {
    }
  }
  EXPECT_TRUE(admitted);
  EXPECT_NO_THROW(b.stats());
}

TEST(Sessions, SlowlyArrivingMessageIsNotIdle) {
  auto config = test_config();
  config.idle_timeout_s = 0.4;
  TestServer server(config);
  auto c = server.connect_and_hello();
  auto request = client::encode_stats(c.next_request_id());
  // Dribble the message over ~1 s, longer than the idle timeout, in pieces.
  const size_t n = request.size();
  for (size_t i = 0; i < n; ++i) {
    c.send_raw({request.data() + i, 1}, i + 1 == n ? 1 : 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1000 / n + 1));
  }
  EXPECT_NO_THROW(c.read_reply().get<client::StatsReply>());
}

}  // namespace
}  // namespace pathkd::test

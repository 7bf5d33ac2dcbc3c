// The memory budget (leases, estimates, refusals over the wire), dropped bodies
// and their request ids, and shutdown: every request read is answered (its reply
// or ShuttingDown), draining serves open connections and refuses new ones.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <random>
#include <thread>

#include "memory_budget.hpp"
#include "pathkd/wire/envelope.hpp"
#include "test_support.hpp"

namespace pathkd::test {
namespace {

using client::FrameUpdate;
using server::MemoryBudget;
using wire::ErrorCode;
using Clock = std::chrono::steady_clock;

TEST(MemoryBudget, LeasesChargeAndReturnTheirBytes) {
  MemoryBudget budget(1000);
  auto a = budget.try_reserve(600);
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(budget.in_use(), 600u);
  EXPECT_FALSE(budget.try_reserve(401).has_value());
  EXPECT_EQ(budget.in_use(), 600u);
  {
    auto b = budget.try_reserve(400);
    ASSERT_TRUE(b.has_value());
    EXPECT_EQ(budget.in_use(), 1000u);
  }
  EXPECT_EQ(budget.in_use(), 600u);
  EXPECT_FALSE(a->try_resize(1001));
  EXPECT_TRUE(a->try_resize(200));
  EXPECT_EQ(budget.in_use(), 200u);
  // Memory that exists already is counted past the limit; later reservations see it.
  auto forced = budget.force_reserve(900);
  EXPECT_EQ(budget.in_use(), 1100u);
  EXPECT_FALSE(budget.try_reserve(1).has_value());
  MemoryBudget::Lease moved = std::move(forced);
  forced = MemoryBudget::Lease();
  EXPECT_EQ(budget.in_use(), 1100u);
  moved.release();
  a.reset();
  EXPECT_EQ(budget.in_use(), 0u);
  EXPECT_FALSE(budget.try_reserve(uint64_t(-1)).has_value());
}

TEST(MemoryBudget, DefaultIsHalfOfTheSmallerMemory) {
  const uint64_t machine = server::default_memory_budget(0) * 2;
  EXPECT_GT(machine, 0u);
  EXPECT_EQ(server::default_memory_budget(1ull << 30), std::min<uint64_t>(machine, 1ull << 30) / 2);
}

// The estimate charged before a scene's first build covers what the build then
// reports, for meshes like the ones the engine's own tests bound (128 B/triangle).
TEST(MemoryBudget, SceneEstimateCoversTheBuild) {
  for (const auto& meshes : {test_scene(8, 12), test_scene(48, 64), test_scene(128, 160)}) {
    Scene scene(engine(), meshes);
    const auto frame = scene.build();
    uint64_t vertices = 0;
    for (const auto& m : meshes) vertices += m.positions.size() / 3;
    const TreeStats& st = frame->stats();
    const uint64_t actual = st.peak_build_bytes + st.tree_bytes + st.triangle_bytes;
    EXPECT_GE(server::scene_estimate_bytes(st.triangles, vertices), actual) << st.triangles;
    EXPECT_GE(server::scene_charge_bytes(st, vertices), actual + actual / 4);
  }
}

TEST(PeekRequestId, ReadsTheIdOfEveryRequestType) {
  const uint64_t id = 0x1122334455667788ull;
  const auto meshes = test_scene(4, 6);
  const auto rays = random_rays(3000, 1);
  FrameUpdate update;
  update.transforms.push_back({1, slide(2)});
  std::vector<client::RequestBuffer> requests;
  requests.push_back(client::encode_hello(id, "peek"));
  requests.push_back(client::encode_create_scene(id, meshes));
  requests.push_back(client::encode_update_frame(id, 5, 1, update));
  requests.push_back(client::encode_trace(id, 5, rays));
  requests.push_back(client::encode_trace_gathered(id, 5, rays).buffer);
  requests.push_back(client::encode_stats(id));
  requests.push_back(client::encode_drop_scene(id, 5));
  requests.push_back(client::encode_stats(0));
  for (size_t k = 0; k < requests.size(); ++k) {
    const std::span<const uint8_t> body(requests[k].data() + wire::kPrefixBytes,
                                        requests[k].size() - wire::kPrefixBytes);
    const auto head = body.first(std::min<size_t>(body.size(), wire::FrameDecoder::kSkipHeadBytes));
    EXPECT_EQ(wire::peek_request_id(head), k + 1 == requests.size() ? 0 : id) << "request " << k;
    // Cut short, it finds the id or says it cannot; never a wrong one.
    for (size_t n = 0; n < head.size(); ++n) {
      const auto got = wire::peek_request_id(head.first(n));
      if (got) {
        EXPECT_EQ(*got, k + 1 == requests.size() ? 0 : id) << k << " cut at " << n;
      }
    }
  }
  EXPECT_FALSE(wire::peek_request_id({}).has_value());
}

TEST(PeekRequestId, RandomBytesStayInBounds) {
  std::mt19937 rng(13);
  for (int i = 0; i < 20000; ++i) {
    std::vector<uint8_t> bytes(rng() % 64);
    for (auto& b : bytes) b = uint8_t(rng());
    (void)wire::peek_request_id(bytes);  // ASan and UBSan builds check the reads
  }
}

// Found by fuzz_message (tests/fuzz/regressions/message): an Envelope naming a message
// type without its table passed the FlatBuffers verifier, and the handler dereferenced
// the missing table. Now it is MalformedMessage, and the connection stays usable.
client::RequestBuffer envelope_without_table(uint64_t id, wire::Message type) {
  flatbuffers::FlatBufferBuilder fbb;
  wire::EnvelopeBuilder envelope(fbb);
  envelope.add_request_id(id);
  envelope.add_message_type(type);
  wire::FinishSizePrefixedEnvelopeBuffer(fbb, envelope.Finish());
  return fbb.Release();
}

TEST(UnionWithoutTable, IsRefusedByTheVerifier) {
  for (auto type : {wire::Message::Hello, wire::Message::CreateScene, wire::Message::UpdateFrame,
                    wire::Message::TraceRays, wire::Message::Stats, wire::Message::DropScene,
                    wire::Message::Welcome, wire::Message::Hits, wire::Message::StatsReply,
                    wire::Message::Error}) {
    const auto bytes = envelope_without_table(9, type);
    wire::FrameDecoder decoder;
    std::vector<wire::MessageBuffer> out;
    ASSERT_TRUE(decoder.feed({bytes.data(), bytes.size()}, out));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(wire::verify_envelope(out[0]), nullptr) << wire::EnumNameMessage(type);
  }
}

TEST(UnionWithoutTable, ServerAnswersMalformedMessageAndStaysUp) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  for (auto type : {wire::Message::UpdateFrame, wire::Message::TraceRays,
                    wire::Message::CreateScene, wire::Message::DropScene}) {
    const auto bytes = envelope_without_table(c.next_request_id(), type);
    c.send_raw({bytes.data(), bytes.size()});
    const auto reply = c.read_reply();
    ASSERT_TRUE(reply.is_error());
    EXPECT_EQ(std::get<client::ErrorReply>(reply.body).code, uint32_t(ErrorCode::MalformedMessage));
  }
  EXPECT_NO_THROW(c.stats());
}

TEST(FrameDecoderAdmission, RefusedBodyIsDroppedInSync) {
  const auto big = client::encode_trace(77, 3, random_rays(1000, 2));
  const auto small = client::encode_stats(78);
  std::vector<uint8_t> stream(big.data(), big.data() + big.size());
  stream.insert(stream.end(), small.data(), small.data() + small.size());
  wire::FrameDecoder decoder;
  std::vector<uint32_t> asked;
  decoder.set_admission([&](uint32_t length) {
    asked.push_back(length);
    return length < 1000;
  });
  int skipped = 0;
  std::vector<wire::MessageBuffer> messages;
  // Seven bytes at a time: prefixes and bodies split everywhere.
  for (size_t at = 0; at < stream.size();) {
    auto dst = decoder.next_buffer();
    ASSERT_FALSE(dst.empty());
    const size_t n = std::min({dst.size(), stream.size() - at, size_t(7)});
    std::copy_n(stream.data() + at, n, dst.data());
    at += n;
    switch (decoder.commit(n)) {
      case wire::FrameDecoder::Status::kSkipped:
        ++skipped;
        EXPECT_EQ(decoder.skip_reason(), wire::SkipReason::kRefused);
        EXPECT_EQ(decoder.skipped_length(), big.size() - wire::kPrefixBytes);
        EXPECT_EQ(wire::peek_request_id(decoder.skipped_head()), 77u);
        break;
      case wire::FrameDecoder::Status::kMessage:
        messages.push_back(decoder.take_message());
        break;
      default:
        break;
    }
  }
  EXPECT_EQ(skipped, 1);
  ASSERT_EQ(messages.size(), 1u);
  const auto* envelope = wire::verify_envelope(messages[0]);
  ASSERT_NE(envelope, nullptr);
  EXPECT_EQ(envelope->request_id(), 78u);
  EXPECT_EQ(asked.size(), 2u);
}

server::ServerConfig budget_config(uint64_t bytes) {
  auto config = test_config();
  config.limits.max_memory_bytes = bytes;
  return config;
}

TEST(MemoryBudgetServer, WelcomeAndStatsReportTheBudget) {
  TestServer server(budget_config(64ull << 20));
  auto c = server.connect();
  const auto welcome = c.hello("budget");
  EXPECT_EQ(welcome.limits.max_memory_bytes, 64ull << 20);
  const auto scene = c.create_scene(test_scene(16, 24)).scene_id;
  const auto stats = c.stats();
  EXPECT_EQ(stats.memory_budget_bytes, 64ull << 20);
  EXPECT_GT(stats.memory_bytes_in_use, 16u * 24 * 2 * 68);  // at least the scene's frame
  c.drop_scene(scene);
  // The scene's charge returns once it is gone; what remains is this Stats request.
  uint64_t in_use = 0;
  for (int i = 0; i < 100; ++i) {
    in_use = c.stats().memory_bytes_in_use;
    if (in_use < 4096) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_LT(in_use, 4096u);
  // Unconfigured, the budget is the machine's default, never zero.
  TestServer other;
  EXPECT_GT(other.connect().hello("default").limits.max_memory_bytes, 0u);
}

TEST(MemoryBudgetServer, SceneOverTheBudgetIsRefusedAndNothingIsDropped) {
  constexpr uint64_t kBudget = 8ull << 20;
  TestServer server(budget_config(kBudget));
  auto c = server.connect_and_hello();
  const auto small = test_scene(8, 12);
  const auto scene = c.create_scene(small).scene_id;
  const auto rays = random_rays(256, 4);
  const auto before = c.trace(scene, rays);
  // 160 x 120 x 2 = 38,400 triangles: 9.8 MB at 256 B a triangle, over 8 MiB; the
  // message itself (1.2 MB) fits.
  try {
    c.create_scene(test_scene(160, 120));
    ADD_FAILURE() << "a scene over the budget was accepted";
  } catch (const client::ServerError& e) {
    EXPECT_EQ(e.code(), uint32_t(ErrorCode::LimitExceeded));
    EXPECT_EQ(e.element(), int64_t(kBudget));
    EXPECT_NE(e.server_message().find("memory budget of 8388608 bytes"), std::string::npos)
        << e.server_message();
  }
  // The scene that existed still serves, on this connection and after others come.
  expect_same_hits(before.hits(), c.trace(scene, rays).hits());
  FrameUpdate update;
  const auto rippled = ripple(small[0], 1);
  update.positions.push_back({0, rippled});
  EXPECT_EQ(c.update_frame(scene, 1, update).frame, 1u);
  auto d = server.connect_and_hello("other");
  EXPECT_NO_THROW(d.create_scene(small));
  const auto stats = c.stats();
  EXPECT_GE(stats.errors.at(uint32_t(ErrorCode::LimitExceeded)), 1u);
}

TEST(MemoryBudgetServer, MessageOverTheBudgetIsRefusedWithItsRequestId) {
  constexpr uint64_t kBudget = 4ull << 20;
  TestServer server(budget_config(kBudget));
  auto c = server.connect_and_hello();
  const auto scene = c.create_scene(test_scene(8, 12)).scene_id;
  // 200,000 rays are 6.4 MB of request: dropped unread, refused, the stream in sync.
  const auto many = random_rays(200000, 5);
  const uint64_t id = c.send_trace(scene, many);
  const uint64_t after = c.send_stats();
  auto refused = c.read_reply();
  EXPECT_EQ(refused.request_id, id);
  ASSERT_TRUE(refused.is_error());
  const auto& error = std::get<client::ErrorReply>(refused.body);
  EXPECT_EQ(error.code, uint32_t(ErrorCode::LimitExceeded));
  EXPECT_EQ(error.element, int64_t(kBudget));
  EXPECT_NE(error.message.find("memory budget"), std::string::npos) << error.message;
  auto stats = c.read_reply();
  EXPECT_EQ(stats.request_id, after);
  EXPECT_NO_THROW(stats.get<client::StatsReply>());
  // A trace whose reply (20 bytes a ray) would not fit is refused before it runs:
  // 120,000 rays are 3.84 MB of request and 2.4 MB of reply.
  try {
    c.trace(scene, random_rays(120000, 6));
    ADD_FAILURE() << "a trace over the budget ran";
  } catch (const client::ServerError& e) {
    EXPECT_EQ(e.code(), uint32_t(ErrorCode::LimitExceeded));
    EXPECT_NE(e.server_message().find("the reply to 120000 rays"), std::string::npos)
        << e.server_message();
  }
  EXPECT_EQ(c.trace(scene, random_rays(1000, 7)).size(), 1000u);
}

// Many requests read, then stop(): each gets its reply or ShuttingDown, in order,
// and then the connection closes.
TEST(Shutdown, EveryRequestReadGetsItsReplyOrShuttingDown) {
  auto server = std::make_unique<TestServer>(test_config());
  auto c = server->connect_and_hello();
  // About 2 s of builds and traces: most are still queued when stop() comes.
  const auto meshes = test_scene(128, 160);
  const auto scene = c.create_scene(meshes).scene_id;
  const auto rays = random_rays(20000, 9);
  std::vector<uint64_t> ids;
  for (uint64_t f = 1; f <= 60; ++f) {
    FrameUpdate update;
    const auto p = ripple(meshes[0], f);
    update.positions.push_back({0, p});
    ids.push_back(c.send_update_frame(scene, f, update));
    ids.push_back(c.send_trace(scene, rays, TraceMode::kClosest, f));
  }
  // Long enough for the server to read every request (50 MB on loopback).
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  std::jthread stopper([&] { server->stop(); });
  size_t shutting_down = 0, answered = 0;
  for (size_t i = 0; i < ids.size(); ++i) {
    client::Reply reply;
    try {
      reply = c.read_reply();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "reply " << i << " of " << ids.size() << ": " << e.what();
      break;
    }
    EXPECT_EQ(reply.request_id, ids[i]) << "reply " << i;
    if (reply.is_error()) {
      const auto& e = std::get<client::ErrorReply>(reply.body);
      EXPECT_EQ(e.code, uint32_t(ErrorCode::ShuttingDown)) << e.message;
      ++shutting_down;
    } else if (i % 2 == 0) {
      EXPECT_EQ(reply.get<client::FrameBuilt>().frame, i / 2 + 1);
      ++answered;
    } else {
      EXPECT_EQ(reply.get<client::Hits>().size(), rays.size());
      ++answered;
    }
  }
  EXPECT_THROW(c.read_reply(), client::ConnectionError);
  stopper.join();
  EXPECT_EQ(shutting_down + answered, ids.size());
  std::cout << answered << " requests answered, " << shutting_down << " refused (ShuttingDown)\n";
  server.reset();
}

// A drain serves the open connection as usual, refuses new ones, and ends as soon
// as the last connection closes.
TEST(Shutdown, DrainServesOpenConnectionsAndRefusesNewOnes) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const auto meshes = test_scene(8, 12);
  const auto scene = c.create_scene(meshes).scene_id;
  const auto t0 = Clock::now();
  std::jthread stopper([&] {
    server.server().request_stop(60);
    server.server().stop();
  });
  for (int i = 0; i < 500 && server.server().accepting(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_FALSE(server.server().accepting());
  EXPECT_THROW(server.connect(), client::ConnectionError);
  FrameUpdate update;
  const auto rippled = ripple(meshes[0], 1);
  update.positions.push_back({0, rippled});
  EXPECT_EQ(c.update_frame(scene, 1, update).frame, 1u);
  EXPECT_EQ(c.trace(scene, random_rays(100, 1), TraceMode::kClosest, 1).frame(), 1u);
  c.close();
  stopper.join();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 30.0);
}

// A second request with no grace (a second signal) ends the drain at once: the
// client still connected gets the reply to every request the server read, then the
// close. Which requests were read is the server's business, so the test makes the
// first one certain (it waits until its rays are counted) and lets the second race
// the stop: the contract (server/README.md, "Stopping and draining") gives it a
// reply or ShuttingDown if it was read, and nothing if it was not.
TEST(Shutdown, ASecondRequestCutsTheDrainShort) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const auto scene = c.create_scene(test_scene(8, 12)).scene_id;
  std::jthread stopper([&] {
    server.server().request_stop(60);
    server.server().stop();
  });
  for (int i = 0; i < 500 && server.server().accepting(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_FALSE(server.server().accepting());
  const uint64_t rays_before = server.server().stats().rays_traced;
  const uint64_t served = c.send_trace(scene, random_rays(100, 2));
  for (int i = 0; i < 1000 && server.server().stats().rays_traced < rays_before + 100; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(server.server().stats().rays_traced, rays_before + 100)
      << "the drain did not serve the open connection";
  const uint64_t racing = c.send_trace(scene, random_rays(50, 3));
  const auto t0 = Clock::now();
  server.server().request_stop(0);
  auto reply = c.read_reply();
  EXPECT_EQ(reply.request_id, served);
  EXPECT_EQ(reply.get<client::Hits>().size(), 100u);
  try {
    reply = c.read_reply();
    EXPECT_EQ(reply.request_id, racing);
    if (reply.is_error()) {
      EXPECT_EQ(std::get<client::ErrorReply>(reply.body).code, uint32_t(ErrorCode::ShuttingDown));
    } else {
      EXPECT_EQ(reply.get<client::Hits>().size(), 50u);
    }
    EXPECT_THROW(c.read_reply(), client::ConnectionError);
  } catch (const client::ConnectionError&) {
    // Not read before the stop: no reply, only the close.
  }
  stopper.join();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 10.0);
}

}  // namespace
}  // namespace pathkd::test

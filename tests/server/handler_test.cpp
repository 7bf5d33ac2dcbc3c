// The request handler with bytes in and replies out: no sockets.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>

#include "pathkd/client/replies.hpp"
#include "pathkd/client/requests.hpp"
#include "request_handler.hpp"
#include "test_support.hpp"

namespace pathkd::server {
namespace {

using client::decode_reply;
using client::Reply;

// Collects the handler's replies as decoded values.
class Harness {
 public:
  explicit Harness(ServerConfig config = test::test_config())
      : context_(test::engine(), config),
        handler_(std::make_shared<RequestHandler>(
            context_, "harness", [this](ReplyBuffer reply, bool close_after) {
              std::lock_guard lock(mutex_);
              replies_.emplace_back(std::move(reply), close_after);
              arrived_.notify_all();
            })) {}
  ~Harness() {
    handler_->shutdown();
    context_.builds.stop();
    context_.traces.stop();
  }

  void send(const flatbuffers::DetachedBuffer& request) {
    wire::FrameDecoder decoder;
    std::vector<wire::MessageBuffer> out;
    ASSERT_TRUE(decoder.feed({request.data(), request.size()}, out));
    ASSERT_EQ(out.size(), 1u);
    handler_->handle(std::move(out[0]));
  }
  void send_bytes(std::span<const uint8_t> bytes) {
    wire::FrameDecoder decoder(context_.config.limits.max_message_bytes);
    std::vector<wire::MessageBuffer> out;
    if (!decoder.feed(bytes, out)) {
      handler_->handle_bad_prefix(decoder.error(), decoder.refused_length());
    }
    for (auto& m : out) handler_->handle(std::move(m));
  }
  // The next reply; `close_after` gets the handler's close flag.
  Reply next(bool* close_after = nullptr) {
    std::unique_lock lock(mutex_);
    const bool got =
        arrived_.wait_for(lock, std::chrono::seconds(60), [&] { return !replies_.empty(); });
    if (!got) throw std::runtime_error("no reply within 60 s");
    auto [buffer, close] = std::move(replies_.front());
    replies_.pop_front();
    lock.unlock();
    if (close_after) *close_after = close;
    wire::FrameDecoder decoder;
    std::vector<wire::MessageBuffer> out;
    if (!decoder.feed({buffer.data(), buffer.size()}, out) || out.size() != 1) {
      throw std::runtime_error("reply is not one frame");
    }
    return decode_reply(std::move(out[0]));
  }
  RequestHandler& handler() { return *handler_; }

 private:
  ServiceContext context_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<std::pair<ReplyBuffer, bool>> replies_;
  std::shared_ptr<RequestHandler> handler_;
};

uint32_t error_code(const Reply& r) {
  return r.is_error() ? std::get<client::ErrorReply>(r.body).code : 0;
}

TEST(Handler, HelloGetsWelcomeWithLimits) {
  Harness h;
  h.send(client::encode_hello(5, "h"));
  Reply r = h.next();
  EXPECT_EQ(r.request_id, 5u);
  const auto& w = r.get<client::Welcome>();
  EXPECT_EQ(w.protocol_version, wire::kProtocolVersion);
  EXPECT_FALSE(w.device.empty());
  EXPECT_EQ(w.limits.max_message_bytes, ServiceLimits{}.max_message_bytes);
  EXPECT_EQ(w.limits.max_rays_per_batch, ServiceLimits{}.max_rays_per_batch);
}

TEST(Handler, RequestBeforeHelloClosesTheConnection) {
  Harness h;
  h.send(client::encode_stats(3));
  bool close = false;
  Reply r = h.next(&close);
  EXPECT_EQ(error_code(r), uint32_t(wire::ErrorCode::HelloRequired));
  EXPECT_EQ(r.request_id, 3u);
  EXPECT_TRUE(close);
  EXPECT_TRUE(h.handler().closing());
}

TEST(Handler, GarbageBodyIsRefusedAndTheConnectionStaysUsable) {
  Harness h;
  h.send(client::encode_hello(1, "h"));
  h.next();
  std::vector<uint8_t> bytes = {16, 0, 0, 0};
  for (int i = 0; i < 16; ++i) bytes.push_back(uint8_t(0xC3 + i));
  h.send_bytes(bytes);
  bool close = true;
  Reply r = h.next(&close);
  EXPECT_EQ(error_code(r), uint32_t(wire::ErrorCode::MalformedMessage));
  EXPECT_EQ(r.request_id, 0u);  // unreadable: nothing of it is trusted
  EXPECT_FALSE(close);
  h.send(client::encode_stats(2));
  EXPECT_NO_THROW(h.next().get<client::StatsReply>());
}

TEST(Handler, OversizePrefixIsRefusedThenClosed) {
  auto config = test::test_config();
  config.limits.max_message_bytes = 1024;
  Harness h(config);
  const std::vector<uint8_t> prefix = {0x01, 0x04, 0, 0};  // 1025
  h.send_bytes(prefix);
  bool close = false;
  Reply r = h.next(&close);
  EXPECT_EQ(error_code(r), uint32_t(wire::ErrorCode::BadFrame));
  EXPECT_EQ(std::get<client::ErrorReply>(r.body).element, 1025);
  EXPECT_TRUE(close);
}

TEST(Handler, ReplyTypesAndUnknownTypesAreNotRequests) {
  Harness h;
  h.send(client::encode_hello(1, "h"));
  h.next();
  {
    flatbuffers::FlatBufferBuilder fbb;
    auto msg = wire::CreateSceneDropped(fbb, 1);
    wire::FinishSizePrefixedEnvelopeBuffer(
        fbb, wire::CreateEnvelope(fbb, 8, wire::Message::SceneDropped, msg.Union()));
    h.send(fbb.Release());
  }
  Reply r = h.next();
  EXPECT_EQ(error_code(r), uint32_t(wire::ErrorCode::UnknownMessage));
  EXPECT_EQ(r.request_id, 8u);
  {
    // A union type from a newer schema: the verifier lets it through.
    flatbuffers::FlatBufferBuilder fbb;
    auto msg = wire::CreateStats(fbb);
    wire::FinishSizePrefixedEnvelopeBuffer(
        fbb, wire::CreateEnvelope(fbb, 9, wire::Message(200), msg.Union()));
    h.send(fbb.Release());
  }
  r = h.next();
  EXPECT_EQ(error_code(r), uint32_t(wire::ErrorCode::UnknownMessage));
  EXPECT_EQ(std::get<client::ErrorReply>(r.body).element, 200);
}

TEST(Handler, PipelinedRepliesComeBackInRequestOrder) {
  Harness h;
  h.send(client::encode_hello(1, "h"));
  auto meshes = test::test_scene(8, 12);
  h.send(client::encode_create_scene(2, meshes));
  h.send(client::encode_stats(3));  // answered at once, but queued behind the build
  const auto rays = test::random_rays(256, 4);
  // Scene ids are server-wide; this handler's context is fresh, so 1.
  h.send(client::encode_trace(4, 1, rays));
  const auto sphere = test::ripple(meshes[0], 1);
  client::FrameUpdate update;
  update.positions.push_back({0, sphere});
  h.send(client::encode_update_frame(5, 1, 1, update));
  h.send(client::encode_trace(6, 1, rays, TraceMode::kAny, 1));
  EXPECT_EQ(h.next().request_id, 1u);
  Reply created = h.next();
  ASSERT_EQ(created.request_id, 2u);
  EXPECT_EQ(created.get<client::SceneCreated>().scene_id, 1u);
  EXPECT_EQ(h.next().request_id, 3u);
  Reply hits = h.next();
  ASSERT_EQ(hits.request_id, 4u);
  EXPECT_EQ(hits.get<client::Hits>().frame(), 0u);
  EXPECT_EQ(hits.get<client::Hits>().size(), rays.size());
  Reply built = h.next();
  ASSERT_EQ(built.request_id, 5u);
  EXPECT_EQ(built.get<client::FrameBuilt>().frame, 1u);
  Reply any = h.next();
  ASSERT_EQ(any.request_id, 6u);
  EXPECT_EQ(any.get<client::Hits>().frame(), 1u);
  EXPECT_EQ(any.get<client::Hits>().occluded().size(), rays.size());
  EXPECT_EQ(h.handler().unanswered(), 0u);
}

}  // namespace
}  // namespace pathkd::server

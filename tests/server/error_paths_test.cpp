// Every refusal of bad input and over-limit requests over a real socket (the
// Errors table of proto/README.md): the Error's code and element, the
// connection still usable (or closed where the protocol says), and the scene
// still serving its previous frame.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pathkd/wire/envelope.hpp"
#include "test_support.hpp"

namespace pathkd::test {
namespace {

using client::ErrorReply;
using client::FrameUpdate;
using client::ServerError;
using wire::ErrorCode;

// Whether the server closed the connection (reading gives EOF).
bool closed_by_server(client::Connection& c) {
  try {
    c.read_reply();
  } catch (const client::ConnectionError&) {
    return true;
  }
  return false;
}

class ErrorPaths : public ServedSceneTest {
 protected:
  std::vector<MeshData> meshes() const override { return test_scene(8, 12); }
};

TEST_F(ErrorPaths, PositionsCountMismatch) {
  std::vector<float> short_positions(meshes_[0].positions.begin(), meshes_[0].positions.end() - 3);
  FrameUpdate update;
  update.positions.push_back({0, short_positions});
  const auto e =
      expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 0);  // the mesh
  expect_first_frame_serves();
  // The refused frame number was not consumed.
  update.positions[0].positions = meshes_[0].positions;
  EXPECT_EQ(conn_.update_frame(scene_, 1, update).frame, 1u);
}

TEST_F(ErrorPaths, NaNAndInfPositions) {
  auto bad = meshes_[0].positions;
  bad[3 * 17 + 1] = std::numeric_limits<float>::quiet_NaN();
  FrameUpdate update;
  update.positions.push_back({0, bad});
  auto e = expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 17);  // the vertex
  bad[3 * 17 + 1] = 0;
  bad[3 * 5] = std::numeric_limits<float>::infinity();
  e = expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 5);
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, MeshIndexOutOfRangeAndNamedTwice) {
  FrameUpdate update;
  update.positions.push_back({7, meshes_[0].positions});
  auto e = expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 7);
  update.positions = {{0, meshes_[0].positions}, {0, meshes_[0].positions}};
  expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  update.positions.clear();
  update.transforms.push_back({2, kIdentityTransform});
  expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, NaNTransform) {
  FrameUpdate update;
  Transform t = kIdentityTransform;
  t[7] = std::numeric_limits<float>::quiet_NaN();
  update.transforms.push_back({1, t});
  auto e = expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 7);  // the transform's entry, as CreateScene reports it
  EXPECT_NE(e.server_message().find("mesh 1"), std::string::npos) << e.what();
  auto meshes = meshes_;
  meshes[1].transform = t;
  e = expect_error([&] { conn_.create_scene(meshes); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 7);
  EXPECT_NE(e.server_message().find("mesh 1"), std::string::npos) << e.what();
  expect_first_frame_serves();
}

// Finite coordinates beyond +-1e18 are refused before the update is accepted: the frame
// number stays free and the meshes named before the bad one are not changed.
TEST_F(ErrorPaths, CoordinatesBeyondRange) {
  auto moved = meshes_[0].positions;
  for (size_t i = 2; i < moved.size(); i += 3) moved[i] += 0.25f;
  auto far = meshes_[1].positions;
  far[3 * 4 + 2] = 2e18f;
  FrameUpdate update;
  update.positions = {{0, moved}, {1, far}};
  auto e = expect_error([&] { conn_.update_frame(scene_, 1, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 4);  // the vertex
  EXPECT_NE(e.server_message().find("mesh 1"), std::string::npos) << e.what();
  expect_first_frame_serves();
  // Frame 1 is still free, and building it without mesh 0 keeps mesh 0 where it was.
  FrameUpdate same;
  same.transforms.push_back({1, kIdentityTransform});
  EXPECT_EQ(conn_.update_frame(scene_, 1, same).frame, 1u);
  expect_same_hits(baseline_.hits(), conn_.trace(scene_, rays_).hits());

  auto meshes = meshes_;
  meshes[0].positions[3 * 2] = -3e18f;
  e = expect_error([&] { conn_.create_scene(meshes); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 2);
}

TEST_F(ErrorPaths, TransformOfWrongSize) {
  flatbuffers::FlatBufferBuilder fbb;
  const float eleven[11] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  auto t = wire::CreateMeshTransform(fbb, 1, fbb.CreateVector(eleven, 11));
  auto msg = wire::CreateUpdateFrame(fbb, scene_, 1, 0, fbb.CreateVector(&t, 1));
  wire::FinishSizePrefixedEnvelopeBuffer(
      fbb, wire::CreateEnvelope(fbb, 77, wire::Message::UpdateFrame, msg.Union()));
  conn_.send_raw({fbb.GetBufferPointer(), fbb.GetSize()});
  auto reply = conn_.read_reply();
  EXPECT_EQ(reply.request_id, 77u);
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::InvalidArgument));
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, FrameNumbersMustIncrease) {
  FrameUpdate update;
  update.transforms.push_back({1, slide(1)});
  conn_.update_frame(scene_, 5, update);
  auto e = expect_error([&] { conn_.update_frame(scene_, 5, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 5);
  expect_error([&] { conn_.update_frame(scene_, 2, update); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(conn_.update_frame(scene_, 6, update).frame, 6u);
}

TEST_F(ErrorPaths, CreateSceneIndexOutOfRange) {
  auto meshes = meshes_;
  meshes[1].indices[4] = uint32_t(meshes[1].positions.size() / 3);
  const auto e = expect_error([&] { conn_.create_scene(meshes); }, ErrorCode::InvalidArgument);
  EXPECT_NE(e.server_message().find("mesh 1"), std::string::npos) << e.what();
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, CreateSceneNaNAndCountErrors) {
  auto meshes = meshes_;
  meshes[0].positions[10] = std::numeric_limits<float>::quiet_NaN();
  expect_error([&] { conn_.create_scene(meshes); }, ErrorCode::InvalidArgument);
  meshes = meshes_;
  meshes[0].indices.pop_back();  // not a multiple of 3
  auto e = expect_error([&] { conn_.create_scene(meshes); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 0);
  meshes = meshes_;
  meshes[1].positions.pop_back();
  e = expect_error([&] { conn_.create_scene(meshes); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 1);
  expect_error([&] { conn_.create_scene({}); }, ErrorCode::InvalidArgument);
}

TEST_F(ErrorPaths, BadRays) {
  auto rays = rays_;
  rays[9].dir[1] = std::numeric_limits<float>::quiet_NaN();
  auto e = expect_error([&] { conn_.trace(scene_, rays); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 9);
  rays = rays_;
  rays[3].org[0] = -std::numeric_limits<float>::infinity();
  e = expect_error([&] { conn_.trace(scene_, rays); }, ErrorCode::InvalidArgument);
  EXPECT_EQ(e.element(), 3);
  // A float count that is not whole rays.
  flatbuffers::FlatBufferBuilder fbb;
  const std::vector<float> floats(13, 0.5f);
  auto msg = wire::CreateTraceRays(fbb, scene_, fbb.CreateVector(floats));
  wire::FinishSizePrefixedEnvelopeBuffer(
      fbb, wire::CreateEnvelope(fbb, 90, wire::Message::TraceRays, msg.Union()));
  conn_.send_raw({fbb.GetBufferPointer(), fbb.GetSize()});
  auto reply = conn_.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::InvalidArgument));
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, UnknownTraceMode) {
  flatbuffers::FlatBufferBuilder fbb;
  std::vector<float> floats(8, 0.0f);
  floats[6] = 1;
  floats[7] = 10;
  auto msg = wire::CreateTraceRays(fbb, scene_, fbb.CreateVector(floats), wire::TraceMode(7));
  wire::FinishSizePrefixedEnvelopeBuffer(
      fbb, wire::CreateEnvelope(fbb, 91, wire::Message::TraceRays, msg.Union()));
  conn_.send_raw({fbb.GetBufferPointer(), fbb.GetSize()});
  auto reply = conn_.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::InvalidArgument));
}

TEST_F(ErrorPaths, UnknownSceneAndUnreachableFrame) {
  expect_error([&] { conn_.trace(scene_ + 999, rays_); }, ErrorCode::NotFound);
  expect_error([&] { conn_.update_frame(scene_ + 999, 1, {}); }, ErrorCode::NotFound);
  expect_error([&] { conn_.drop_scene(scene_ + 999); }, ErrorCode::NotFound);
  auto e = expect_error([&] { conn_.trace(scene_, rays_, TraceMode::kClosest, 3); },
                        ErrorCode::FrameUnavailable);
  EXPECT_EQ(e.element(), 3);
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, GarbageBodyKeepsTheConnection) {
  std::vector<uint8_t> bytes = {40, 0, 0, 0};
  for (int i = 0; i < 40; ++i) bytes.push_back(uint8_t(i * 37 + 11));
  conn_.send_raw(bytes);
  auto reply = conn_.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::MalformedMessage));
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, UnknownMessageTypeKeepsTheConnection) {
  flatbuffers::FlatBufferBuilder fbb;
  auto msg = wire::CreateWelcomeDirect(fbb, 1, "not", "a request");
  wire::FinishSizePrefixedEnvelopeBuffer(
      fbb, wire::CreateEnvelope(fbb, 31, wire::Message::Welcome, msg.Union()));
  conn_.send_raw({fbb.GetBufferPointer(), fbb.GetSize()});
  auto reply = conn_.read_reply();
  EXPECT_EQ(reply.request_id, 31u);
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::UnknownMessage));
  expect_first_frame_serves();
}

TEST_F(ErrorPaths, OversizePrefixGetsErrorThenClose) {
  const uint8_t prefix[4] = {0xFF, 0xFF, 0xFF, 0x7F};  // 2 GiB - 1, over 256 MiB
  conn_.send_raw(prefix);
  auto reply = conn_.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::BadFrame));
  EXPECT_EQ(std::get<ErrorReply>(reply.body).element, 0x7FFFFFFF);
  EXPECT_TRUE(closed_by_server(conn_));
  // Other connections are unaffected.
  auto other = server_.connect_and_hello();
  EXPECT_NO_THROW(other.stats());
}

TEST_F(ErrorPaths, TinyPrefixGetsErrorThenClose) {
  const uint8_t bytes[7] = {3, 0, 0, 0, 1, 2, 3};
  conn_.send_raw(bytes);
  auto reply = conn_.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::BadFrame));
  EXPECT_TRUE(closed_by_server(conn_));
}

TEST_F(ErrorPaths, SecondHelloIsRefused) {
  expect_error([&] { conn_.hello("again"); }, ErrorCode::InvalidArgument);
  expect_first_frame_serves();
}

TEST(ErrorPathsHello, RequestBeforeHelloCloses) {
  TestServer server(test_config());
  auto c = server.connect();
  expect_error([&] { c.stats(); }, ErrorCode::HelloRequired);
  EXPECT_TRUE(closed_by_server(c));
}

TEST(ErrorPathsHello, ProtocolMismatchCloses) {
  TestServer server(test_config());
  auto c = server.connect();
  auto request = client::encode_hello(1, "future", "", 2);
  c.send_raw({request.data(), request.size()});
  auto reply = c.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::ProtocolMismatch));
  EXPECT_TRUE(closed_by_server(c));
}

TEST(ErrorPathsHello, AuthTokenIsRequiredWhenConfigured) {
  auto config = test_config();
  config.auth_token = "s3cret";
  TestServer server(config);
  {
    auto c = server.connect();
    expect_error([&] { c.hello("nobody"); }, ErrorCode::Unauthorized);
    EXPECT_TRUE(closed_by_server(c));
  }
  {
    auto c = server.connect();
    expect_error([&] { c.hello("guess", "s3creT"); }, ErrorCode::Unauthorized);
    EXPECT_TRUE(closed_by_server(c));
  }
  auto c = server.connect();
  EXPECT_NO_THROW(c.hello("friend", "s3cret"));
  EXPECT_NO_THROW(c.stats());
}

TEST(ErrorPathsLimits, RaysTrianglesMeshesScenesAndMessageBytes) {
  auto config = test_config();
  config.limits.max_rays_per_batch = 100;
  config.limits.max_triangles_per_scene = 500;
  config.limits.max_meshes_per_scene = 2;
  config.limits.max_scenes_per_connection = 2;
  config.limits.max_message_bytes = 64 * 1024;
  TestServer server(config);
  auto c = server.connect_and_hello();
  const auto w = c.stats();
  (void)w;
  auto small = test_scene(6, 8);  // 96 + 128 triangles
  const auto id = c.create_scene(small).scene_id;

  auto e = expect_error([&] { c.trace(id, random_rays(101, 1)); }, ErrorCode::LimitExceeded);
  EXPECT_EQ(e.element(), 100);
  EXPECT_EQ(c.trace(id, random_rays(100, 1)).size(), 100u);

  auto big = test_scene(16, 24);  // 768 + 128 triangles
  expect_error([&] { c.create_scene(big); }, ErrorCode::LimitExceeded);

  auto three = small;
  three.push_back(small[1]);
  e = expect_error([&] { c.create_scene(three); }, ErrorCode::LimitExceeded);
  EXPECT_EQ(e.element(), 2);

  c.create_scene(small);
  e = expect_error([&] { c.create_scene(small); }, ErrorCode::LimitExceeded);
  EXPECT_EQ(e.element(), 2);

  // 3000 rays are 96 KB: over the 64 KiB message limit, refused from the
  // prefix, then the connection closes.
  const auto rays = random_rays(3000, 2);
  auto request = client::encode_trace(500, id, rays);
  c.send_raw({request.data(), request.size()});
  auto reply = c.read_reply();
  ASSERT_TRUE(reply.is_error());
  EXPECT_EQ(std::get<ErrorReply>(reply.body).code, uint32_t(ErrorCode::BadFrame));
  EXPECT_TRUE(closed_by_server(c));
}

}  // namespace
}  // namespace pathkd::test

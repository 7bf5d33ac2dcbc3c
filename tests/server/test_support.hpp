// Shared pieces of the server tests: one engine per process, small
// procedural scenes, seeded rays, and a server running in-process on a port
// the OS picks.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pathkd/client/connection.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/wire/envelope.hpp"
#include "server.hpp"

namespace pathkd::test {

/// The process's engine (made on first use; programs compile once).
Engine& engine();

/// A UV sphere of about 2 * rings * segments triangles.
MeshData make_sphere(float radius, const float center[3], uint32_t rings, uint32_t segments);
/// A flat n x n grid of quads in the y = height plane, side `size`, centred.
MeshData make_grid(float size, float height, uint32_t n);
/// The sphere's positions rippled for frame `frame` (same vertex count).
std::vector<float> ripple(const MeshData& sphere, uint64_t frame);
/// A transform that lifts and slides a mesh for frame `frame`.
Transform slide(uint64_t frame);
/// Seeded random rays from a shell around the origin towards a jittered
/// point near it (most hit a scene of radius ~1 around the origin).
std::vector<Ray> random_rays(uint32_t count, uint32_t seed);
/// The test scene: a sphere (mesh 0, deformed per frame) over a grid (mesh 1, moved rigidly).
std::vector<MeshData> test_scene(uint32_t rings = 24, uint32_t segments = 32);

/// Expects identical hit lists (same triangle, same t, u and v within 1e-6).
void expect_same_hits(std::span<const Hit> expected, std::span<const Hit> actual);

/// A pathkd server on 127.0.0.1 and a free port, stopped on destruction.
class TestServer {
 public:
  explicit TestServer(server::ServerConfig config = {});
  ~TestServer();
  uint16_t port() const { return port_; }
  server::Server& server() { return *server_; }
  /// A new connection (60 s receive timeout, so a broken test fails, not hangs).
  client::Connection connect() const;
  /// A new connection that has said Hello.
  client::Connection connect_and_hello(const std::string& name = "test") const;
  void stop() { server_->stop(); }

 private:
  std::unique_ptr<server::Server> server_;
  uint16_t port_ = 0;
};

/// A default configuration with quiet logs and short timeouts for tests.
server::ServerConfig test_config();

/// Runs `call`, expecting a ServerError with `code`; returns it.
template <class F>
client::ServerError expect_error(F&& call, wire::ErrorCode code) {
  try {
    call();
  } catch (const client::ServerError& e) {
    EXPECT_EQ(e.code(), uint32_t(code)) << e.what();
    return e;
  }
  ADD_FAILURE() << "no ServerError, expected " << wire::EnumNameErrorCode(code);
  return client::ServerError(0, "", 0, -1);
}

/// A server, one connection, a scene made from meshes() and its first frame's hits on seeded
/// rays: the fixture of tests that send a bad request and check the scene still serves.
class ServedSceneTest : public ::testing::Test {
 protected:
  /// The scene's meshes, the count of rays and their seed.
  virtual std::vector<MeshData> meshes() const = 0;
  virtual uint32_t ray_count() const { return 256; }
  virtual uint32_t ray_seed() const { return 21; }
  void SetUp() override;
  /// The scene traces exactly as its first frame did (frame 0, identical hits).
  void expect_first_frame_serves();

  TestServer server_{test_config()};
  client::Connection conn_ = server_.connect_and_hello("served-scene");
  std::vector<MeshData> meshes_;
  uint64_t scene_ = 0;
  std::vector<Ray> rays_;
  client::Hits baseline_;
};

}  // namespace pathkd::test

// pathkd-replay end to end against a real pathkd-server on a port the server
// picks (--listen 127.0.0.1:0, read back from its "listening on" line).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>

#include "gltf_writer.hpp"
#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/procedural.hpp"
#include "pathkd/client/connection.hpp"
#include "pathkd/client/server_process.hpp"
#include "replay_client.hpp"

namespace {

// Runs a command; returns its exit status and stdout.
std::pair<int, std::string> run(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return {-1, ""};
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace

TEST(ReplayEndToEnd, ProceduralTwoClientsWritesTheSummary) {
  const std::string json_path = pathkd::test::temp_path("replay.json");
  const auto [status, out] =
      run(std::string(PATHKD_REPLAY_EXE) + " --spawn-server " + PATHKD_SERVER_EXE +
          " --frames 6 --clients 2 --width 64 --height 48 --rays 1000 --grid 40"
          " --json " +
          json_path);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("frame_latency_ms"), std::string::npos) << out;
  std::ifstream in(json_path);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["clients"], 2);
  EXPECT_EQ(j["rays_per_frame"], 64 * 48 + 1000);
  EXPECT_EQ(j["misordered"], 0);
  EXPECT_EQ(j["error_replies"], 0);
  EXPECT_GT(j["fps"].get<double>(), 0);
  EXPECT_GT(j["build_ms_p50"].get<double>(), 0);
  EXPECT_GE(j["frame_latency_ms_p99"].get<double>(), j["frame_latency_ms_p50"].get<double>());
  EXPECT_GT(j["query_latency_ms_p99"].get<double>(), 0);
  EXPECT_GT(j["rays_per_second"].get<double>(), 0);
  EXPECT_GT(j["hit_fraction"].get<double>(), 0.01);
  EXPECT_EQ(j["deformed_meshes"], 1);
  EXPECT_EQ(j["rigid_meshes"], 4);     // the torus and three props
  EXPECT_EQ(j["static_meshes"], 1);    // the ground
  EXPECT_EQ(j["instance_meshes"], 2);  // the second and third prop, of the first
  // Rebuilt triangles per frame, client 0's, and their mean: never more than the scene.
  ASSERT_EQ(j["rebuilt_triangles"].size(), 6u);
  const uint64_t triangles = j["triangles"];
  for (const auto& t : j["rebuilt_triangles"]) EXPECT_LE(t.get<uint64_t>(), triangles);
  EXPECT_LE(j["rebuilt_triangles_max"].get<uint64_t>(), triangles);
  EXPECT_LE(j["rebuilt_triangles_mean"].get<double>(), double(triangles));
  EXPECT_NE(out.find("rebuilt"), std::string::npos) << out;
}

// With the two-level engine the frames rebuild only the ribbon: the deforming mesh.
TEST(ReplayEndToEnd, ProceduralFramesRebuildOnlyTheDeformingRibbon) {
  const std::string json_path = pathkd::test::temp_path("replay_rebuilt.json");
  const auto [status, out] =
      run(std::string(PATHKD_REPLAY_EXE) + " --spawn-server " + PATHKD_SERVER_EXE +
          " --frames 4 --width 16 --height 16 --grid 20 --json " + json_path);
  ASSERT_EQ(status, 0) << out;
  std::ifstream in(json_path);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["rebuilt_triangles"].size(), 4u);
  for (const auto& t : j["rebuilt_triangles"]) EXPECT_EQ(t.get<uint64_t>(), 2u * 20 * 20);
}

TEST(ReplayEndToEnd, FourClientsPipeliningLoseAndReorderNothing) {
  pathkd::client::ServerProcess server(PATHKD_SERVER_EXE, {"--log-level", "warn"});
  pathkd::anim::ProceduralConfig pc;
  pc.grid = 24;
  const pathkd::anim::Model model = pathkd::anim::make_procedural_model(pc);
  pathkd::replay::ReplayConfig c;
  std::tie(c.host, c.port) = pathkd::client::split_endpoint(server.endpoint());
  c.width = 32;
  c.height = 32;
  c.frames = 25;
  c.pipeline = 3;
  c.animation = 0;
  pathkd::replay::Progress progress;
  std::atomic<bool> stop{false};
  std::vector<std::future<pathkd::replay::ClientResult>> clients;
  for (uint32_t k = 0; k < 4; ++k) {
    clients.push_back(std::async(std::launch::async, [&, k] {
      return pathkd::replay::run_replay_client(model, c, k, progress, stop);
    }));
  }
  for (auto& f : clients) {
    const pathkd::replay::ClientResult r = f.get();
    EXPECT_EQ(r.error, "");
    EXPECT_EQ(r.frames, 25u);
    EXPECT_EQ(r.misordered, 0u);
    EXPECT_EQ(r.frame_ms.size(), 25u);
    EXPECT_EQ(r.rays, 25u * 32 * 32);
  }
  EXPECT_EQ(progress.total_frames, 100u);
}

TEST(ReplayEndToEnd, DeformedPositionsReachTheServer) {
  // The ribbon at mid-clip: no twist, wave weight 1, so z = 0.25 sin(2 pi x / 1.3)
  // cos(pi y / 2) exactly. Rays straight down onto it must hit at 10 - z.
  pathkd::client::ServerProcess server(PATHKD_SERVER_EXE, {"--log-level", "warn"});
  pathkd::anim::ProceduralConfig pc;
  pc.grid = 64;
  const pathkd::anim::Model model = pathkd::anim::make_procedural_model(pc);
  pathkd::anim::Animator a(model, 0u);
  const auto [host, port] = pathkd::client::split_endpoint(server.endpoint());
  pathkd::client::Connection conn(host, port);
  conn.hello("replay-e2e");
  const uint64_t scene = conn.create_scene(a.mesh_data(), 0).scene_id;
  a.evaluate(pc.duration / 2);
  pathkd::client::FrameUpdate update;
  update.positions.push_back({0, a.positions(0)});
  update.transforms.push_back({1, a.transform(1)});
  EXPECT_EQ(conn.update_frame(scene, 1, update).frame, 1u);
  std::vector<pathkd::Ray> rays;
  std::vector<double> expected;
  for (double x : {-1.5, -0.7, 0.0, 0.3, 1.25}) {
    for (double y : {-0.5, 0.0, 0.5}) {
      // Grid vertices only (64 quads over 4 x 2), where the mesh is exact.
      const double gx = std::round((x + 2) / 4 * 64) * 4 / 64 - 2;
      const double gy = std::round((y + 1) / 2 * 64) * 2 / 64 - 1;
      rays.push_back({{float(gx), float(gy), 10.0f}, 0.0f, {0, 0, -1}, INFINITY});
      expected.push_back(10 - 0.25 * std::sin(2 * M_PI * gx / 1.3) * std::cos(M_PI * gy / 2));
    }
  }
  const pathkd::client::Hits hits = conn.trace(scene, rays, pathkd::TraceMode::kClosest, 1);
  EXPECT_GE(hits.frame(), 1u);
  ASSERT_EQ(hits.hits().size(), rays.size());
  for (size_t i = 0; i < rays.size(); ++i) {
    EXPECT_EQ(hits.hits()[i].mesh, 0u) << "ray " << i;
    EXPECT_NEAR(hits.hits()[i].t, expected[i], 1e-4) << "ray " << i;
  }
}

TEST(ReplayEndToEnd, GltfFileReplays) {
  // A generated two-triangle skinned file, so that the test needs no shared data.
  pathkd::test::GltfWriter w;
  const int pos = w.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, "VEC3");
  const int idx = w.add_uints({0, 1, 2, 1, 3, 2}, "SCALAR", 5123);
  const int times = w.add_floats({0, 1}, "SCALAR");
  const int moves = w.add_floats({0, 0, 0, 0, 0, 2}, "VEC3");
  auto& d = w.doc();
  d["meshes"] =
      nlohmann::json::parse(R"([{"primitives":[{"attributes":{"POSITION":)" + std::to_string(pos) +
                            R"(},"indices":)" + std::to_string(idx) + "}]}]");
  d["nodes"] = nlohmann::json::parse(R"([{"mesh":0}])");
  d["scenes"] = nlohmann::json::parse(R"([{"nodes":[0]}])");
  d["animations"] = nlohmann::json::parse(
      R"([{"name":"slide","samplers":[{"input":)" + std::to_string(times) + R"(,"output":)" +
      std::to_string(moves) +
      R"(}],"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}]}])");
  const std::string file = w.write(pathkd::test::temp_path("slide.gltf"));
  const auto [status, out] =
      run(std::string(PATHKD_REPLAY_EXE) + " " + file + " --spawn-server " + PATHKD_SERVER_EXE +
          " --frames 4 --width 16 --height 16 --animation slide");
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("0 deformed, 1 rigid"), std::string::npos) << out;
}

TEST(ReplayEndToEnd, UnreachableServerFailsClearly) {
  const auto [status, out] =
      run(std::string(PATHKD_REPLAY_EXE) + " --server 127.0.0.1:1 --frames 1");
  EXPECT_NE(status, 0);
  EXPECT_NE(out.find("stopped early"), std::string::npos) << out;
}

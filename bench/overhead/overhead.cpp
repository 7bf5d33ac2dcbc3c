// pathkd-server-overhead: the service's cost over in-process engine calls on
// the same frame and rays (the server's targets: at most 10% more for 1M-ray
// batches, at most 1 ms added latency for 1,000-ray batches). Runs the real server
// in-process on a loopback port and a client over TCP; prints figures, asserts
// nothing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "pathkd/client/connection.hpp"
#include "pathkd/stats.hpp"
#include "server.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// A bumpy sphere of 2 * n * 2n triangles: enough depth for real traversal.
pathkd::MeshData bumpy_sphere(uint32_t n) {
  pathkd::MeshData mesh;
  const uint32_t segments = 2 * n;
  for (uint32_t r = 0; r <= n; ++r) {
    const double theta = std::numbers::pi * r / n;
    for (uint32_t s = 0; s <= segments; ++s) {
      const double phi = 2 * std::numbers::pi * s / segments;
      const double k = 1.0 + 0.05 * std::sin(9 * theta) * std::cos(7 * phi);
      mesh.positions.push_back(float(k * std::sin(theta) * std::cos(phi)));
      mesh.positions.push_back(float(k * std::cos(theta)));
      mesh.positions.push_back(float(k * std::sin(theta) * std::sin(phi)));
    }
  }
  for (uint32_t r = 0; r < n; ++r) {
    for (uint32_t s = 0; s < segments; ++s) {
      const uint32_t a = r * (segments + 1) + s, b = a + segments + 1;
      mesh.indices.insert(mesh.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  }
  return mesh;
}

// Primary-like rays from a camera at z = 3 through a square covering the
// sphere; `away` turns them around, so that the engine's work is little more
// than the launch and the copies and what remains is the service's own cost.
std::vector<pathkd::Ray> camera_rays(uint32_t count, uint32_t seed, bool away) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(-1.2f, 1.2f);
  std::vector<pathkd::Ray> rays(count);
  const float dz = away ? 3.0f : -3.0f;
  for (auto& r : rays) {
    r = {{0, 0, 3}, 0, {unit(rng), unit(rng), dz}, std::numeric_limits<float>::infinity()};
  }
  return rays;
}

struct Timing {
  double median = 0, p99 = 0;
};

template <class F>
Timing time_calls(int repeats, F&& call) {
  std::vector<double> ms;
  call();  // warm-up: first-use allocations, page faults
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    call();
    ms.push_back(ms_since(t0));
  }
  return {pathkd::percentile(ms, 50), pathkd::percentile(ms, 99)};
}

}  // namespace

int main(int argc, char** argv) {
  uint32_t resolution = 128;
  uint32_t big_rays = 1u << 20;
  uint32_t small_rays = 1000;
  int big_repeats = 3;
  int small_repeats = 100;
  std::string device;
  CLI::App app{"pathkd-server-overhead: service cost over in-process engine calls"};
  app.add_option("--resolution", resolution, "sphere rings (triangles: 4 * r^2)")
      ->capture_default_str();
  app.add_option("--big-rays", big_rays, "rays of the large batch")->capture_default_str();
  app.add_option("--small-rays", small_rays, "rays of the latency batch")->capture_default_str();
  app.add_option("--big-repeats", big_repeats, "timed large batches")->capture_default_str();
  app.add_option("--small-repeats", small_repeats, "timed small batches")->capture_default_str();
  app.add_option("--device", device, "OpenCL device");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  pathkd::Engine engine(pathkd::EngineOptions{device});
  std::vector<pathkd::MeshData> meshes = {bumpy_sphere(resolution)};
  pathkd::Scene scene(engine, meshes);
  auto frame = scene.build();

  pathkd::server::ServerConfig config;
  config.port = 0;
  pathkd::server::Server server(engine, config);
  const uint16_t port = server.start();
  pathkd::client::Connection client("127.0.0.1", port);
  client.hello("overhead");
  const uint64_t scene_id = client.create_scene(meshes).scene_id;

  std::printf("device: %s\n", engine.device().name.c_str());
  std::printf("scene: %u triangles\n", frame->stats().triangles);

  for (const bool away : {false, true})
    for (const uint32_t n : {big_rays, small_rays}) {
      const auto rays = camera_rays(n, 7, away);
      const int repeats = n == big_rays ? big_repeats : small_repeats;
      std::vector<pathkd::Hit> hits(n);
      const Timing local =
          time_calls(repeats, [&] { frame->trace(rays, pathkd::TraceMode::kClosest, hits); });
      size_t mismatches = 0;
      const Timing remote = time_calls(repeats, [&] {
        const auto reply = client.trace(scene_id, rays);
        if (reply.size() != n) mismatches = n;
      });
      // Same frame, same rays: the hits agree.
      const auto reply = client.trace(scene_id, rays);
      for (uint32_t i = 0; i < n; ++i) {
        mismatches += reply.hits()[i].prim != hits[i].prim || reply.hits()[i].t != hits[i].t;
      }
      std::printf(
          "%8u rays %s, closest: in-process median %.3f ms (p99 %.3f) | via server median %.3f ms "
          "(p99 %.3f) | added %.3f ms = %+.1f%% | %.2f Mrays/s via server | mismatches %zu\n",
          n, away ? "(missing)" : "(camera) ", local.median, local.p99, remote.median, remote.p99,
          remote.median - local.median, 100.0 * (remote.median - local.median) / local.median,
          n / remote.median / 1000.0, mismatches);
    }
  const auto stats = client.stats();
  std::printf("server stats: rays traced %llu, engine trace rate %.2f Mrays/s\n",
              (unsigned long long)stats.rays_traced, stats.rays_per_second / 1e6);
  server.stop();
  return 0;
}

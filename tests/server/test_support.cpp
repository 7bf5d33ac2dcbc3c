#include "test_support.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

namespace pathkd::test {

Engine& engine() {
  static Engine* instance = [] {
    // PATHKD_TEST_LOG=debug shows the server's log lines.
    const char* level = std::getenv("PATHKD_TEST_LOG");
    spdlog::set_level(level ? spdlog::level::from_str(level) : spdlog::level::warn);
    return new Engine();  // lives until exit: frames may outlive any test
  }();
  return *instance;
}

MeshData make_sphere(float radius, const float center[3], uint32_t rings, uint32_t segments) {
  MeshData mesh;
  for (uint32_t r = 0; r <= rings; ++r) {
    const double theta = std::numbers::pi * r / rings;
    for (uint32_t s = 0; s <= segments; ++s) {
      const double phi = 2 * std::numbers::pi * s / segments;
      mesh.positions.push_back(center[0] + radius * float(std::sin(theta) * std::cos(phi)));
      mesh.positions.push_back(center[1] + radius * float(std::cos(theta)));
      mesh.positions.push_back(center[2] + radius * float(std::sin(theta) * std::sin(phi)));
    }
  }
  const uint32_t row = segments + 1;
  for (uint32_t r = 0; r < rings; ++r) {
    for (uint32_t s = 0; s < segments; ++s) {
      const uint32_t a = r * row + s, b = a + row;
      mesh.indices.insert(mesh.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  }
  return mesh;
}

MeshData make_grid(float size, float height, uint32_t n) {
  MeshData mesh;
  for (uint32_t i = 0; i <= n; ++i) {
    for (uint32_t j = 0; j <= n; ++j) {
      mesh.positions.push_back(-size / 2 + size * float(i) / float(n));
      mesh.positions.push_back(height);
      mesh.positions.push_back(-size / 2 + size * float(j) / float(n));
    }
  }
  for (uint32_t i = 0; i < n; ++i) {
    for (uint32_t j = 0; j < n; ++j) {
      const uint32_t a = i * (n + 1) + j, b = a + n + 1;
      mesh.indices.insert(mesh.indices.end(), {a, a + 1, b, a + 1, b + 1, b});
    }
  }
  return mesh;
}

std::vector<float> ripple(const MeshData& sphere, uint64_t frame) {
  std::vector<float> p = sphere.positions;
  const float phase = 0.15f * float(frame);
  for (size_t v = 0; v + 2 < p.size(); v += 3) {
    const float k = 1.0f + 0.08f * std::sin(6.0f * p[v + 1] + phase);
    p[v] *= k;
    p[v + 2] *= k;
  }
  return p;
}

Transform slide(uint64_t frame) {
  Transform t = kIdentityTransform;
  t[3] = 0.05f * float(frame % 7);
  t[7] = -0.01f * float(frame % 5);
  return t;
}

std::vector<Ray> random_rays(uint32_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::vector<Ray> rays(count);
  for (Ray& r : rays) {
    float d[3];
    float len = 0;
    do {
      for (float& x : d) x = unit(rng);
      len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    } while (len < 0.1f || len > 1.0f);
    for (int a = 0; a < 3; ++a) {
      r.org[a] = 4.0f * d[a] / len;
      r.dir[a] = 0.7f * unit(rng) - r.org[a];  // towards a point near the origin
    }
    r.tmin = 0.0f;
    r.tmax = std::numeric_limits<float>::infinity();
  }
  return rays;
}

std::vector<MeshData> test_scene(uint32_t rings, uint32_t segments) {
  const float center[3] = {0, 0.2f, 0};
  std::vector<MeshData> meshes;
  meshes.push_back(make_sphere(1.0f, center, rings, segments));
  meshes.push_back(make_grid(4.0f, -1.0f, 8));
  return meshes;
}

void expect_same_hits(std::span<const Hit> expected, std::span<const Hit> actual) {
  ASSERT_EQ(expected.size(), actual.size());
  size_t bad = 0;
  for (size_t i = 0; i < expected.size() && bad < 10; ++i) {
    const Hit& e = expected[i];
    const Hit& a = actual[i];
    // The same engine built the same positions: the results are identical,
    // not merely close.
    const bool ok = e.prim == a.prim && e.mesh == a.mesh &&
                    ((std::isinf(e.t) && std::isinf(a.t)) ||
                     (e.t == a.t && std::abs(e.u - a.u) <= 1e-6f && std::abs(e.v - a.v) <= 1e-6f));
    if (!ok) {
      ++bad;
      ADD_FAILURE() << "ray " << i << ": expected (t " << e.t << ", mesh " << e.mesh << ", prim "
                    << e.prim << "), got (t " << a.t << ", mesh " << a.mesh << ", prim " << a.prim
                    << ")";
    }
  }
}

server::ServerConfig test_config() {
  server::ServerConfig config;
  config.host = "127.0.0.1";
  config.port = 0;
  config.idle_timeout_s = 60;
  config.write_timeout_s = 30;
  return config;
}

TestServer::TestServer(server::ServerConfig config)
    : server_(std::make_unique<server::Server>(engine(), std::move(config))) {
  port_ = server_->start();
}

TestServer::~TestServer() { server_->stop(); }

client::Connection TestServer::connect() const {
  client::ConnectOptions options;
  options.receive_timeout_ms = 60000;
  return client::Connection("127.0.0.1", port_, options);
}

client::Connection TestServer::connect_and_hello(const std::string& name) const {
  client::Connection c = connect();
  c.hello(name);
  return c;
}

void ServedSceneTest::SetUp() {
  meshes_ = meshes();
  scene_ = conn_.create_scene(meshes_).scene_id;
  rays_ = random_rays(ray_count(), ray_seed());
  baseline_ = conn_.trace(scene_, rays_);
}

void ServedSceneTest::expect_first_frame_serves() {
  const auto hits = conn_.trace(scene_, rays_);
  EXPECT_EQ(hits.frame(), 0u);
  expect_same_hits(baseline_.hits(), hits.hits());
}

}  // namespace pathkd::test

// /metrics (--metrics-listen): Prometheus' text format, the same figures as StatsReply
// (one source), histograms consistent with the counters, the draining gauge.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <map>
#include <sstream>
#include <thread>

#include "test_support.hpp"

namespace pathkd::test {
namespace {

// GET /metrics from 127.0.0.1:port: the body and every sample as name{labels} -> value.
std::map<std::string, double> scrape(uint16_t port, std::string* body = nullptr) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string text;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const std::string get = "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (write(fd, get.data(), get.size()) == ssize_t(get.size())) {
      char buf[4096];
      for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) text.append(buf, size_t(n));
    }
  }
  close(fd);
  if (body) *body = text;
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("pathkd_", 0) != 0) continue;
    const auto space = line.rfind(' ');
    out[line.substr(0, space)] = std::stod(line.substr(space + 1));
  }
  return out;
}

uint16_t port_of(const std::string& endpoint) {
  return uint16_t(std::stoul(endpoint.substr(endpoint.rfind(':') + 1)));
}

TEST(Metrics, SameFiguresAsStatsReply) {
  auto config = test_config();
  config.metrics = true;
  config.limits.max_memory_bytes = 256ull << 20;
  TestServer server(config);
  const uint16_t port = port_of(server.server().metrics_endpoint());
  ASSERT_GT(port, 0);
  auto c = server.connect_and_hello();
  const auto meshes = test_scene(8, 12);
  const auto scene = c.create_scene(meshes).scene_id;
  const auto rays = random_rays(500, 3);
  for (int i = 0; i < 5; ++i) c.trace(scene, rays);
  EXPECT_THROW(c.trace(scene + 1000, rays), client::ServerError);  // NotFound
  const auto stats = c.stats();
  std::string body;
  const auto m = scrape(port, &body);
  EXPECT_NE(body.find("# TYPE pathkd_build_duration_seconds histogram"), std::string::npos) << body;
  EXPECT_EQ(m.at("pathkd_connections_open"), double(stats.connections_open));
  EXPECT_EQ(m.at("pathkd_connections_accepted_total"), double(stats.connections_accepted));
  EXPECT_EQ(m.at("pathkd_scenes_open"), 1);
  EXPECT_EQ(m.at("pathkd_frames_built_total"), double(stats.frames_built));
  EXPECT_EQ(m.at("pathkd_rays_traced_total"), double(stats.rays_traced));
  EXPECT_EQ(m.at("pathkd_rays_traced_total"), 2500);
  EXPECT_EQ(m.at("pathkd_errors_total{code=\"NotFound\"}"), 1);
  EXPECT_EQ(m.at("pathkd_memory_budget_bytes"), double(256ull << 20));
  EXPECT_GT(m.at("pathkd_memory_bytes_in_use"), 0);
  EXPECT_EQ(m.at("pathkd_draining"), 0);
  // Histograms count what the counters count: one build, five traced batches.
  EXPECT_EQ(m.at("pathkd_build_duration_seconds_count"), double(stats.frames_built));
  EXPECT_EQ(m.at("pathkd_trace_duration_seconds_count"), 5);
  EXPECT_EQ(m.at("pathkd_trace_duration_seconds_bucket{le=\"+Inf\"}"), 5);
  EXPECT_NEAR(m.at("pathkd_trace_seconds_total"), stats.trace_ms_total / 1000, 1e-9);
  c.drop_scene(scene);
}

TEST(Metrics, DrainingIsExposedWhileTheServerDrains) {
  auto config = test_config();
  config.metrics = true;
  TestServer server(config);
  const uint16_t port = port_of(server.server().metrics_endpoint());
  auto c = server.connect_and_hello();
  std::jthread stopper([&] {
    server.server().request_stop(60);
    server.server().stop();
  });
  double draining = 0;
  for (int i = 0; i < 200 && draining != 1; ++i) {
    draining = scrape(port)["pathkd_draining"];
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(draining, 1);
  c.close();
}

}  // namespace
}  // namespace pathkd::test

// Several pathkd-servers behind HAProxy on loopback, with deploy/haproxy.cfg as
// shipped (its bind and server lines given this test's ports): the health check's
// bytes against a real server, then 12 replay clients through the balancer with a
// drain in the middle, every reply checked against the same frames traced in this
// process; and the balancer's overhead on a 65,536-ray batch. Skips with a message
// when haproxy is not installed.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "pathkd/anim/procedural.hpp"
#include "pathkd/client/connection.hpp"
#include "pathkd/client/server_process.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/wire/envelope.hpp"
#include "replay_client.hpp"

#ifndef PATHKD_SERVER_EXE
#error "PATHKD_SERVER_EXE, PATHKD_REPLAY_EXE, PATHKD_HAPROXY_CFG and PATHKD_HAPROXY must be defined"
#endif

extern char** environ;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using pathkd::client::ServerProcess;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<uint8_t> from_hex(const std::string& hex) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(uint8_t(std::stoul(hex.substr(i, 2), nullptr, 16)));
  }
  return out;
}

// The argument of the first line of the shipped configuration starting with `directive`.
std::string config_value(const std::string& directive) {
  std::istringstream in(read_file(PATHKD_HAPROXY_CFG));
  std::string line;
  while (std::getline(in, line)) {
    const auto at = line.find_first_not_of(' ');
    if (at != std::string::npos && line.compare(at, directive.size(), directive) == 0) {
      std::string rest = line.substr(at + directive.size());
      rest.erase(0, rest.find_first_not_of(' '));
      return rest;
    }
  }
  return "";
}

// A TCP connection to 127.0.0.1:port: writes `request`, reads what comes back within
// `timeout_ms` (until `want` bytes or the peer closes).
std::vector<uint8_t> exchange(uint16_t port, const std::vector<uint8_t>& request, size_t want,
                              int timeout_ms = 5000) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::vector<uint8_t> got;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      write(fd, request.data(), request.size()) == ssize_t(request.size())) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (got.size() < want && Clock::now() < deadline) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      uint8_t buf[4096];
      const ssize_t n = read(fd, buf, sizeof buf);
      if (n <= 0) break;
      got.insert(got.end(), buf, buf + n);
    }
  }
  close(fd);
  return got;
}

bool contains(const std::vector<uint8_t>& haystack, const std::vector<uint8_t>& needle) {
  return std::search(haystack.begin(), haystack.end(), needle.begin(), needle.end()) !=
         haystack.end();
}

uint16_t free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

uint16_t port_of(const std::string& endpoint) {
  return pathkd::client::split_endpoint(endpoint).second;
}

// GET /metrics: every sample line "name{labels} value" as name{labels} -> value.
std::map<std::string, double> scrape(const std::string& endpoint) {
  const std::string get = "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n";
  const auto bytes =
      exchange(port_of(endpoint), std::vector<uint8_t>(get.begin(), get.end()), size_t(-1));
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  std::map<std::string, double> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("pathkd_", 0) != 0) continue;
    const auto space = line.rfind(' ');
    if (space == std::string::npos) continue;
    out[line.substr(0, space)] = std::stod(line.substr(space + 1));
  }
  return out;
}

// A child process (haproxy, pathkd-replay) with its output in a file.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& log) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    std::vector<std::string> copy = args;
    std::vector<char*> argv;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Child() {
    if (pid_ > 0 && status_ < 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  // Exit status, or -1 after timeout.
  int wait(double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (status_ < 0 && Clock::now() < deadline) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    return status_;
  }
  int stop() {
    if (status_ < 0 && pid_ > 0) kill(pid_, SIGTERM);
    return wait(10);
  }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

fs::path temp_dir() {
  char templ[] = "/tmp/pathkd-deploy-XXXXXX";
  return fs::path(mkdtemp(templ));
}

// The shipped configuration with this test's frontend and backend ports, and an admin
// socket at `socket` to read the servers' check states from.
std::string haproxy_config(uint16_t front, const std::vector<std::string>& backends,
                           const std::string& socket) {
  std::istringstream in(read_file(PATHKD_HAPROXY_CFG));
  std::ostringstream out;
  std::string line;
  bool servers_written = false;
  while (std::getline(in, line)) {
    const auto at = line.find_first_not_of(' ');
    const std::string word =
        at == std::string::npos ? "" : line.substr(at, line.find(' ', at) - at);
    if (word == "global") {
      out << line << "\n    stats socket " << socket << " mode 600 level admin\n";
    } else if (word == "bind") {
      out << "    bind 127.0.0.1:" << front << "\n";
    } else if (word == "server") {
      if (!servers_written) {
        for (size_t i = 0; i < backends.size(); ++i) {
          out << "    server pathkd" << i + 1 << " " << backends[i] << "\n";
        }
        servers_written = true;
      }
    } else {
      out << line << "\n";
    }
  }
  return out.str();
}

// How many servers HAProxy's checks show UP ("show stat" on the admin socket).
int servers_up(const std::string& socket_path) {
  const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", socket_path.c_str());
  std::string text;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const std::string cmd = "show stat\n";
    if (write(fd, cmd.data(), cmd.size()) == ssize_t(cmd.size())) {
      char buf[4096];
      for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) text.append(buf, size_t(n));
    }
  }
  close(fd);
  int up = 0;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("pathkd_servers,pathkd", 0) == 0 && line.find(",UP,") != std::string::npos) {
      ++up;
    }
  }
  return up;
}

bool connects(uint16_t port) {
  const std::string none;
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  close(fd);
  return ok;
}

TEST(HealthCheck, ShippedBytesAreAHelloAndMatchOnlyAWelcome) {
  const auto hello = from_hex(config_value("tcp-check send-binary"));
  const auto welcome_pattern = from_hex(config_value("tcp-check expect binary"));
  ASSERT_FALSE(hello.empty());
  ASSERT_FALSE(welcome_pattern.empty());
  // The bytes sent are one size-prefixed Hello of protocol 1.
  pathkd::wire::FrameDecoder decoder;
  std::vector<pathkd::wire::MessageBuffer> messages;
  ASSERT_TRUE(decoder.feed(hello, messages));
  ASSERT_EQ(messages.size(), 1u);
  const auto* envelope = pathkd::wire::verify_envelope(messages[0]);
  ASSERT_NE(envelope, nullptr);
  ASSERT_EQ(envelope->message_type(), pathkd::wire::Message::Hello);
  EXPECT_EQ(envelope->message_as_Hello()->protocol_version(), pathkd::wire::kProtocolVersion);
  // A real server answers with a Welcome the pattern finds.
  ServerProcess server(PATHKD_SERVER_EXE, {"--log-level", "warn"});
  const auto reply = exchange(port_of(server.endpoint()), hello, 64);
  EXPECT_TRUE(contains(reply, welcome_pattern)) << reply.size() << " bytes";
  // A server that refuses the Hello (no token) answers an Error the pattern does not find.
  const fs::path dir = temp_dir();
  std::ofstream(dir / "token") << "secret\n";
  ServerProcess locked(PATHKD_SERVER_EXE,
                       {"--log-level", "error", "--auth-token-file", (dir / "token").string()});
  const auto refused = exchange(port_of(locked.endpoint()), hello, 64);
  EXPECT_GT(refused.size(), 16u);
  EXPECT_FALSE(contains(refused, welcome_pattern));
  fs::remove_all(dir);
}

struct Fleet {
  std::vector<std::unique_ptr<ServerProcess>> servers;
  std::unique_ptr<Child> haproxy;
  uint16_t front = 0;
  fs::path dir;
  std::string socket;  // HAProxy's admin socket
};

// Servers and HAProxy in front of them, all on ports picked here; waits until HAProxy's
// health checks (the shipped tcp-check) show every server UP.
bool start_fleet(Fleet& f, size_t n) {
  f.dir = temp_dir();
  std::vector<std::string> backends;
  for (size_t i = 0; i < n; ++i) {
    f.servers.push_back(std::make_unique<ServerProcess>(
        PATHKD_SERVER_EXE, std::vector<std::string>{"--log-level", "warn", "--metrics-listen",
                                                    "127.0.0.1:0", "--drain-grace", "60"}));
    backends.push_back(f.servers.back()->endpoint());
  }
  f.front = free_port();
  f.socket = (f.dir / "admin.sock").string();
  std::ofstream(f.dir / "haproxy.cfg") << haproxy_config(f.front, backends, f.socket);
  f.haproxy = std::make_unique<Child>(
      std::vector<std::string>{PATHKD_HAPROXY, "-db", "-f", (f.dir / "haproxy.cfg").string()},
      (f.dir / "haproxy.log").string());
  if (!f.haproxy->started()) return false;
  // Servers start UP; a failing check takes one down after two checks (1 s), so wait
  // for every server to have been checked three times, then read the states.
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < deadline) {
    bool checked = connects(f.front);
    for (auto& s : f.servers) {
      checked &= scrape(s->metrics_endpoint())["pathkd_connections_accepted_total"] >= 3;
    }
    if (checked) return servers_up(f.socket) == int(n);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

// The digest pathkd-replay reports for each client of a paced procedural run, computed
// here: the same scene, frames and rays built and traced in this process.
uint64_t reference_digest(const pathkd::replay::ReplayConfig& config, uint32_t grid) {
  pathkd::anim::ProceduralConfig pc;
  pc.grid = grid;
  const pathkd::anim::Model model = pathkd::anim::make_procedural_model(pc);
  pathkd::anim::Animator animator(
      model, model.animations.empty() ? std::nullopt : std::optional<uint32_t>(0));
  pathkd::Engine engine;
  pathkd::Scene scene(engine, animator.mesh_data());
  const std::vector<pathkd::Ray> rays = pathkd::replay::replay_rays(animator, config, 0);
  uint64_t digest = pathkd::replay::ClientResult::kDigestSeed;
  for (uint64_t f = 1; f <= config.frames; ++f) {
    animator.evaluate(pathkd::replay::paced_time(animator, config, f));
    for (size_t i = 0; i < animator.instance_count(); ++i) {
      if (animator.motion(i) == pathkd::Motion::kRigid) {
        scene.set_transform(uint32_t(i), animator.transform(i));
      } else if (animator.motion(i) == pathkd::Motion::kDeforming) {
        scene.set_positions(uint32_t(i), animator.positions(i));
      }
    }
    const auto hits = scene.build()->trace(rays, pathkd::TraceMode::kClosest);
    digest = pathkd::replay::hits_digest(
        digest, f, {reinterpret_cast<const uint8_t*>(hits.data()), hits.size() * sizeof(hits[0])});
  }
  return digest;
}

std::vector<std::string> replay_args(uint16_t front, uint32_t clients, uint64_t frames, double fps,
                                     uint32_t grid, const fs::path& json) {
  return {PATHKD_REPLAY_EXE,
          "--server",
          "127.0.0.1:" + std::to_string(front),
          "--clients",
          std::to_string(clients),
          "--frames",
          std::to_string(frames),
          "--fps",
          std::to_string(int(fps)),
          "--width",
          "32",
          "--height",
          "32",
          "--grid",
          std::to_string(grid),
          "--json",
          json.string()};
}

TEST(Haproxy, TwelveClientsOverThreeServersAndADrainLoseNothing) {
  if (std::string(PATHKD_HAPROXY).empty()) {
    GTEST_SKIP() << "SKIPPED: haproxy is not installed (./pathkd.sh installs Debian's haproxy)";
  }
  Fleet f;
  ASSERT_TRUE(start_fleet(f, 3)) << "HAProxy did not see three healthy servers; log in "
                                 << f.dir / "haproxy.log";
  constexpr uint32_t kGrid = 24;
  pathkd::replay::ReplayConfig config;
  config.width = config.height = 32;
  config.fps = 10;
  config.frames = 50;
  const uint64_t expected = reference_digest(config, kGrid);

  // 12 clients, 50 frames at 10 fps each: 5 s.
  Child first(replay_args(f.front, 12, config.frames, config.fps, kGrid, f.dir / "first.json"),
              (f.dir / "first.log").string());
  ASSERT_TRUE(first.started());
  // Once every client is connected, the connections are spread by leastconn.
  std::vector<double> open(3, 0);
  const auto spread_deadline = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < spread_deadline) {
    double total = 0;
    for (size_t i = 0; i < 3; ++i) {
      open[i] = scrape(f.servers[i]->metrics_endpoint())["pathkd_scenes_open"];
      total += open[i];
    }
    if (total >= 12) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_GE(open[i], 2) << "server " << i << " holds " << open[i] << " of the 12 scenes";
  }
  // Drain server 0 mid-run: its clients go on to the end (grace 60 s), new ones go
  // elsewhere.
  ServerProcess& drained = *f.servers[0];
  kill(drained.pid(), SIGTERM);
  const auto drained_metrics = drained.metrics_endpoint();
  for (int i = 0; i < 100 && scrape(drained_metrics)["pathkd_draining"] != 1; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double accepted_at_drain = scrape(drained_metrics)["pathkd_connections_accepted_total"];
  Child second(replay_args(f.front, 4, 10, 10, kGrid, f.dir / "second.json"),
               (f.dir / "second.log").string());
  EXPECT_EQ(second.wait(60), 0) << "second replay failed; see " << f.dir / "second.log";
  EXPECT_EQ(scrape(drained_metrics)["pathkd_connections_accepted_total"], accepted_at_drain)
      << "a new connection reached the draining server";
  EXPECT_EQ(first.wait(120), 0) << "first replay failed; see " << f.dir / "first.log";
  // The drained server left by itself, once its clients were done, with status 0.
  const int status = drained.wait_exit(30);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;

  for (const char* name : {"first.json", "second.json"}) {
    const auto summary = nlohmann::json::parse(read_file((f.dir / name).string()));
    EXPECT_EQ(summary["misordered"], 0) << name;
    EXPECT_EQ(summary["error_replies"], 0) << name;
    EXPECT_TRUE(summary["errors"].empty()) << name << ": " << summary["errors"].dump();
    if (std::string(name) == "first.json") {
      ASSERT_EQ(summary["hits_digests"].size(), 12u);
      for (const auto& d : summary["hits_digests"]) {
        EXPECT_EQ(d.get<uint64_t>(), expected) << "a client's hits differ from the reference";
      }
    }
  }
  // HAProxy's hard stop on SIGTERM ends it by the signal.
  EXPECT_EQ(f.haproxy->stop(), 128 + SIGTERM);
  for (size_t i = 1; i < 3; ++i) EXPECT_EQ(WEXITSTATUS(f.servers[i]->stop()), 0);
  fs::remove_all(f.dir);
}

// The balancer's cost on a 65,536-ray batch: direct and through HAProxy, alternating,
// median of 40 each; the same hits both ways. Printed for server/README.md.
TEST(Haproxy, OverheadOnA65536RayBatch) {
  if (std::string(PATHKD_HAPROXY).empty()) {
    GTEST_SKIP() << "SKIPPED: haproxy is not installed (./pathkd.sh installs Debian's haproxy)";
  }
  Fleet f;
  ASSERT_TRUE(start_fleet(f, 1));
  // The scene of ./pathkd.sh run (53,504 triangles), camera rays of its first pose.
  const auto model = pathkd::anim::make_procedural_model({});
  pathkd::anim::Animator animator(model, std::nullopt);
  pathkd::replay::ReplayConfig config;
  config.width = config.height = 256;  // 65,536 rays
  const auto rays = pathkd::replay::replay_rays(animator, config, 0);
  ASSERT_EQ(rays.size(), 65536u);
  auto direct = pathkd::client::Connection::connect(f.servers[0]->endpoint());
  auto balanced = pathkd::client::Connection("127.0.0.1", f.front);
  direct.hello("direct");
  balanced.hello("balanced");
  const auto meshes = animator.mesh_data();
  const auto scene_direct = direct.create_scene(meshes).scene_id;
  const auto scene_balanced = balanced.create_scene(meshes).scene_id;
  std::vector<double> t_direct, t_balanced;
  std::vector<pathkd::Hit> first_direct, first_balanced;
  for (int rep = 0; rep < 41; ++rep) {
    for (int which = 0; which < 2; ++which) {
      auto& c = which ? balanced : direct;
      const auto t0 = Clock::now();
      const auto hits = c.trace(which ? scene_balanced : scene_direct, rays);
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      ASSERT_EQ(hits.size(), rays.size());
      auto& first = which ? first_balanced : first_direct;
      if (rep == 0) first.assign(hits.hits().begin(), hits.hits().end());
      if (rep > 0) (which ? t_balanced : t_direct).push_back(ms);  // the first is a warm-up
    }
  }
  ASSERT_EQ(first_direct.size(), first_balanced.size());
  EXPECT_EQ(std::memcmp(first_direct.data(), first_balanced.data(),
                        first_direct.size() * sizeof(pathkd::Hit)),
            0);
  std::sort(t_direct.begin(), t_direct.end());
  std::sort(t_balanced.begin(), t_balanced.end());
  const double d = t_direct[t_direct.size() / 2], b = t_balanced[t_balanced.size() / 2];
  std::cout << "65,536-ray batch, median of " << t_direct.size() << ": direct " << d
            << " ms, through HAProxy " << b << " ms: " << b - d << " ms more, " << 100 * (b / d - 1)
            << "%\n";
  RecordProperty("direct_ms", std::to_string(d));
  RecordProperty("haproxy_ms", std::to_string(b));
  direct.close();
  balanced.close();
  EXPECT_EQ(f.haproxy->stop(), 128 + SIGTERM);
  fs::remove_all(f.dir);
}

}  // namespace

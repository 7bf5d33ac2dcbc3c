// pathkd-server: the command line around Server.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <asio/ip/address.hpp>

#include "server.hpp"

namespace {

// "HOST:PORT" or "[V6]:PORT".
bool parse_listen(const std::string& text, std::string& host, uint16_t& port) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 == text.size()) return false;
  host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  try {
    size_t used = 0;
    const unsigned long p = std::stoul(text.substr(colon + 1), &used);
    if (used != text.size() - colon - 1 || p > 65535) return false;
    port = uint16_t(p);
  } catch (const std::exception&) {
    return false;
  }
  std::error_code ec;
  asio::ip::make_address(host, ec);
  return !ec;
}

}  // namespace

int main(int argc, char** argv) {
  pathkd::server::ServerConfig config;
  auto& limits = config.limits;
  std::string listen = "127.0.0.1:7878";
  std::string metrics_listen;
  std::string log_level = "info";
  std::string token_file;
  std::string device;

  CLI::App app{"pathkd-server: rebuilds a kd-tree per frame on OpenCL and answers ray queries"};
  app.add_option("--listen", listen, "address:port to listen on (port 0 picks one)")
      ->capture_default_str();
  app.add_option("--max-message-bytes", limits.max_message_bytes,
                 "largest message accepted, checked from the length prefix")
      ->capture_default_str()
      ->check(CLI::Range(pathkd::wire::kMinMessageBytes, pathkd::wire::kMaxMessageBytesCeiling));
  app.add_option("--max-rays", limits.max_rays_per_batch, "rays per TraceRays")
      ->capture_default_str();
  app.add_option("--max-triangles", limits.max_triangles_per_scene, "triangles per scene")
      ->capture_default_str()
      ->check(CLI::Range(1u, pathkd::kMaxTriangles));
  app.add_option("--max-meshes", limits.max_meshes_per_scene, "meshes per scene")
      ->capture_default_str();
  app.add_option("--max-instances", limits.max_instances_per_scene,
                 "instances per scene (meshes with instance_of >= 0; they count as meshes too)")
      ->capture_default_str()
      ->check(CLI::Range(0u, pathkd::kMaxInstances));
  app.add_option("--max-scenes", limits.max_scenes_per_connection, "scenes per connection")
      ->capture_default_str();
  app.add_option("--max-connections", config.max_connections, "connections open at once")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-pipelined", limits.max_pipelined_requests,
                 "unanswered requests before the server stops reading a connection")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--idle-timeout", config.idle_timeout_s,
                 "seconds of silence that close a connection")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--write-timeout", config.write_timeout_s,
                 "seconds a reply write may take before the reader counts as stuck")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-memory-bytes", limits.max_memory_bytes,
                 "memory budget over scenes, queued requests and replies (default: half of "
                 "the machine's memory, or of the OpenCL device's when that is smaller)")
      ->check(CLI::PositiveNumber);
  app.add_option("--drain-grace", config.drain_grace_s,
                 "seconds open connections are served after SIGTERM (listener closed) before "
                 "the server answers what is left and exits")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--metrics-listen", metrics_listen,
                 "address:port serving Prometheus metrics at /metrics (port 0 picks one)");
  app.add_option("--frame-budget-ms", config.frame_budget_ms, "builds slower than this are logged")
      ->capture_default_str();
  app.add_option("--io-threads", config.io_threads, "socket threads")->capture_default_str();
  app.add_option("--build-threads", config.build_threads, "scene build threads")
      ->capture_default_str();
  app.add_option("--trace-threads", config.trace_threads, "trace threads")->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--auth-token-file", token_file, "file holding the token every Hello must present")
      ->check(CLI::ExistingFile);
  app.add_option("--device", device,
                 "OpenCL device: gpu, cpu, P:D or a name substring (default: $PATHKD_DEVICE, "
                 "else the first GPU, else the first CPU)");
  CLI11_PARSE(app, argc, argv);

  spdlog::set_level(spdlog::level::from_str(log_level));
  if (!parse_listen(listen, config.host, config.port)) {
    std::cerr << "pathkd-server: --listen wants ADDRESS:PORT, got '" << listen << "'\n";
    return 2;
  }
  if (!metrics_listen.empty()) {
    if (!parse_listen(metrics_listen, config.metrics_host, config.metrics_port)) {
      std::cerr << "pathkd-server: --metrics-listen wants ADDRESS:PORT, got '" << metrics_listen
                << "'\n";
      return 2;
    }
    config.metrics = true;
  }
  if (!token_file.empty()) {
    std::ifstream in(token_file, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    config.auth_token = text.str();
    while (!config.auth_token.empty() && std::isspace((unsigned char)config.auth_token.back())) {
      config.auth_token.pop_back();
    }
    if (!in || config.auth_token.empty()) {
      std::cerr << "pathkd-server: " << token_file << " holds no token\n";
      return 2;
    }
  }
  if (config.auth_token.empty() && !asio::ip::make_address(config.host).is_loopback()) {
    spdlog::warn(
        "listening on non-loopback {} without --auth-token-file: anyone who can reach "
        "it can use the server",
        config.host);
  }
  config.handle_signals = true;

  try {
    pathkd::Engine engine(pathkd::EngineOptions{device});
    pathkd::server::Server server(engine, config);
    server.start();
    // Scripts and tests read the bound port from this line.
    std::cout << "listening on " << server.endpoint() << std::endl;
    if (config.metrics) std::cout << "metrics on " << server.metrics_endpoint() << std::endl;
    server.wait();
    server.stop();
  } catch (const pathkd::Error& e) {
    spdlog::critical("engine: {} ({})", e.what(), pathkd::error_code_name(e.code()));
    return 1;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
  return 0;
}

// pathkd-replay: plays a glTF 2.0 animation (or the embedded procedural one)
// against pathkd-server over one or more connections and reports frame rate
// and latencies.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <memory>
#include <thread>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/gltf_loader.hpp"
#include "pathkd/anim/procedural.hpp"
#include "pathkd/client/server_process.hpp"
#include "replay_client.hpp"
#include "replay_summary.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

void print_model(const pathkd::anim::Model& m, std::ostream& out) {
  out << m.triangle_count() << " triangles in " << m.instances.size() << " mesh instances\n";
  for (size_t i = 0; i < m.animations.size(); ++i) {
    out << "  animation " << i << " \"" << m.animations[i].name
        << "\": " << m.animations[i].channels.size() << " channels, " << m.animations[i].duration
        << " s\n";
  }
  for (const std::string& w : m.warnings) out << "  note: " << w << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  pathkd::replay::ReplayConfig config;
  std::string file;
  std::string server = "127.0.0.1:7878";
  std::string spawn_server;
  std::vector<std::string> server_args;
  std::string animation;
  std::string json_path;
  uint32_t clients = 1;
  uint32_t grid = 160;
  bool list = false;

  CLI::App app{
      "pathkd-replay: replays a glTF 2.0 animation against pathkd-server (no file: an "
      "embedded procedural animation) and reports fps and latencies"};
  app.add_option("file", file, "glTF 2.0 file (.gltf or .glb); none: the procedural scene");
  app.add_option("--server", server, "server HOST:PORT")->capture_default_str();
  app.add_option("--spawn-server", spawn_server,
                 "start this pathkd-server executable on a free loopback port, replay against "
                 "it, and stop it at the end (overrides --server)");
  app.add_option("--server-arg", server_args, "extra argument for the spawned server (repeatable)")
      ->allow_extra_args(false);
  app.add_option("--width", config.width, "primary rays per frame: width")->capture_default_str();
  app.add_option("--height", config.height, "primary rays per frame: height")
      ->capture_default_str();
  app.add_option("--rays", config.random_rays, "random rays per frame through the scene's bounds")
      ->capture_default_str();
  app.add_option("--fps", config.fps, "frames per second per client; 0: as fast as possible")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--clients", clients, "concurrent connections, each with its own scene")
      ->capture_default_str()
      ->check(CLI::Range(1u, 256u));
  app.add_option("--frames", config.frames, "frames per client (after the first)");
  app.add_option("--seconds", config.seconds, "run time in seconds (default 5 without --frames)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--animation", animation, "clip name or index (default: the first)");
  app.add_option("--pipeline", config.pipeline, "frames in flight when running as fast as possible")
      ->capture_default_str()
      ->check(CLI::Range(1u, 64u));
  app.add_flag("--any-hit", config.any_hit, "trace any-hit (occlusion) instead of closest hit");
  std::string structure = "kd";
  app.add_option("--structure", structure, "what each scene builds: the paper's kd-tree or a BVH")
      ->check(CLI::IsMember({"kd", "bvh"}))
      ->capture_default_str();
  app.add_flag("--refit", config.scene.refit,
               "BVH: refit the previous frame's boxes instead of rebuilding (needs --structure "
               "bvh)");
  app.add_option("--json", json_path, "write the summary to this JSON file");
  app.add_option("--grid", grid, "procedural scene: quads per ribbon side (2 * grid^2 triangles)")
      ->capture_default_str()
      ->check(CLI::Range(1u, 2048u));
  app.add_flag("--list", list, "print the scene's triangles and animations, then exit");
  CLI11_PARSE(app, argc, argv);
  if (config.frames == 0 && config.seconds == 0) config.seconds = 5;
  config.scene.structure = structure == "bvh" ? pathkd::Structure::kBvh : pathkd::Structure::kKd;
  if (config.scene.refit && config.scene.structure != pathkd::Structure::kBvh) {
    std::fprintf(stderr, "pathkd-replay: --refit needs --structure bvh\n");
    return 2;
  }

  pathkd::anim::Model model;
  std::string scene_name = "procedural";
  try {
    if (file.empty()) {
      pathkd::anim::ProceduralConfig pc;
      pc.grid = grid;
      model = pathkd::anim::make_procedural_model(pc);
    } else {
      model = pathkd::anim::load_gltf(file);
      scene_name = std::filesystem::path(file).filename().string();
    }
    if (!animation.empty()) {
      config.animation = pathkd::anim::find_animation(model, animation);
    } else if (!model.animations.empty()) {
      config.animation = 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "pathkd-replay: " << e.what() << "\n";
    return 2;
  }
  if (list) {
    print_model(model, std::cout);
    return 0;
  }
  if (model.instances.empty()) {
    std::cerr << "pathkd-replay: " << scene_name << " has no triangle meshes to replay\n";
    return 2;
  }

  std::unique_ptr<pathkd::client::ServerProcess> spawned;
  try {
    if (!spawn_server.empty()) {
      bool has_log_level = false;
      for (const std::string& a : server_args) has_log_level |= a.rfind("--log-level", 0) == 0;
      if (!has_log_level) server_args.insert(server_args.end(), {"--log-level", "warn"});
      std::cerr << "pathkd-replay: starting " << spawn_server << "\n";
      spawned = std::make_unique<pathkd::client::ServerProcess>(spawn_server, server_args);
      server = spawned->endpoint();
      std::cerr << "pathkd-replay: server listening on " << server << "\n";
    }
    std::tie(config.host, config.port) = pathkd::client::split_endpoint(server);
  } catch (const std::exception& e) {
    std::cerr << "pathkd-replay: " << e.what() << "\n";
    return 2;
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  pathkd::replay::Progress progress;
  std::vector<std::future<pathkd::replay::ClientResult>> running;
  for (uint32_t k = 0; k < clients; ++k) {
    running.push_back(std::async(std::launch::async, [&, k] {
      return pathkd::replay::run_replay_client(model, config, k, progress, g_stop);
    }));
  }
  // Progress: one line a second until every client is done.
  const auto start = std::chrono::steady_clock::now();
  size_t done = 0;
  while (done < running.size()) {
    done = 0;
    for (auto& f : running)
      done += f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
    if (done == running.size()) break;
    std::this_thread::sleep_for(std::chrono::seconds(1));
    std::lock_guard lock(progress.mutex);
    const double t =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double n = static_cast<double>(progress.frames);
    std::fprintf(
        stderr,
        "[%6.1f s] %6.1f fps/client  build %6.2f ms  frame %7.2f ms  query %7.2f ms  rebuilt "
        "%8.0f tri/frame  frames %llu\n",
        t, n / clients, n ? progress.build_ms_sum / n : 0.0, n ? progress.frame_ms_sum / n : 0.0,
        n ? progress.query_ms_sum / n : 0.0, n ? progress.rebuilt_triangles_sum / n : 0.0,
        static_cast<unsigned long long>(progress.total_frames));
    progress.frames = 0;
    progress.build_ms_sum = progress.frame_ms_sum = progress.query_ms_sum = 0;
    progress.rebuilt_triangles_sum = 0;
  }
  std::vector<pathkd::replay::ClientResult> results;
  for (auto& f : running) results.push_back(f.get());

  pathkd::replay::Summary summary = pathkd::replay::summarize(results);
  summary.scene = scene_name;
  summary.animation = config.animation ? model.animations[*config.animation].name : "";
  summary.triangles = model.triangle_count();
  {
    pathkd::anim::Animator probe(model, config.animation);
    for (size_t i = 0; i < probe.instance_count(); ++i) {
      const pathkd::Motion motion = probe.motion(i);
      (motion == pathkd::Motion::kStatic  ? summary.static_meshes
       : motion == pathkd::Motion::kRigid ? summary.rigid_meshes
                                          : summary.deformed_meshes) += 1;
    }
  }
  summary.rays_per_frame = config.width * config.height + config.random_rays;
  pathkd::replay::print_summary(summary, std::cout);
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << pathkd::replay::summary_json(summary).dump(2) << "\n";
    if (!out) {
      std::cerr << "pathkd-replay: cannot write " << json_path << "\n";
      return 1;
    }
  }
  if (spawned) {
    const int status = spawned->stop();
    std::cerr << "pathkd-replay: server stopped (status " << status << ")\n";
  }
  return summary.errors.empty() && summary.misordered == 0 && summary.error_replies == 0 ? 0 : 1;
}

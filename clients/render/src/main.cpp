// pathkd-render: traces a camera view through pathkd-server and writes PNGs
// shaded by normal or depth. Input: a mesh file (OBJ, PLY, OFF), a glTF 2.0
// animation at a time, or (no file) the procedural scene. --frames N writes a
// sequence: N times spread over the clip, or an orbit around a static mesh.
#include <CLI/CLI.hpp>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/camera.hpp"
#include "pathkd/anim/gltf_loader.hpp"
#include "pathkd/anim/procedural.hpp"
#include "pathkd/client/connection.hpp"
#include "pathkd/client/server_process.hpp"
#include "pathkd/mesh_io.hpp"
#include "png_writer.hpp"
#include "shading.hpp"

namespace {

bool is_gltf(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".gltf" || ext == ".glb";
}

// A static mesh file as a one-node model, so that one code path renders all.
pathkd::anim::Model static_model(const std::string& path) {
  pathkd::MeshData data = pathkd::load_mesh(path);
  pathkd::anim::Model model;
  pathkd::anim::Mesh mesh;
  mesh.name = std::filesystem::path(path).filename().string();
  mesh.positions = std::move(data.positions);
  mesh.indices = std::move(data.indices);
  model.meshes.push_back(std::move(mesh));
  pathkd::anim::Node node;
  node.mesh = 0;
  model.nodes.push_back(node);
  model.roots = {0};
  pathkd::anim::finalize_model(model);
  return model;
}

// World-space positions of every instance, for the shading normals.
pathkd::render::ShadingScene shading_scene(const pathkd::anim::Animator& a) {
  pathkd::render::ShadingScene s;
  for (size_t i = 0; i < a.instance_count(); ++i) {
    const auto p = a.positions(i);
    std::vector<float> world(p.begin(), p.end());
    if (a.rigid(i)) {
      const pathkd::Transform& m = a.transform(i);
      for (size_t v = 0; v + 2 < world.size(); v += 3) {
        const float x = p[v], y = p[v + 1], z = p[v + 2];
        world[v] = m[0] * x + m[1] * y + m[2] * z + m[3];
        world[v + 1] = m[4] * x + m[5] * y + m[6] * z + m[7];
        world[v + 2] = m[8] * x + m[9] * y + m[10] * z + m[11];
      }
    }
    s.positions.push_back(std::move(world));
    s.indices.push_back(a.indices(i));
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string file, out = "pathkd-render.png", server = "127.0.0.1:7878", spawn_server;
  std::vector<std::string> server_args;
  std::string shade_name = "normal", animation;
  uint32_t width = 512, height = 512, frames = 1;
  double time = -1, fov = 40;
  std::vector<double> view = {0.4, 0.3, 1.0};

  CLI::App app{"pathkd-render: traces a camera view through pathkd-server and writes PNG images"};
  app.add_option("file", file,
                 "mesh file (OBJ, PLY, OFF, optionally .gz) or glTF 2.0 (.gltf, "
                 ".glb); none: the procedural scene");
  app.add_option("--out,-o", out, "PNG file; with --frames N, NAME_0000.png ...")
      ->capture_default_str();
  app.add_option("--server", server, "server HOST:PORT")->capture_default_str();
  app.add_option("--spawn-server", spawn_server,
                 "start this pathkd-server on a free loopback port for the run");
  app.add_option("--server-arg", server_args, "extra argument for the spawned server (repeatable)");
  app.add_option("--width", width, "image width")
      ->capture_default_str()
      ->check(CLI::Range(1u, 8192u));
  app.add_option("--height", height, "image height")
      ->capture_default_str()
      ->check(CLI::Range(1u, 8192u));
  app.add_option("--shade", shade_name, "normal or depth")
      ->capture_default_str()
      ->check(CLI::IsMember({"normal", "depth"}));
  app.add_option("--time", time, "animation time in seconds (default: mid-clip)");
  app.add_option("--animation", animation, "clip name or index (default: the first)");
  app.add_option("--frames", frames,
                 "images: times spread over the clip, or an orbit of a static mesh")
      ->capture_default_str()
      ->check(CLI::Range(1u, 100000u));
  app.add_option("--view", view, "direction from the scene's center to the camera")
      ->expected(3)
      ->capture_default_str();
  app.add_option("--fov", fov, "vertical field of view, degrees")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 170.0));
  CLI11_PARSE(app, argc, argv);
  const pathkd::render::Shade shade =
      shade_name == "depth" ? pathkd::render::Shade::kDepth : pathkd::render::Shade::kNormal;

  try {
    pathkd::anim::Model model = file.empty()    ? pathkd::anim::make_procedural_model()
                                : is_gltf(file) ? pathkd::anim::load_gltf(file)
                                                : static_model(file);
    if (model.instances.empty()) throw std::runtime_error(file + " has no triangle meshes");
    std::optional<uint32_t> clip;
    if (!animation.empty())
      clip = pathkd::anim::find_animation(model, animation);
    else if (!model.animations.empty())
      clip = 0;
    pathkd::anim::Animator animator(model, clip);
    const double duration = animator.duration();
    const double t0 = time >= 0 ? time : duration / 2;

    std::unique_ptr<pathkd::client::ServerProcess> spawned;
    if (!spawn_server.empty()) {
      bool has_log_level = false;
      for (const std::string& a : server_args) has_log_level |= a.rfind("--log-level", 0) == 0;
      if (!has_log_level) server_args.insert(server_args.end(), {"--log-level", "warn"});
      spawned = std::make_unique<pathkd::client::ServerProcess>(spawn_server, server_args);
      server = spawned->endpoint();
    }
    const auto [host, port] = pathkd::client::split_endpoint(server);
    pathkd::client::Connection conn(host, port);
    const uint32_t max_instances = conn.hello("pathkd-render").limits.max_instances_per_scene;
    const bool instances = max_instances > 0;

    // The camera frames the first image's pose, and stays (a sequence does not jitter).
    animator.evaluate(t0);
    const pathkd::anim::Bounds bounds = animator.bounds();
    uint64_t scene = 0;
    for (uint32_t k = 0; k < frames; ++k) {
      const bool animated = duration > 0;
      const double t = animated ? std::fmod(t0 + duration * k / frames, duration) : t0;
      animator.evaluate(t);
      if (k == 0) {
        // Repeated rigid drawings of a mesh as instances, when the server takes them.
        std::vector<pathkd::MeshData> meshes = animator.mesh_data(instances);
        size_t count = 0;
        for (const auto& m : meshes) count += m.instance_of != pathkd::kNotInstance;
        if (count > max_instances) meshes = animator.mesh_data(false);
        scene = conn.create_scene(meshes, 0).scene_id;
      } else if (animated) {
        pathkd::client::FrameUpdate update;
        // Static meshes never change (and the server refuses an update of one).
        for (size_t i = 0; i < animator.instance_count(); ++i) {
          if (animator.motion(i) == pathkd::Motion::kRigid)
            update.transforms.push_back({uint32_t(i), animator.transform(i)});
          else if (animator.motion(i) == pathkd::Motion::kDeforming)
            update.positions.push_back({uint32_t(i), animator.positions(i)});
        }
        conn.update_frame(scene, k, update);
      }
      // A static mesh orbits: the view direction turns about y.
      const double a = animated ? 0.0 : 2 * std::numbers::pi * k / frames;
      const pathkd::anim::Vec3 dir{view[0] * std::cos(a) + view[2] * std::sin(a), view[1],
                                   -view[0] * std::sin(a) + view[2] * std::cos(a)};
      const auto rays =
          pathkd::anim::primary_rays(pathkd::anim::frame_bounds(bounds, dir, fov), width, height);
      const pathkd::client::Hits hits =
          conn.trace(scene, rays, pathkd::TraceMode::kClosest, animated ? k : 0);
      const auto rgb = pathkd::render::shade(shading_scene(animator), rays, hits.hits(), shade);
      const std::string path = frames > 1 ? pathkd::render::sequence_path(out, k) : out;
      pathkd::render::write_png(path, width, height, rgb);
      size_t hit = 0;
      for (const pathkd::Hit& h : hits.hits()) hit += h.prim != pathkd::kInvalidId;
      std::cerr << "pathkd-render: " << path << " (t = " << t << " s, frame " << hits.frame()
                << ", " << hit << " of " << rays.size() << " rays hit)\n";
    }
    conn.drop_scene(scene);
  } catch (const std::exception& e) {
    std::cerr << "pathkd-render: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

#include "warmup.hpp"

#include <chrono>

#include "pathkd_runner.hpp"
#include "synthetic.hpp"

namespace pathkd::bench {

unsigned warm_up(EmbreeDevice& embree, const EmbreeConfig& embree_config, Engine* engine,
                 double seconds, const std::function<void(const std::string&)>& log) {
  if (seconds <= 0) return 0;
  log("warming up: " + std::to_string(seconds) +
      " s of untimed rebuilds (Embree LOW, pathkd kd and BVH) before the first scene");
  const TriangleMesh mesh = make_bumpy_torus(320, 320);  // 204,800 triangles
  EmbreeRunner embree_runner(embree, mesh, embree_config);
  embree_runner.build_cold();
  std::unique_ptr<PathkdRunner> kd, bvh;
  if (engine) {
    BuildConfig bvh_config;
    bvh_config.structure = Structure::kBvh;
    kd = std::make_unique<PathkdRunner>(*engine, mesh, BuildConfig{});
    bvh = std::make_unique<PathkdRunner>(*engine, mesh, bvh_config);
    kd->build_cold();
    bvh->build_cold();
  }
  const auto start = std::chrono::steady_clock::now();
  unsigned builds = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() <
         seconds) {
    embree_runner.rebuild(mesh.positions);
    ++builds;
    if (kd) {
      kd->rebuild(mesh.positions);
      bvh->rebuild(mesh.positions);
      builds += 2;
    }
  }
  return builds;
}

}  // namespace pathkd::bench

#include "warmup.hpp"

#include <chrono>
#include <memory>
#include <vector>

#include "pathkd_runner.hpp"
#include "synthetic.hpp"

namespace pathkd::bench {

unsigned warm_up(EmbreeDevice& embree, const EmbreeConfig& embree_config, Engine* engine,
                 std::span<const BuildConfig> configs, double seconds,
                 const std::function<void(const std::string&)>& log) {
  if (seconds <= 0) return 0;
  log("warming up: " + std::to_string(seconds) +
      " s of untimed rebuilds (Embree LOW, pathkd kd and BVH) before the first scene");
  const TriangleMesh mesh = make_bumpy_torus(320, 320);  // 204,800 triangles
  EmbreeRunner embree_runner(embree, mesh, embree_config);
  embree_runner.build_cold();
  std::vector<std::unique_ptr<PathkdRunner>> pathkd;
  if (engine) {
    for (const BuildConfig& config : configs) {
      pathkd.push_back(std::make_unique<PathkdRunner>(*engine, mesh, config));
      pathkd.back()->build_cold();
    }
  }
  const auto start = std::chrono::steady_clock::now();
  unsigned builds = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() <
         seconds) {
    embree_runner.rebuild(mesh.positions);
    ++builds;
    for (auto& runner : pathkd) {
      runner->rebuild(mesh.positions);
      ++builds;
    }
  }
  return builds;
}

}  // namespace pathkd::bench

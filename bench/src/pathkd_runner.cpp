#include "pathkd_runner.hpp"

namespace pathkd::bench {

std::string config_name(const BuildConfig& config) {
  const std::string bits = "bits" + std::to_string(config.max_code_bits);
  const std::string tail = "-leaf" + std::to_string(leaf_size_of(config)) + "-radix" +
                           std::to_string(config.radix_bits) + "-pk" +
                           std::to_string(config.rays_per_work_item) +
                           (config.ray_order == RayOrder::kAsGiven  ? "-given"
                            : config.ray_order == RayOrder::kSorted ? "-sorted"
                                                                    : "");
  if (config.structure == Structure::kBvh) {
    return std::string("bvh") + (config.refit ? "-refit-" : "-") + bits + tail;
  }
  return "kd-" + bits + "-lpt" + std::to_string(config.max_leaves_per_triangle) + tail;
}

PathkdRunner::PathkdRunner(Engine& engine, const TriangleMesh& mesh, BuildConfig config)
    : engine_(engine), mesh_(mesh), config_(config) {}

PathkdRunner::~PathkdRunner() = default;

nlohmann::json PathkdRunner::params() const {
  return {{"max_code_bits", config_.max_code_bits},
          {"max_leaves_per_triangle", config_.max_leaves_per_triangle},
          {"max_leaf_size", leaf_size_of(config_)},
          {"radix_bits", config_.radix_bits}};
}

void PathkdRunner::build_cold() {
  MeshData data;
  data.positions = mesh_.positions;
  data.indices = mesh_.indices;
  std::vector<MeshData> meshes;
  meshes.push_back(std::move(data));
  scene_ = std::make_unique<Scene>(engine_, std::move(meshes), config_);
  frame_ = scene_->build();
}

void PathkdRunner::rebuild(std::span<const float> positions) {
  scene_->set_positions(0, positions);
  // The previous frame stays alive during the build, as it does in the server.
  frame_ = scene_->build();
}

void PathkdRunner::trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) {
  frame_->trace(rays, mode, hits);
}

nlohmann::json PathkdRunner::tree_stats() const {
  const TreeStats& s = frame_->stats();
  return {{"tree_bytes", s.tree_bytes},
          {"triangle_bytes", s.triangle_bytes},
          {"peak_build_bytes", s.peak_build_bytes},
          {"nodes", s.nodes},
          {"leaves", s.leaves},
          {"max_depth", s.max_depth},
          {"references", s.references},
          {"oversized", s.oversized},
          {"refs_per_triangle", s.refs_per_triangle()},
          {"code_bits", {s.code_bits[0], s.code_bits[1], s.code_bits[2]}},
          {"engine_build_ms", s.build_ms}};
}

}  // namespace pathkd::bench

// pathkd, the system under test: a Scene rebuilt on the OpenCL device after
// each vertex update, traced one batch per call.
#pragma once

#include <memory>
#include <string>

#include "mesh.hpp"
#include "pathkd/engine.hpp"
#include "runner.hpp"

namespace pathkd::bench {

/// Name of a build configuration, e.g. "bits63-lpt16-leaf8-radix8".
std::string config_name(const BuildConfig& config);

/// pathkd over one scene at one BuildConfig.
class PathkdRunner final : public Runner {
 public:
  PathkdRunner(Engine& engine, const TriangleMesh& mesh, BuildConfig config);
  ~PathkdRunner() override;
  std::string system() const override { return "pathkd"; }
  std::string config() const override { return config_name(config_); }
  nlohmann::json params() const override;
  void build_cold() override;
  void rebuild(std::span<const float> positions) override;
  void trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) override;
  nlohmann::json tree_stats() const override;

 private:
  Engine& engine_;
  const TriangleMesh& mesh_;
  BuildConfig config_;
  std::unique_ptr<Scene> scene_;
  std::shared_ptr<const Frame> frame_;
};

}  // namespace pathkd::bench

// The --stats JSON of pathkd-trace: what one run measured, as one object.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pathkd/engine.hpp"
#include "pathkd/mesh_io.hpp"

namespace pathkd::trace {

/// Everything a run measured.
/// Build stage name -> its times, in the order the stages first ran.
class StageTimes {
 public:
  std::vector<double>& operator[](const std::string& name) {
    for (auto& [n, v] : entries_) {
      if (n == name) return v;
    }
    return entries_.emplace_back(name, std::vector<double>{}).second;
  }
  const std::vector<std::pair<std::string, std::vector<double>>>& entries() const {
    return entries_;
  }

 private:
  std::vector<std::pair<std::string, std::vector<double>>> entries_;
};

struct TraceRun {
  std::string mesh_path;
  MeshFileInfo mesh_info;
  uint64_t vertices = 0;
  double load_ms = 0;
  DeviceInfo device;
  TraceMode mode = TraceMode::kClosest;
  std::vector<double> build_ms;  ///< TreeStats::build_ms of each rebuild
  std::vector<double>
      build_call_ms;  ///< wall time of each Scene::build() call, as a caller sees it
  TreeStats tree;     ///< stats of the frame that was traced
  uint64_t rays = 0;
  uint64_t hits = 0;
  double trace_ms = 0;           ///< Frame::trace calls only, file I/O excluded
  uint32_t refitted_frames = 0;  ///< builds that refitted instead of rebuilding (BVH)
  /// Each build stage's times over the builds, in stage order (PATHKD_PROFILE=1 only).
  StageTimes stage_ms;
};

/// The stats object; field names are the documented, stable ones.
nlohmann::ordered_json stats_json(const TraceRun& run);

/// Writes the stats object to `path`; throws Error(kIoError) on failure.
void write_stats(const std::string& path, const nlohmann::ordered_json& stats);

}  // namespace pathkd::trace

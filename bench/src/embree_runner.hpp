// Embree 3, the yardstick: one triangle geometry, rebuilt after each vertex
// update, traced with single rays (rtcIntersect1 / rtcOccluded1) or 16-ray
// packets over the benchmark's threads.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include "mesh.hpp"
#include "runner.hpp"

namespace pathkd::bench {

/// An Embree device with `threads` build threads and a memory monitor.
class EmbreeDevice {
 public:
  explicit EmbreeDevice(unsigned threads);
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDevice handle() const { return device_; }
  /// Bytes Embree holds now / held at most since reset_peak().
  int64_t bytes() const { return bytes_.load(); }
  int64_t peak_bytes() const { return peak_.load(); }
  void reset_peak() { peak_.store(bytes_.load()); }
  /// Throws with Embree's message if the device reported an error.
  void check(const char* call) const;

 private:
  static bool monitor(void* self, ssize_t bytes, bool post);
  RTCDevice device_ = nullptr;
  std::atomic<int64_t> bytes_{0};
  std::atomic<int64_t> peak_{0};
};

/// How an Embree scene is built and traced.
struct EmbreeConfig {
  /// Short name in results, e.g. "LOW+DYNAMIC".
  std::string name = "LOW+DYNAMIC";
  /// Scene and geometry build quality: LOW with DYNAMIC selects the Morton builder.
  RTCBuildQuality quality = RTC_BUILD_QUALITY_LOW;
  /// Scene flags (DYNAMIC, ROBUST).
  RTCSceneFlags flags = RTC_SCENE_FLAG_DYNAMIC;
  /// The geometry's build quality REFIT (the scene's stays `quality`, which
  /// must then be LOW): rebuilds after the cold build refit its BVH.
  bool refit = false;
  /// Trace 16-ray packets (rtcIntersect16 / rtcOccluded16) instead of single rays.
  bool packets16 = false;
  /// Threads tracing rays (std::thread, rays split in chunks).
  unsigned threads = 2;
};

/// Embree over one scene at one configuration.
class EmbreeRunner final : public Runner {
 public:
  EmbreeRunner(EmbreeDevice& device, const TriangleMesh& mesh, EmbreeConfig config);
  ~EmbreeRunner() override;
  std::string system() const override { return "embree"; }
  std::string config() const override { return config_.name; }
  nlohmann::json params() const override;
  void build_cold() override;
  void rebuild(std::span<const float> positions) override;
  void trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) override;
  nlohmann::json tree_stats() const override;

 private:
  void trace_single(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) const;
  void trace_packets(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) const;

  EmbreeDevice& device_;
  const TriangleMesh& mesh_;
  EmbreeConfig config_;
  std::vector<float> vertices_;  // shared with Embree, one float of padding
  RTCScene scene_ = nullptr;
  RTCGeometry geometry_ = nullptr;
  int64_t bytes_before_ = 0;
  int64_t scene_bytes_ = 0;
  int64_t peak_build_bytes_ = 0;
};

}  // namespace pathkd::bench

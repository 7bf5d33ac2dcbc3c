#include "embree_runner.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <stdexcept>

#include "parallel.hpp"

namespace pathkd::bench {
namespace {

/// Rays per chunk handed to a tracing thread (a multiple of 16 for packets).
constexpr size_t kChunk = 4096;

const char* quality_name(RTCBuildQuality q) {
  // In RTCBuildQuality's order: LOW, MEDIUM, HIGH, REFIT.
  static constexpr const char* kNames[] = {"LOW", "MEDIUM", "HIGH", "REFIT"};
  static_assert(RTC_BUILD_QUALITY_HIGH == 2 && RTC_BUILD_QUALITY_REFIT == 3);
  return kNames[std::min(size_t(q), std::size(kNames) - 1)];
}

Hit miss() { return Hit{std::numeric_limits<float>::infinity(), kInvalidId, 0, 0, kInvalidId}; }

}  // namespace

EmbreeDevice::EmbreeDevice(unsigned threads) {
  std::string cfg = "threads=" + std::to_string(threads);
  device_ = rtcNewDevice(cfg.c_str());
  if (!device_) throw std::runtime_error("rtcNewDevice(\"" + cfg + "\") failed");
  rtcSetDeviceMemoryMonitorFunction(device_, &EmbreeDevice::monitor, this);
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

bool EmbreeDevice::monitor(void* self, ssize_t bytes, bool /*post*/) {
  auto* d = static_cast<EmbreeDevice*>(self);
  int64_t now = d->bytes_.fetch_add(bytes) + bytes;
  int64_t peak = d->peak_.load();
  while (now > peak && !d->peak_.compare_exchange_weak(peak, now)) {
  }
  return true;
}

void EmbreeDevice::check(const char* call) const {
  RTCError e = rtcGetDeviceError(device_);
  if (e != RTC_ERROR_NONE)
    throw std::runtime_error(std::string("Embree: ") + call + " failed with error " +
                             std::to_string(int(e)));
}

EmbreeRunner::EmbreeRunner(EmbreeDevice& device, const TriangleMesh& mesh, EmbreeConfig config)
    : device_(device), mesh_(mesh), config_(std::move(config)) {}

EmbreeRunner::~EmbreeRunner() {
  if (geometry_) rtcReleaseGeometry(geometry_);
  if (scene_) rtcReleaseScene(scene_);
}

nlohmann::json EmbreeRunner::params() const {
  return {{"quality", quality_name(config_.quality)},
          {"dynamic", (config_.flags & RTC_SCENE_FLAG_DYNAMIC) != 0},
          {"robust", (config_.flags & RTC_SCENE_FLAG_ROBUST) != 0},
          {"refit", config_.refit},
          {"packets16", config_.packets16},
          {"threads", config_.threads}};
}

void EmbreeRunner::build_cold() {
  bytes_before_ = device_.bytes();
  device_.reset_peak();
  // Embree reads vertices with 16-byte loads: one float of padding.
  vertices_.assign(mesh_.positions.begin(), mesh_.positions.end());
  vertices_.push_back(0.0f);
  scene_ = rtcNewScene(device_.handle());
  rtcSetSceneFlags(scene_, config_.flags);
  rtcSetSceneBuildQuality(scene_, config_.quality);
  geometry_ = rtcNewGeometry(device_.handle(), RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryBuildQuality(geometry_, config_.refit ? RTC_BUILD_QUALITY_REFIT : config_.quality);
  rtcSetSharedGeometryBuffer(geometry_, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                             vertices_.data(), 0, 3 * sizeof(float), mesh_.vertex_count());
  rtcSetSharedGeometryBuffer(geometry_, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                             mesh_.indices.data(), 0, 3 * sizeof(uint32_t), mesh_.triangle_count());
  rtcCommitGeometry(geometry_);
  rtcAttachGeometryByID(scene_, geometry_, 0);
  rtcCommitScene(scene_);
  device_.check("rtcCommitScene");
  scene_bytes_ = device_.bytes() - bytes_before_;
  peak_build_bytes_ = device_.peak_bytes() - bytes_before_;
}

void EmbreeRunner::rebuild(std::span<const float> positions) {
  device_.reset_peak();
  std::memcpy(vertices_.data(), positions.data(), positions.size_bytes());
  rtcUpdateGeometryBuffer(geometry_, RTC_BUFFER_TYPE_VERTEX, 0);
  rtcCommitGeometry(geometry_);
  rtcCommitScene(scene_);
  device_.check("rtcCommitScene");
  scene_bytes_ = device_.bytes() - bytes_before_;
  peak_build_bytes_ = std::max(peak_build_bytes_, device_.peak_bytes() - bytes_before_);
}

void EmbreeRunner::trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) {
  if (config_.packets16)
    trace_packets(rays, mode, hits);
  else
    trace_single(rays, mode, hits);
}

void EmbreeRunner::trace_single(std::span<const Ray> rays, TraceMode mode,
                                std::span<Hit> hits) const {
  parallel_chunks(rays.size(), kChunk, config_.threads, [&](size_t begin, size_t end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (size_t k = begin; k < end; ++k) {
      const Ray& r = rays[k];
      RTCRayHit rh;
      rh.ray.org_x = r.org[0];
      rh.ray.org_y = r.org[1];
      rh.ray.org_z = r.org[2];
      rh.ray.tnear = r.tmin;
      rh.ray.dir_x = r.dir[0];
      rh.ray.dir_y = r.dir[1];
      rh.ray.dir_z = r.dir[2];
      rh.ray.time = 0.0f;
      rh.ray.tfar = r.tmax;
      rh.ray.mask = 0xFFFFFFFFu;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      if (mode == TraceMode::kClosest) {
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene_, &context, &rh);
        hits[k] = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID
                      ? miss()
                      : Hit{rh.ray.tfar, rh.hit.primID, rh.hit.u, rh.hit.v, rh.hit.geomID};
      } else {
        rtcOccluded1(scene_, &context, &rh.ray);
        hits[k] =
            rh.ray.tfar == -std::numeric_limits<float>::infinity() ? Hit{0, 0, 0, 0, 0} : miss();
      }
    }
  });
}

void EmbreeRunner::trace_packets(std::span<const Ray> rays, TraceMode mode,
                                 std::span<Hit> hits) const {
  parallel_chunks(rays.size(), kChunk, config_.threads, [&](size_t begin, size_t end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    // Primary rays come in pixel order, so neighbours in a packet are coherent;
    // Embree's default (incoherent) hint is kept for both batches alike.
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    for (size_t p = begin; p < end; p += 16) {
      size_t n = std::min<size_t>(16, end - p);
      for (size_t i = 0; i < 16; ++i) {
        const Ray& r = rays[p + (i < n ? i : 0)];
        valid[i] = i < n ? -1 : 0;
        rh.ray.org_x[i] = r.org[0];
        rh.ray.org_y[i] = r.org[1];
        rh.ray.org_z[i] = r.org[2];
        rh.ray.tnear[i] = r.tmin;
        rh.ray.dir_x[i] = r.dir[0];
        rh.ray.dir_y[i] = r.dir[1];
        rh.ray.dir_z[i] = r.dir[2];
        rh.ray.time[i] = 0.0f;
        rh.ray.tfar[i] = r.tmax;
        rh.ray.mask[i] = 0xFFFFFFFFu;
        rh.ray.id[i] = 0;
        rh.ray.flags[i] = 0;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      if (mode == TraceMode::kClosest) {
        rtcIntersect16(valid, scene_, &context, &rh);
        for (size_t i = 0; i < n; ++i)
          hits[p + i] = rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID
                            ? miss()
                            : Hit{rh.ray.tfar[i], rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i],
                                  rh.hit.geomID[i]};
      } else {
        rtcOccluded16(valid, scene_, &context, &rh.ray);
        for (size_t i = 0; i < n; ++i)
          hits[p + i] = rh.ray.tfar[i] == -std::numeric_limits<float>::infinity()
                            ? Hit{0, 0, 0, 0, 0}
                            : miss();
      }
    }
  });
}

nlohmann::json EmbreeRunner::tree_stats() const {
  // Embree exposes no node counts; its memory monitor gives the bytes it holds.
  return {{"tree_bytes", scene_bytes_}, {"peak_build_bytes", peak_build_bytes_}};
}

}  // namespace pathkd::bench

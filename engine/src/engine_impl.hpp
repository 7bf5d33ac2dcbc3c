// Private state behind the public Engine and Frame handles.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "buffer_pool.hpp"
#include "cl_include.hpp"
#include "cl_programs.hpp"
#include "device_types.hpp"
#include "pathkd/engine.hpp"

namespace pathkd {

namespace detail {

/// Ray and result buffers for one trace call. Buffers are reused across calls
/// (and frames): allocating a million-ray pair costs more than tracing a
/// small batch.
struct TraceBuffers {
  cl::Buffer rays;
  cl::Buffer results;
  size_t ray_capacity = 0;
};

/// A free list of TraceBuffers, safe for concurrent traces.
class TraceBufferPool {
 public:
  explicit TraceBufferPool(cl::Context context) : context_(std::move(context)) {}
  /// Buffers for at least `rays` rays (32 bytes each in, 20 out).
  TraceBuffers acquire(size_t rays);
  /// Returns buffers for reuse; keeps a few, the largest.
  void release(TraceBuffers buffers);

 private:
  cl::Context context_;
  std::mutex mutex_;
  std::vector<TraceBuffers> free_;
};

}  // namespace detail

struct Engine::Impl {
  cl::Context context;
  cl::Device device;
  DeviceInfo info;
  /// Every scene's builds and every trace go through this one in-order queue
  /// (OpenCL 1.2 queues are safe to use from several threads). On a CPU
  /// device each kernel already uses every core: kernels from two queues run
  /// at once and fight over the cores and caches, so a build overlapping a
  /// trace cost more than the two back to back (a service frame's build took
  /// four times its in-process time). Serialized, it never does.
  cl::CommandQueue queue;
  std::unique_ptr<detail::ProgramCache> programs;
  cl::Program trace_program;
  cl::Program packet8_program, packet16_program;  // trace_bvh_packet.cl at 8 and 16 lanes
  std::unique_ptr<detail::TraceBufferPool> trace_buffers;
  /// The scratch of sorted traces (keys, reordered rays and hits), recycled.
  std::unique_ptr<detail::BufferPool> trace_scratch;

  explicit Impl(const EngineOptions& options);
};

/// A frame's device buffers. Every buffer here belongs to this frame alone,
/// so later builds never touch it (double buffering is the caller's
/// shared_ptr).
namespace detail {
struct TwoLevelFrame;

/// Lets the engine's own parts make frames and read another frame's buffers.
struct FrameAccess {
  static std::shared_ptr<const Frame> make(std::unique_ptr<Frame::Impl> impl);
  static const Frame::Impl& impl(const Frame& frame);
};
}  // namespace detail

struct Frame::Impl {
  Engine::Impl* engine = nullptr;
  TreeStats stats;
  std::vector<std::pair<std::string, double>> stage_ms;  // with PATHKD_PROFILE=1
  Structure structure = Structure::kKd;
  uint32_t rays_per_work_item = 1;  // 8 or 16: ray packets
  RayOrder ray_order = RayOrder::kAuto;
  uint32_t root = 0;        // child reference of the root (kd: binary; BVH: 4-wide)
  uint32_t node_slots = 0;  // binary nodes in the tree
  uint32_t mesh_count = 0;
  detail::DeviceGrid grid{};
  cl::Buffer grid_buffer;
  cl::Buffer nodes;           // DeviceNode[nodes], in order
  cl::Buffer leaf_home;       // uint[leaves + 1], first sorted triangle of each leaf's runs
  cl::Buffer leaf_first;      // uint[leaves + 1]
  cl::Buffer leaf_lo;         // float[3 * leaves], box of each leaf's contents
  cl::Buffer node_lo;         // float[3 * nodes], box of each node's contents (kd-tree)
  cl::Buffer node_hi;         // float[3 * nodes]
  cl::Buffer leaf_hi;         // float[3 * leaves]
  cl::Buffer refs;            // uint[references], sorted triangle positions
  cl::Buffer node_first;      // uint[nodes + 1]: node k's list is node_refs[node_first[k]..)
  cl::Buffer node_refs;       // uint[stats.oversized], sorted triangle positions
  cl::Buffer sorted_tris;     // float[9 * triangles], Morton order
  cl::Buffer sorted_ids;      // uint[triangles], global id of each sorted triangle
  cl::Buffer mesh_tri_first;  // uint[mesh_count + 1]
  cl::Buffer sorted_keys;     // ulong[triangles], only with keep_sorted_keys (engine/inspect)
  cl::Buffer sorted_subs;     // uint[triangles], their sub codes (tree.cl), the same
  // BVH only.
  cl::Buffer wide_nodes;  // Bvh4Node[wide_count]
  uint32_t wide_count = 0;
  // A two-level scene's frame traces these parts instead (two_level_scene.hpp).
  std::shared_ptr<const detail::TwoLevelFrame> two_level;
};

namespace detail {

inline size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

/// Sets the kernel's arguments in order.
template <typename... Args>
void set_args(cl::Kernel& kernel, const Args&... args) {
  cl_uint i = 0;
  (kernel.setArg(i++, args), ...);
}

/// Enqueues `kernel` over `count` work-items in groups of `group` (the kernels
/// ignore the padding items past `count`).
inline void enqueue(cl::CommandQueue& queue, cl::Kernel& kernel, size_t count, size_t group = 64) {
  if (count == 0) return;
  queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(round_up(count, group)),
                             cl::NDRange(group));
}

}  // namespace detail
}  // namespace pathkd

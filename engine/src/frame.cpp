// Frame: tracing a built tree.
#include <algorithm>
#include <string>

#include "engine_impl.hpp"
#include "ray_order.hpp"
#include "two_level_scene.hpp"

namespace pathkd {

namespace detail {

TraceBuffers TraceBufferPool::acquire(size_t rays) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // The smallest free pair that fits.
    auto best = free_.end();
    for (auto it = free_.begin(); it != free_.end(); ++it) {
      if (it->ray_capacity >= rays &&
          (best == free_.end() || it->ray_capacity < best->ray_capacity))
        best = it;
    }
    if (best != free_.end()) {
      TraceBuffers found = std::move(*best);
      free_.erase(best);
      return found;
    }
  }
  // Capacities are powers of two (at least 4096 rays), so batches of similar
  // size share buffers.
  size_t capacity = 4096;
  while (capacity < rays) capacity *= 2;
  TraceBuffers b;
  b.ray_capacity = capacity;
  b.rays = cl::Buffer(context_, CL_MEM_READ_ONLY, capacity * sizeof(Ray));
  // Read and written: a two-level trace's instance kernels continue from the hits before.
  b.results = cl::Buffer(context_, CL_MEM_READ_WRITE, capacity * sizeof(Hit));
  return b;
}

void TraceBufferPool::release(TraceBuffers buffers) {
  constexpr size_t kKept = 4;
  std::lock_guard<std::mutex> lock(mutex_);
  free_.push_back(std::move(buffers));
  if (free_.size() > kKept) {
    auto smallest = std::min_element(free_.begin(), free_.end(), [](const auto& a, const auto& b) {
      return a.ray_capacity < b.ray_capacity;
    });
    free_.erase(smallest);
  }
}

}  // namespace detail

namespace {

/// Traces into `out` (a Hit per ray, or with `bytes` one occlusion byte per
/// ray) through pooled buffers.
void run_trace(const Frame::Impl& f, std::span<const Ray> rays, TraceMode mode, bool bytes,
               void* out, size_t out_bytes) {
  if (rays.size() > 0xFFFFFFFFull / detail::kHitWords) {
    throw Error(ErrorCode::kLimitExceeded, "trace: too many rays in one call");
  }
  if (f.two_level) {
    if (!bytes) return detail::trace_two_level(f, rays, mode, static_cast<Hit*>(out));
    std::vector<Hit> hits(rays.size());
    detail::trace_two_level(f, rays, mode, hits.data());
    auto* occluded = static_cast<uint8_t*>(out);
    for (size_t i = 0; i < hits.size(); ++i) occluded[i] = hits[i].prim != kInvalidId ? 1 : 0;
    return;
  }
  Engine::Impl& engine = *f.engine;
  try {
    // A kernel object per call: setting arguments is not thread-safe on a
    // shared one, and creating one from a built program is cheap.
    const uint32_t count = uint32_t(rays.size());
    cl::CommandQueue& queue = engine.queue;
    // On a device that shares the host's memory (PoCL on the CPU), the kernel
    // reads the caller's rays and writes the caller's results in place: copying
    // 52 MB in and out of pooled buffers was a sixth of a million-ray trace.
    const bool in_place = !engine.info.is_gpu;
    detail::TraceBuffers buffers;
    if (in_place) {
      buffers.rays = cl::Buffer(engine.context, CL_MEM_READ_ONLY | CL_MEM_USE_HOST_PTR,
                                rays.size_bytes(), const_cast<Ray*>(rays.data()));
      buffers.results =
          cl::Buffer(engine.context, CL_MEM_READ_WRITE | CL_MEM_USE_HOST_PTR, out_bytes, out);
    } else {
      buffers = engine.trace_buffers->acquire(rays.size());
      queue.enqueueWriteBuffer(buffers.rays, CL_FALSE, 0, rays.size_bytes(), rays.data());
    }
    // An incoherent batch is traced sorted, its hits written back in order (ray_order.cpp).
    const cl::Buffer* trace_rays = &buffers.rays;
    const cl::Buffer* trace_out = &buffers.results;
    detail::OrderedRays ordered;
    const detail::TracePlan plan = detail::plan_trace(rays, f.ray_order, f.rays_per_work_item);
    const bool reorder = plan.sorted;
    if (reorder) {
      ordered = detail::order_rays(engine, buffers.rays, count, f.grid);
      trace_rays = &ordered.rays;
      trace_out = &ordered.hits;
    }
    const uint32_t any = mode == TraceMode::kAny ? 1u : 0u;
    cl::Kernel kernel;
    size_t work_items = count;
    const uint32_t lanes = plan.lanes;
    const cl::Program& packets = lanes == 16 ? engine.packet16_program : engine.packet8_program;
    if (lanes > 1) work_items = (size_t(count) + lanes - 1) / lanes;
    if (f.structure == Structure::kBvh) {
      kernel = cl::Kernel(lanes > 1 ? packets : engine.trace_program,
                          lanes > 1 ? "trace_bvh_packet" : "trace_bvh");
      detail::set_args(kernel, *trace_rays, count, f.wide_nodes, f.leaf_home, f.sorted_tris,
                       f.sorted_ids, f.root, f.mesh_tri_first, f.mesh_count, f.stats.triangles, any,
                       bytes ? 1u : 0u, *trace_out);
    } else {
      kernel = cl::Kernel(lanes > 1 ? packets : engine.trace_program,
                          lanes > 1 ? "trace_kd_packet" : "trace_kd");
      detail::set_args(kernel, *trace_rays, count, f.nodes, f.node_lo, f.node_hi, f.leaf_home,
                       f.leaf_first, f.leaf_lo, f.leaf_hi, f.refs, f.sorted_tris, f.sorted_ids,
                       f.node_first, f.node_refs, f.root, f.grid_buffer, f.mesh_tri_first,
                       f.mesh_count, f.stats.triangles, any, bytes ? 1u : 0u, *trace_out);
    }
    detail::enqueue(queue, kernel, work_items);
    if (reorder) detail::scatter_ordered_hits(engine, ordered, count, bytes, buffers.results);
    if (in_place) {
      // Mapping a host-pointer buffer makes the results visible in `out`.
      void* mapped = queue.enqueueMapBuffer(buffers.results, CL_TRUE, CL_MAP_READ, 0, out_bytes);
      queue.enqueueUnmapMemObject(buffers.results, mapped);
      queue.finish();
    } else {
      queue.enqueueReadBuffer(buffers.results, CL_TRUE, 0, out_bytes, out);
      engine.trace_buffers->release(std::move(buffers));
    }
  } catch (const cl::Error& e) {
    // A kernel already enqueued may still be reading and writing the caller's
    // memory in place: let it finish before the error leaves.
    if (!engine.info.is_gpu) {
      try {
        engine.queue.finish();
      } catch (const cl::Error&) {
      }
    }
    detail::rethrow_cl_error(e, "tracing " + std::to_string(rays.size()) + " rays");
  }
}

void check_sizes(size_t rays, size_t results, const char* what) {
  if (rays != results) {
    throw Error(ErrorCode::kInvalidArgument, "trace: " + std::to_string(rays) +
                                                 " rays but room for " + std::to_string(results) +
                                                 " " + what);
  }
}

}  // namespace

std::shared_ptr<const Frame> detail::FrameAccess::make(std::unique_ptr<Frame::Impl> impl) {
  return std::shared_ptr<const Frame>(new Frame(std::move(impl)));
}

const Frame::Impl& detail::FrameAccess::impl(const Frame& frame) { return *frame.impl_; }

Frame::Frame(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Frame::~Frame() = default;

const TreeStats& Frame::stats() const { return impl_->stats; }

const std::vector<std::pair<std::string, double>>& Frame::stage_ms() const {
  return impl_->stage_ms;
}

void Frame::trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) const {
  check_sizes(rays.size(), hits.size(), "hits");
  if (rays.empty()) return;
  static_assert(sizeof(Hit) == detail::kHitWords * 4);
  run_trace(*impl_, rays, mode, false, hits.data(), hits.size_bytes());
}

std::vector<Hit> Frame::trace(std::span<const Ray> rays, TraceMode mode) const {
  std::vector<Hit> hits(rays.size());
  trace(rays, mode, hits);
  return hits;
}

void Frame::occluded(std::span<const Ray> rays, std::span<uint8_t> occluded) const {
  check_sizes(rays.size(), occluded.size(), "results");
  if (rays.empty()) return;
  run_trace(*impl_, rays, TraceMode::kAny, true, occluded.data(), occluded.size());
}

}  // namespace pathkd

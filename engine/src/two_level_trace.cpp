// Tracing a two-level frame: the flat parts through their own kernels, then
// each bottom level's instances through trace_instances.cl, every part looking
// only closer than the best hit so far (two_level_scene.hpp).
#include <algorithm>
#include <string>
#include <tuple>
#include <vector>

#include "two_level_scene.hpp"

namespace pathkd::detail {

namespace {

bool is_hit(const Hit& h) { return h.prim != kInvalidId; }

// The order of a flat scene: nearer first, then the smaller (mesh, prim).
bool better(const Hit& a, const Hit& b) {
  if (!is_hit(b)) return true;
  return std::tie(a.t, a.mesh, a.prim) < std::tie(b.t, b.mesh, b.prim);
}

}  // namespace

void trace_two_level(const Frame::Impl& f, std::span<const Ray> rays, TraceMode mode, Hit* hits) {
  const TwoLevelFrame& parts = *f.two_level;
  const size_t n = rays.size();
  std::fill(hits, hits + n, Hit{INFINITY, kInvalidId, 0.0f, 0.0f, kInvalidId});
  std::vector<Ray> narrowed;
  std::vector<Hit> part_hits(n);
  for (size_t p = 0; p < parts.flats.size(); ++p) {
    const TwoLevelFrame::Flat& flat = parts.flats[p];
    std::span<const Ray> in = rays;
    if (p > 0) {
      // Only closer than the hit so far (a tie is still found: the window is closed); in
      // any-hit mode a ray that hit is done.
      narrowed.assign(rays.begin(), rays.end());
      for (size_t i = 0; i < n; ++i) {
        if (!is_hit(hits[i])) continue;
        if (mode == TraceMode::kAny) {
          narrowed[i].tmin = INFINITY;
        } else {
          narrowed[i].tmax = std::min(narrowed[i].tmax, hits[i].t);
        }
      }
      in = narrowed;
    }
    flat.frame->trace(in, mode, part_hits);
    for (size_t i = 0; i < n; ++i) {
      Hit h = part_hits[i];
      if (!is_hit(h)) continue;
      h.mesh = flat.mesh_ids[h.mesh];
      if (mode == TraceMode::kAny ? !is_hit(hits[i]) : better(h, hits[i])) hits[i] = h;
    }
  }
  if (parts.top_node_count == 0) return;

  Engine::Impl& engine = *f.engine;
  try {
    TraceBuffers buffers = engine.trace_buffers->acquire(n);
    cl::CommandQueue& queue = engine.queue;
    queue.enqueueWriteBuffer(buffers.rays, CL_FALSE, 0, rays.size_bytes(), rays.data());
    queue.enqueueWriteBuffer(buffers.results, CL_FALSE, 0, n * sizeof(Hit), hits);
    const TwoLevelFrame::Pool& pool = *parts.pool;
    cl::Kernel kernel(engine.trace_program, "trace_instances");
    set_args(kernel, buffers.rays, uint32_t(n), parts.top_nodes, parts.top_node_count,
             parts.instances, pool.nodes, pool.leaf_home, pool.tris, pool.ids,
             mode == TraceMode::kAny ? 1u : 0u, buffers.results);
    enqueue(queue, kernel, n);
    queue.enqueueReadBuffer(buffers.results, CL_TRUE, 0, n * sizeof(Hit), hits);
    engine.trace_buffers->release(std::move(buffers));
  } catch (const cl::Error& e) {
    rethrow_cl_error(e, "tracing " + std::to_string(n) + " rays through the instances");
  }
}

}  // namespace pathkd::detail

// Reordering incoherent ray batches. Rays given in no particular order (bounces
// from random surface points, shadow rays of a shuffled batch) make every
// work-item walk a different part of the structure, so each one waits on
// memory; sorted by direction octant and origin cell, neighbouring rays share
// their path's nodes and triangles in cache. On the dragon's incoherent batch
// the one-ray BVH trace took 0.62 of the unsorted time this way, the kd-tree's
// 0.61 (engine/README, "Ray packets"). A batch whose neighbours already point
// alike (camera rays) is left as it is: sorting it would only cost the sort.
#include "ray_order.hpp"

#include <algorithm>
#include <cmath>

#include "device_sort.hpp"
#include "scene_impl.hpp"

namespace pathkd::detail {

namespace {

constexpr size_t kMinOrdered = 4096;
constexpr size_t kSamples = 256;
/// Neighbours with directions closer than this cosine (about 18 degrees) count as coherent.
constexpr double kCoherentCos = 0.95;

double cosine(const Ray& a, const Ray& b) {
  double dot = 0, la = 0, lb = 0;
  for (int k = 0; k < 3; ++k) {
    dot += double(a.dir[k]) * b.dir[k];
    la += double(a.dir[k]) * a.dir[k];
    lb += double(b.dir[k]) * b.dir[k];
  }
  return la > 0 && lb > 0 ? dot / std::sqrt(la * lb) : 1.0;
}

uint32_t ceil_log2(uint32_t n) {
  uint32_t b = 0;
  while ((uint64_t(1) << b) < n) ++b;
  return b;
}

}  // namespace

TracePlan plan_trace(std::span<const Ray> rays, RayOrder order, uint32_t lanes) {
  if (order == RayOrder::kAsGiven || rays.size() < 2) return {false, lanes};
  if (order == RayOrder::kSorted) return {true, lanes};
  if (rays.size() < kMinOrdered) return {false, lanes};
  size_t coherent = 0;
  const size_t stride = (rays.size() - 1) / kSamples;
  for (size_t s = 0; s < kSamples; ++s) {
    const size_t i = s * stride;
    if (!(cosine(rays[i], rays[i + 1]) < kCoherentCos)) ++coherent;
  }
  if (coherent >= kSamples / 2) return {false, lanes};
  return {true, 1};
}

OrderedRays order_rays(Engine::Impl& engine, const cl::Buffer& rays, uint32_t n,
                       const DeviceGrid& grid) {
  cl::CommandQueue& queue = engine.queue;
  cl::Program order_program = engine.programs->get("ray_order.cl");
  cl::Program sort_program = engine.programs->get("radix_sort.cl", "-DRADIX_BITS=8");
  cl::Program scan_program = engine.programs->get("scan.cl");

  const uint32_t id_bits = std::max(1u, ceil_log2(n));
  constexpr uint32_t kKeyBits = 33;  // 3 octant bits, 30 Morton bits
  constexpr uint32_t kRadixBits = 8, kRadix = 1u << kRadixBits;
  // Fresh buffers every call cost a page fault per 4 KB touched on the CPU device
  // (72 bytes a ray): they come from the engine's pool.
  BufferPool& pool = *engine.trace_scratch;
  pool.begin_use();
  uint64_t bytes = 0;
  auto scratch = [&](size_t size) { return pool.acquire(size, &bytes); };
  cl::Buffer keys_a = scratch(size_t(n) * 8);
  cl::Buffer keys_b = scratch(size_t(n) * 8);
  float lo[3], scale[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = grid.bounds_lo[a];
    const float extent = grid.bounds_hi[a] - grid.bounds_lo[a];
    scale[a] = std::isfinite(extent) && extent > 0 ? 1023.0f / extent : 0.0f;
  }
  cl::Kernel keys(order_program, "ray_order_keys");
  set_args(keys, rays, n, lo[0], lo[1], lo[2], scale[0], scale[1], scale[2], id_bits, keys_a);
  enqueue(queue, keys, n);

  // LSD radix sort of the key bits above the index, as the build sorts its keys.
  const uint32_t blocks = block_count(n);
  const uint32_t digits = kRadix * blocks;
  cl::Buffer histogram = scratch(size_t(digits) * 4);
  cl::Buffer block_sums = scratch(size_t(block_count(digits)) * 4);
  cl::Buffer total = scratch(4);
  SortKernels sort(scan_program, sort_program);  // this call's own: traces may run side by side
  cl::Buffer* in = radix_sort(queue, sort, &keys_a, &keys_b, n, id_bits, kKeyBits, kRadixBits,
                              histogram, block_sums, total, 0);

  OrderedRays ordered;
  ordered.rays = scratch(size_t(n) * sizeof(Ray));
  ordered.origin_of = scratch(size_t(n) * 4);
  ordered.hits = scratch(size_t(n) * kHitWords * 4);
  cl::Kernel gather(order_program, "gather_ordered_rays");
  set_args(gather, rays, *in, n, id_bits, ordered.rays, ordered.origin_of);
  enqueue(queue, gather, n);
  return ordered;
}

void scatter_ordered_hits(Engine::Impl& engine, const OrderedRays& ordered, uint32_t n, bool bytes,
                          const cl::Buffer& out) {
  cl::Program order_program = engine.programs->get("ray_order.cl");
  cl::Kernel scatter(order_program, "scatter_ordered_hits");
  set_args(scatter, ordered.hits, ordered.origin_of, n, bytes ? 1u : 0u, out);
  enqueue(engine.queue, scatter, n);
}

}  // namespace pathkd::detail

// Reordering incoherent ray batches before tracing (kernels/ray_order.cl).
#pragma once

#include <cstdint>
#include <span>

#include "engine_impl.hpp"

namespace pathkd::detail {

/// How a batch is traced: in another order or not, and how many rays per work-item.
struct TracePlan {
  bool sorted = false;
  uint32_t lanes = 1;
};

/// With RayOrder::kSorted: sorted, at `lanes`; with kAsGiven: as given, at `lanes`; with kAuto a
/// batch of at least 4,096 rays whose sampled neighbours mostly point more than about 18 degrees
/// apart is sorted and traced one ray per work-item (its packets would diverge: measured slower
/// than single rays on the sorted incoherent rays of the dragon), any other as given at `lanes`.
TracePlan plan_trace(std::span<const Ray> rays, RayOrder order, uint32_t lanes);

/// A batch in the order it is traced in: the reordered rays, where each came from, and room
/// for their hits (5 words a ray).
struct OrderedRays {
  cl::Buffer rays;
  cl::Buffer origin_of;
  cl::Buffer hits;
};

/// Sorts the `n` rays of `rays` on the device by direction octant, then by the Morton code of
/// their origins in `grid`'s bounds (stable: ties keep the caller's order).
OrderedRays order_rays(Engine::Impl& engine, const cl::Buffer& rays, uint32_t n,
                       const DeviceGrid& grid);

/// Writes the hits traced in `ordered`'s order to `out` in the caller's order (5 words a ray,
/// or with `bytes` one byte a ray).
void scatter_ordered_hits(Engine::Impl& engine, const OrderedRays& ordered, uint32_t n, bool bytes,
                          const cl::Buffer& out);

}  // namespace pathkd::detail

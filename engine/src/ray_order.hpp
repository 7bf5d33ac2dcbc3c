// Reordering incoherent ray batches before tracing (kernels/ray_order.cl).
#pragma once

#include <cstdint>
#include <span>

#include "engine_impl.hpp"

namespace pathkd::detail {

/// Whether `rays` are traced in another order: always with RayOrder::kSorted, never with
/// kAsGiven; with kAuto when the batch has at least 4,096 rays and a sample of neighbouring
/// rays says it is incoherent (most neighbours' directions more than about 18 degrees apart).
bool should_order_rays(std::span<const Ray> rays, RayOrder order);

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

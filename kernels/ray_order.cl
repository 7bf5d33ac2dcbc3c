// Ray reordering for incoherent batches: rays sorted by direction octant, then
// by the Morton code of their origin in the scene's bounds, are traced in that
// order and their hits written back in the caller's order. Neighbouring work-
// items then start near each other and walk similar paths, so the nodes and
// triangles one ray loads are in cache for the next (engine/src/ray_order.cpp
// decides when a batch is reordered). The sort itself is radix_sort.cl's.

// keys[i] = (octant << 30 | Morton code of the origin) << id_bits | i. An origin
// outside the bounds (or NaN) is clamped into the outermost cells.
__kernel void ray_order_keys(__global const float* rays, uint n, float lo_x, float lo_y, float lo_z,
                             float scale_x, float scale_y, float scale_z, uint id_bits,
                             __global ulong* keys) {
  uint i = get_global_id(0);
  if (i >= n) return;
  float4 r0 = vload4(2 * i, rays), r1 = vload4(2 * i + 1, rays);
  float3 q = ((float3)(r0.x, r0.y, r0.z) - (float3)(lo_x, lo_y, lo_z)) *
             (float3)(scale_x, scale_y, scale_z);
  q = fmin(fmax(q, (float3)(0.0f)), (float3)(1023.0f));  // fmax turns NaN into 0
  uint code = spread10((uint)q.x) | (spread10((uint)q.y) << 1) | (spread10((uint)q.z) << 2);
  uint octant = (r1.x < 0.0f ? 1u : 0u) | (r1.y < 0.0f ? 2u : 0u) | (r1.z < 0.0f ? 4u : 0u);
  keys[i] = ((ulong)(octant << 30 | code) << id_bits) | i;
}

// The rays in key order, and where each came from.
__kernel void gather_ordered_rays(__global const float* rays, __global const ulong* keys, uint n,
                                  uint id_bits, __global float* ordered, __global uint* origin_of) {
  uint i = get_global_id(0);
  if (i >= n) return;
  uint from = (uint)(keys[i] & ((1ul << id_bits) - 1ul));
  origin_of[i] = from;
  vstore4(vload4(2 * from, rays), 2 * i, ordered);
  vstore4(vload4(2 * from + 1, rays), 2 * i + 1, ordered);
}

// Hits traced in key order, written back in the caller's order: 5 words per
// ray, or with bytes one byte per ray.
__kernel void scatter_ordered_hits(__global const uint* hits, __global const uint* origin_of,
                                   uint n, uint bytes, __global uint* out) {
  uint i = get_global_id(0);
  if (i >= n) return;
  uint to = origin_of[i];
  if (bytes) {
    ((__global uchar*)out)[to] = ((__global const uchar*)hits)[i];
    return;
  }
  for (uint w = 0; w < 5; ++w) out[5 * to + w] = hits[5 * i + w];
}

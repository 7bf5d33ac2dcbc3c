// Closest-hit and any-hit traversal of the 4-wide BVH (bvh.cl).
//
// One ray per work-item; a node's four child boxes are tested at once as
// float4 slabs. The box test is conservative (Ize, "Robust BVH Ray
// Traversal", 2013): the box's distances are widened by more than the rounding
// of (bound - origin) * (1 / direction) can move them, so a ray that touches a
// box is never told it missed. A zero direction component gets a huge finite
// reciprocal of its sign instead of an infinity: no 0 * inf NaN when the
// origin lies on a slab plane, and the slab then spans everything between
// its planes. Children are pushed far to near, so the nearest is taken next;
// a popped entry whose box starts beyond the best hit is skipped. Leaves hold
// their own triangles, a range of the sorted ones.

#define kEmptyChild 0xFFFFFFFFu
// 2^-20: more than Ize's 2 gamma(3) for float.
#define kWidening 0x1.0p-20f

typedef struct {
  uint ref;
  float t;  // where the ray enters the box
} BvhEntry;

inline float safe_reciprocal(float d) {
  return fabs(d) < 0x1.0p-100f ? copysign(0x1.0p100f, d) : 1.0f / d;
}

// Where the ray enters each of the four boxes (+inf when it misses, or enters
// beyond t_far).
inline float4 enter_boxes(__global const Bvh4Node* node, float3 o, float3 inv, float t_near,
                          float t_far) {
  float4 tx0 = (node->lo_x - o.x) * inv.x, tx1 = (node->hi_x - o.x) * inv.x;
  float4 ty0 = (node->lo_y - o.y) * inv.y, ty1 = (node->hi_y - o.y) * inv.y;
  float4 tz0 = (node->lo_z - o.z) * inv.z, tz1 = (node->hi_z - o.z) * inv.z;
  // fmin/fmax: OpenCL leaves min/max undefined for infinities.
  float4 enter = fmax(fmax(fmin(tx0, tx1), fmin(ty0, ty1)), fmax(fmin(tz0, tz1), (float4)(t_near)));
  float4 leave = fmin(fmin(fmax(tx0, tx1), fmax(ty0, ty1)), fmin(fmax(tz0, tz1), (float4)(t_far)));
  // Widened by magnitude on both ends: windows may lie at negative t.
  leave += fabs(leave) * kWidening;
  enter -= fabs(enter) * kWidening;
  // Empty slots have lo = +inf, hi = -inf: enter = +inf > leave.
  return select((float4)(INFINITY), enter, isless(enter, leave) | isequal(enter, leave));
}

__kernel void trace_bvh(__global const float* rays, uint ray_count, __global const Bvh4Node* nodes,
                        __global const uint* leaf_home, __global const float* tris,
                        __global const uint* sorted_ids, uint root,
                        __global const uint* mesh_tri_first, uint mesh_count, uint tri_count,
                        uint any_hit, uint bytes, __global uint* out_words) {
  uint ray = get_global_id(0);
  if (ray >= ray_count) return;
  float4 r0 = vload4(2 * ray, rays), r1 = vload4(2 * ray + 1, rays);
  float3 o = r0.xyz, d = r1.xyz;
  float tmin = r0.w, tmax = r1.w;
  float best_t = INFINITY, best_u = 0.0f, best_v = 0.0f;
  uint best = kNoChild;
  RayFrame frame = make_ray_frame(o, d, tmin, tmax);
  float3 inv = (float3)(safe_reciprocal(d.x), safe_reciprocal(d.y), safe_reciprocal(d.z));
  float t_best = tmax;
  BvhEntry stack[kStackSize * 3 + 4];
  uint top = 0;
  if (tri_count > 0 && tmin <= tmax) {
    stack[0].ref = root;
    stack[0].t = tmin;
    top = 1;
  }
  bool done = false;
  while (top > 0 && !done) {
    BvhEntry e = stack[--top];
    if (e.t > t_best) continue;
    if (ref_is_leaf(e.ref)) {
      uint leaf = ref_index(e.ref);
      uint end = leaf_home[leaf + 1];
      for (uint r = leaf_home[leaf]; r < end; ++r) {
        if (consider_triangle(&frame, tris, sorted_ids, r, &t_best, &best_t, &best_u, &best_v,
                              &best) &&
            any_hit) {
          done = true;
          break;
        }
      }
      continue;
    }
    __global const Bvh4Node* node = nodes + ref_index(e.ref);
    float4 enter = enter_boxes(node, o, inv, tmin, t_best);
    uint4 child = node->child;
    // Push the hit children far to near: a small sort of four.
    float t[4] = {enter.x, enter.y, enter.z, enter.w};
    uint c[4] = {child.x, child.y, child.z, child.w};
    for (uint i = 1; i < 4; ++i) {
      for (uint j = i; j > 0 && t[j] > t[j - 1]; --j) {
        float tt = t[j];
        t[j] = t[j - 1];
        t[j - 1] = tt;
        uint cc = c[j];
        c[j] = c[j - 1];
        c[j - 1] = cc;
      }
    }
    for (uint i = 0; i < 4; ++i) {
      if (t[i] == INFINITY || c[i] == kEmptyChild) continue;
      stack[top].ref = c[i];
      stack[top].t = t[i];
      ++top;
    }
  }
  write_hit(ray, best, best_t, best_u, best_v, sorted_ids, mesh_tri_first, mesh_count, bytes,
            out_words);
}

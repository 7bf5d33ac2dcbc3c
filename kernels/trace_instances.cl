// The top level of a two-level scene: instances of bottom-level BVHs
// (trace_bvh.cl), each placed in the world by its own transform.
//
// One ray per work-item. The top level is a small binary BVH over every
// instance's world box, built on the host each frame (engine/src/top_level.cpp).
// The bottom levels lie one after another in one pool of buffers; an instance
// record says where its own starts.
// At each instance whose box the ray enters, the ray is carried into the
// instance's own space by the inverse transform (an affine map keeps t: the
// direction is not renormalized) and the bottom level is traversed there. The
// kernel continues from the best hit the earlier parts of the scene found
// (`hits` is read and written): it only looks closer than that hit, and it
// keeps the earlier hit on a tie unless its own names a smaller (mesh, prim),
// the order a flat scene breaks ties in.

typedef struct {
  float lo[3];
  uint first;  // internal: the left child (the right one follows it); leaf: the first instance
  float hi[3];
  uint count;  // instances in a leaf; 0 for an internal node
} TopNode;

// An instance (kInstanceWords words, from the host's top_level.hpp):
// world-to-object rows (12 floats), its mesh index, then its bottom level's
// first node, leaf-table entry and triangle in the pool, and its root
// reference.

inline bool top_box_entered(__global const TopNode* node, float3 o, float3 d, float3 inv,
                            float tmin, float t_far) {
  float3 lo = vload3(0, node->lo), hi = vload3(0, node->hi);
  float3 t0 = (lo - o) * inv, t1 = (hi - o) * inv;
  float3 near = t0 < t1 ? t0 : t1, far = t0 > t1 ? t0 : t1;
  // A zero direction component: inside that slab everywhere or nowhere (trace_bvh.cl).
  int3 flat = d == (float3)(0.0f);
  int3 inside = (lo <= o) & (o <= hi);
  near = flat ? (inside ? (float3)(-INFINITY) : (float3)(INFINITY)) : near;
  far = flat ? (inside ? (float3)(INFINITY) : (float3)(-INFINITY)) : far;
  float enter = fmax(fmax(near.x, near.y), fmax(near.z, tmin));
  float leave = fmin(fmin(far.x, far.y), fmin(far.z, t_far));
  // Widened as the bottom level's boxes are (trace_bvh.cl).
  leave += fabs(leave) * kWidening;
  enter -= fabs(enter) * kWidening;
  return enter <= leave;
}

__kernel void trace_instances(__global const float* rays, uint ray_count,
                              __global const TopNode* top, uint top_nodes,
                              __global const float* instances, __global const Bvh4Node* nodes,
                              __global const uint* leaf_home, __global const float* tris,
                              __global const uint* sorted_ids, uint any_hit, __global uint* hits) {
  uint ray = get_global_id(0);
  if (ray >= ray_count || top_nodes == 0) return;
  __global uint* out = hits + 5 * ray;
  uint best_prim = out[1], best_mesh = out[4];
  if (any_hit && best_prim != kNoChild) return;
  float best_t = as_float(out[0]);
  float3 o, d;
  float tmin, tmax;
  load_ray(rays, ray, &o, &d, &tmin, &tmax);
  // Only closer than (or as close as) the earlier parts' hit.
  float t_far = best_prim != kNoChild && best_t < tmax ? best_t : tmax;
  if (!(tmin <= t_far)) return;
  float3 inv = (float3)(safe_reciprocal(d.x), safe_reciprocal(d.y), safe_reciprocal(d.z));
  bool changed = false;
  float best_u = 0.0f, best_v = 0.0f;
  uint stack[kStackSize];
  uint sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    __global const TopNode* node = top + stack[--sp];
    if (!top_box_entered(node, o, d, inv, tmin, t_far)) continue;
    if (node->count == 0) {
      stack[sp++] = node->first + 1;
      stack[sp++] = node->first;
      continue;
    }
    for (uint i = node->first; i < node->first + node->count; ++i) {
      __global const float* m = instances + kInstanceWords * i;
      float4 r0 = vload4(0, m), r1 = vload4(1, m), r2 = vload4(2, m);
      uint mesh = as_uint(m[12]);
      uint node_base = as_uint(m[13]), leaf_base = as_uint(m[14]), tri_base = as_uint(m[15]);
      uint root = as_uint(m[16]);
      __global const uint* ids = sorted_ids + tri_base;
      float3 lo = (float3)(dot(r0.xyz, o) + r0.w, dot(r1.xyz, o) + r1.w, dot(r2.xyz, o) + r2.w);
      float3 ld = (float3)(dot(r0.xyz, d), dot(r1.xyz, d), dot(r2.xyz, d));
      float t = t_far, u = 0.0f, v = 0.0f;
      uint r = bvh_traverse(lo, ld, tmin, &t, &u, &v, any_hit, nodes + node_base,
                            leaf_home + leaf_base, tris + 9 * (size_t)tri_base, ids, root);
      if (r == kNoChild) continue;
      uint prim = ids[r];  // a bottom level holds one mesh: its id is the prim
      bool better = best_prim == kNoChild || t < best_t ||
                    (t == best_t && (mesh < best_mesh || (mesh == best_mesh && prim < best_prim)));
      if (!better) continue;
      best_t = t_far = t;
      best_u = u;
      best_v = v;
      best_prim = prim;
      best_mesh = mesh;
      changed = true;
      if (any_hit) break;
    }
    if (any_hit && changed) break;
  }
  if (!changed) return;
  out[0] = as_uint(best_t);
  out[1] = best_prim;
  out[2] = as_uint(best_u);
  out[3] = as_uint(best_v);
  out[4] = best_mesh;
}

// Closest-hit and any-hit traversal of the 4-wide BVH (bvh.cl).
//
// One ray per work-item; a node's four child boxes are tested at once as
// float4 slabs. The box test is conservative (Ize, "Robust BVH Ray
// Traversal", 2013): the box's distances are widened by more than the rounding
// of (bound - origin) * (1 / direction) can move them, so a ray that touches a
// box is never told it missed. A zero direction component gets a huge finite
// reciprocal of its sign instead of an infinity (no 0 * inf NaN), and a ray
// with one is tested against that slab directly: inside it everywhere or
// nowhere. (The huge reciprocal alone put a box whose face holds the origin
// at t <= 0 or t >= 0 only, and the ray lying in that face missed the
// triangles meeting it there.) Children are pushed far to near, so the nearest is taken next;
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

// Minimum and maximum by comparison: no NaN reaches them (finite reciprocals,
// finite or infinite bounds), and a compare and select is cheaper than
// fmin/fmax's NaN rules.
inline float4 min4(float4 a, float4 b) { return a < b ? a : b; }
inline float4 max4(float4 a, float4 b) { return a > b ? a : b; }

// Where the ray enters each of the four boxes (+inf when it misses, or enters
// beyond t_far). An empty slot's box is +inf on every side: every slab then
// lies at +inf or -inf, so the ray never enters it.
// Near and far ends of a slab for a zero direction component: all t when
// the origin lies within [lo, hi], none otherwise.
inline void flat_slab(float4 lo, float4 hi, float o, float4* near, float4* far) {
  int4 inside = (lo <= o) & (o <= hi);
  *near = inside ? (float4)(-INFINITY) : (float4)(INFINITY);
  *far = inside ? (float4)(INFINITY) : (float4)(-INFINITY);
}

// zero_dir: some component of d is exactly zero.
inline float4 enter_boxes(__global const Bvh4Node* node, float3 o, float3 d, float3 inv,
                          bool zero_dir, float t_near, float t_far) {
  float4 tx0 = (node->lo_x - o.x) * inv.x, tx1 = (node->hi_x - o.x) * inv.x;
  float4 ty0 = (node->lo_y - o.y) * inv.y, ty1 = (node->hi_y - o.y) * inv.y;
  float4 tz0 = (node->lo_z - o.z) * inv.z, tz1 = (node->hi_z - o.z) * inv.z;
  float4 nx = min4(tx0, tx1), ny = min4(ty0, ty1), nz = min4(tz0, tz1);
  float4 fx = max4(tx0, tx1), fy = max4(ty0, ty1), fz = max4(tz0, tz1);
  if (zero_dir) {
    if (d.x == 0.0f) flat_slab(node->lo_x, node->hi_x, o.x, &nx, &fx);
    if (d.y == 0.0f) flat_slab(node->lo_y, node->hi_y, o.y, &ny, &fy);
    if (d.z == 0.0f) flat_slab(node->lo_z, node->hi_z, o.z, &nz, &fz);
  }
  float4 enter = max4(max4(nx, ny), max4(nz, (float4)(t_near)));
  float4 leave = min4(min4(fx, fy), min4(fz, (float4)(t_far)));
  // Widened by magnitude on both ends: windows may lie at negative t.
  leave += fabs(leave) * kWidening;
  enter -= fabs(enter) * kWidening;
  return enter <= leave ? enter : (float4)(INFINITY);
}

// Orders (t_a, c_a), (t_b, c_b) so that t_a <= t_b, without branches.
#define kCompareSwap(a, b)         \
  do {                             \
    bool swap = t##b < t##a;       \
    float tl = swap ? t##b : t##a; \
    float th = swap ? t##a : t##b; \
    uint cl = swap ? c##b : c##a;  \
    uint ch = swap ? c##a : c##b;  \
    t##a = tl;                     \
    t##b = th;                     \
    c##a = cl;                     \
    c##b = ch;                     \
  } while (0)

// Asks for what visiting child reference `ref` will read first: a node's
// boxes, or a leaf's triangles.
inline void prefetch_child(uint ref, __global const Bvh4Node* nodes, __global const uint* leaf_home,
                           __global const float* tris) {
  if (ref_is_leaf(ref)) {
    __global const float* t = tris + 9 * leaf_home[ref_index(ref)];
    prefetch_line(t);
    prefetch_line(t + 16);
    prefetch_line(t + 32);
  } else {
    __global const float* n = (__global const float*)(nodes + ref_index(ref));
    prefetch_line(n);
    prefetch_line(n + 16);
    prefetch_line(n + 27);
  }
}

// Traverses the BVH for the ray (o, d) over [tmin, *t_best]. Returns the
// sorted position of the closest hit found (kNoChild if none) and narrows
// *t_best to its distance; with any_hit it stops at the first hit. The
// two-level trace (trace_instances.cl) calls it once per instance, in the
// instance's own space.
inline uint bvh_traverse(float3 o, float3 d, float tmin, float* t_best, float* best_u,
                         float* best_v, uint any_hit, __global const Bvh4Node* nodes,
                         __global const uint* leaf_home, __global const float* tris,
                         __global const uint* sorted_ids, uint root) {
  float best_t = INFINITY;
  uint best = kNoChild;
  RayFrame frame = make_ray_frame(o, d, tmin, *t_best);
  float3 inv = (float3)(safe_reciprocal(d.x), safe_reciprocal(d.y), safe_reciprocal(d.z));
  bool zero_dir = d.x == 0.0f || d.y == 0.0f || d.z == 0.0f;
  BvhEntry stack[kStackSize * 3 + 4];
  stack[0].ref = root;
  stack[0].t = tmin;
  uint top = tmin <= *t_best ? 1 : 0;
  while (top > 0) {
    BvhEntry e = stack[--top];
    if (e.t > *t_best) continue;
    if (ref_is_leaf(e.ref)) {
      // Four at a time through the cheap rejection, then the full test, in
      // order, for the rest.
      uint leaf = ref_index(e.ref);
      if (consider_range(&frame, tris, sorted_ids, leaf_home[leaf], leaf_home[leaf + 1], any_hit,
                         t_best, &best_t, best_u, best_v, &best)) {
        return best;
      }
      continue;
    }
    __global const Bvh4Node* node = nodes + ref_index(e.ref);
    float4 enter = enter_boxes(node, o, d, inv, zero_dir, tmin, *t_best);
    uint4 child = node->child;
    // Sort the four by entry distance (a sorting network), then push the
    // hit ones far to near, so that the nearest is taken next.
    float t0 = enter.x, t1 = enter.y, t2 = enter.z, t3 = enter.w;
    uint c0 = child.x, c1 = child.y, c2 = child.z, c3 = child.w;
    kCompareSwap(0, 1);
    kCompareSwap(2, 3);
    kCompareSwap(0, 2);
    kCompareSwap(1, 3);
    kCompareSwap(1, 2);
    // An incoherent ray waits on each node and leaf it loads: the two nearest
    // children it will visit are asked for now (all four gained no more).
    if (t0 != INFINITY) prefetch_child(c0, nodes, leaf_home, tris);
    if (t1 != INFINITY) prefetch_child(c1, nodes, leaf_home, tris);
    if (t3 != INFINITY) {
      stack[top].ref = c3;
      stack[top++].t = t3;
    }
    if (t2 != INFINITY) {
      stack[top].ref = c2;
      stack[top++].t = t2;
    }
    if (t1 != INFINITY) {
      stack[top].ref = c1;
      stack[top++].t = t1;
    }
    if (t0 != INFINITY) {
      stack[top].ref = c0;
      stack[top++].t = t0;
    }
  }
  return best;
}

__kernel void trace_bvh(__global const float* rays, uint ray_count, __global const Bvh4Node* nodes,
                        __global const uint* leaf_home, __global const float* tris,
                        __global const uint* sorted_ids, uint root,
                        __global const uint* mesh_tri_first, uint mesh_count, uint tri_count,
                        uint any_hit, uint bytes, __global uint* out_words) {
  uint ray = get_global_id(0);
  if (ray >= ray_count) return;
  float3 o, d;
  float tmin, tmax;
  load_ray(rays, ray, &o, &d, &tmin, &tmax);
  float t_best = tmax, best_u = 0.0f, best_v = 0.0f;
  uint best = kNoChild;
  if (tri_count > 0) {
    best = bvh_traverse(o, d, tmin, &t_best, &best_u, &best_v, any_hit, nodes, leaf_home, tris,
                        sorted_ids, root);
  }
  write_hit(ray, best, t_best, best_u, best_v, sorted_ids, mesh_tri_first, mesh_count, bytes,
            out_words);
}

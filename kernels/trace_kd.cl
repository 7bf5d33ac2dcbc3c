// Closest-hit and any-hit traversal of the kd-tree.
//
// Front-to-back kd traversal with a t-interval per node. A plane is crossed
// at t_p = (plane - o) / d; the side the ray is on before t_p is the left one
// when d > 0. Every crossing is widened by a bound on its rounding error, so a
// ray near a plane visits both sides: together with references kept for every
// leaf a triangle's closed region touches, no hit is lost at a plane. Hits
// are accepted anywhere in [tmin, best] (not only inside the leaf's interval),
// and a popped node is skipped only when its interval starts beyond the best
// hit, which is exact for conservative intervals. Rays parallel to a plane
// (d == 0) go to the side holding their origin, or both when on the plane.
//

// Bound on the rounding error of t = (p - o) * inv_d, with a 4x margin. A
// macro, so that one formula serves single rays, the three slabs of a box
// (float3) and packets (trace_kd_packet.cl): OpenCL C has no overloading.
#define crossing_slack(p, o, inv_d, t) (((fabs(p) + fabs(o)) * fabs(inv_d) + fabs(t)) * 0x1.0p-21f)

// Narrows [*t0, *t1] to where the ray is inside the box [lo, hi], each
// crossing widened by its rounding bound; a component of d that is zero keeps
// the interval when the origin lies within that slab. Returns whether any of
// the interval is left. The three slabs go side by side in one vector: as a
// loop over the axes, each component picked by selects, the kd trace of the
// dragon's incoherent rays took 1.6 times as long.
inline bool clip_to_box(float3 o, float3 d, float3 inv_d, float3 lo, float3 hi, float* t0,
                        float* t1) {
  int3 flat = d == 0.0f;
  if (any3(flat & ((o < lo) | (o > hi)))) return false;
  float3 ta = (lo - o) * inv_d, tb = (hi - o) * inv_d;
  float3 tn = fmin(ta, tb), tf = fmax(ta, tb);
  float3 enter = tn - crossing_slack(lo, o, inv_d, tn);
  float3 leave = tf + crossing_slack(hi, o, inv_d, tf);
  // A flat slab holding the origin constrains nothing.
  enter = select(enter, (float3)(-INFINITY), flat);
  leave = select(leave, (float3)(INFINITY), flat);
  *t0 = fmax(*t0, fmax(fmax(enter.x, enter.y), enter.z));
  *t1 = fmin(*t1, fmin(fmin(leave.x, leave.y), leave.z));
  return *t0 <= *t1;
}

typedef struct {
  uint ref;
  float t0;
  float t1;
} TraceEntry;

// The kd-tree's buffers, as the traversals read them.
typedef struct {
  __global const KdNode* nodes;
  __global const float* node_lo;
  __global const float* node_hi;
  __global const uint* leaf_home;
  __global const uint* leaf_first;
  __global const float* leaf_lo;
  __global const float* leaf_hi;
  __global const uint* refs;
  __global const float* tris;
  __global const uint* sorted_ids;
  __global const uint* node_first;
  __global const uint* node_refs;
  __global const Grid* grid;
  uint root;
} KdTree;

// Traces the ray (o, d) over [tmin, tmax]: returns the sorted position of the
// closest hit (kNoChild if none) and its t, u, v; with any_hit the first hit
// found. trace_kd_packet.cl calls it for packets it does not trace together.
inline uint kd_traverse(const KdTree* kd, float3 o, float3 d, float tmin, float tmax, uint any_hit,
                        float* out_t, float* out_u, float* out_v) {
  float best_t = INFINITY, best_u = 0.0f, best_v = 0.0f;
  uint best = kNoChild;
  bool done = !(tmin <= tmax);
  RayFrame frame = make_ray_frame(o, d, tmin, tmax);
  float3 inv_d = 1.0f / d;
  float t_best = tmax;

  // Clip to the root region.
  float t0 = tmin, t1 = t_best;
  float3 root_lo = vload3(0, kd->grid->bounds_lo), root_hi = vload3(0, kd->grid->bounds_hi);
  if (!done && !clip_to_box(o, d, inv_d, root_lo, root_hi, &t0, &t1)) done = true;

  // One entry more than the tree's depth: the traversal writes the far child
  // at the top before it knows whether it keeps it.
  TraceEntry stack[kStackSize + 1];
  uint top = 0;
  if (!done) {
    stack[0].ref = kd->root;
    stack[0].t0 = t0;
    stack[0].t1 = t1;
    top = 1;
  }
  while (top > 0 && !done) {
    --top;
    uint ref = stack[top].ref;
    t0 = stack[top].t0;
    t1 = fmin(stack[top].t1, t_best);
    if (t0 > t1) continue;
    bool empty = false;  // the interval misses a node's contents
    while (!ref_is_leaf(ref)) {
      // The box of the node's contents: the interval shrinks to it, or the
      // node is skipped (path compression leaves regions reaching far past
      // what they hold).
      uint ni = ref_index(ref);
      KdNode node = kd->nodes[ni];
      if (node_clips(node) &&
          !clip_to_box(o, d, inv_d, vload3(ni, kd->node_lo), vload3(ni, kd->node_hi), &t0, &t1)) {
        empty = true;
        break;
      }
      if (node_has_list(node)) {
        // Triangles too big for the leaves, stored at this node: a ray that
        // hits one enters the node's region first.
        if (any_hit) {
          done = consider_list(&frame, kd->tris, kd->sorted_ids, kd->node_refs, kd->node_first[ni],
                               kd->node_first[ni + 1], any_hit, &t_best, &best_t, &best_u, &best_v,
                               &best);
          if (done) break;
        } else {
          // Closest hits skip triangles whose boxes miss the ray in the node: a
          // hit elsewhere lies in another piece the triangle is stored at.
          float3 seg_lo, seg_hi;
          segment_box(o, d, t0, fmin(t1, t_best), &seg_lo, &seg_hi);
          consider_in_box(&frame, kd->tris, kd->sorted_ids, kd->node_refs, true, kd->node_first[ni],
                          kd->node_first[ni + 1], seg_lo, seg_hi, &t_best, &best_t, &best_u,
                          &best_v, &best);
        }
        t1 = fmin(t1, t_best);
      }
      uint axis = node_axis(node);
      float p = node.plane;
      float oa = get_axis(o, axis), da = get_axis(d, axis);
      uint left = node_left(node), right = node_right(node);
      if (da == 0.0f) {
        if (oa < p) {
          ref = left;
        } else if (oa > p) {
          ref = right;
        } else {
          stack[top].ref = right;
          stack[top].t0 = t0;
          stack[top].t1 = t1;
          ++top;
          ref = left;
        }
        continue;
      }
      float ia = get_axis(inv_d, axis);
      float tp = (p - oa) * ia;
      float slack = crossing_slack(p, oa, ia, tp);
      uint first = da > 0.0f ? left : right;
      uint second = da > 0.0f ? right : left;
      // Near only, far only or both, without branches: which one a ray
      // takes at a node no predictor guesses. The far child is written on
      // the stack every time and kept only when both are taken.
      bool near_only = tp - slack > t1;
      bool far_only = !near_only && tp + slack < t0;
      bool both = !near_only && !far_only;
      float split0 = tp - slack, split1 = tp + slack;
      stack[top].ref = second;
      stack[top].t0 = t0 > split0 ? t0 : split0;
      stack[top].t1 = t1;
      top += both ? 1u : 0u;
      ref = far_only ? second : first;
      t1 = both && split1 < t1 ? split1 : t1;
    }
    if (done) break;
    if (empty) continue;
    uint leaf = ref_index(ref);
    // Path compression leaves much empty space in a leaf's region: skip the
    // leaf when the ray's interval misses the box of its contents.
    float b0 = t0, b1 = fmin(t1, t_best);
    if (!clip_to_box(o, d, inv_d, vload3(leaf, kd->leaf_lo), vload3(leaf, kd->leaf_hi), &b0, &b1)) {
      continue;
    }
    // The leaf's own triangles (contiguous in Morton order), then the
    // foreign ones that straddle into it, four at a time through the cheap
    // rejection (triangle_test.cl).
    uint foreign_begin = kd->leaf_first[leaf], foreign_end = kd->leaf_first[leaf + 1];
    prefetch_foreign(kd->tris, kd->refs, foreign_begin, foreign_end);
    if (any_hit) {
      done = consider_range(&frame, kd->tris, kd->sorted_ids, kd->leaf_home[leaf],
                            kd->leaf_home[leaf + 1], any_hit, &t_best, &best_t, &best_u, &best_v,
                            &best) ||
             consider_list(&frame, kd->tris, kd->sorted_ids, kd->refs, foreign_begin, foreign_end,
                           any_hit, &t_best, &best_t, &best_u, &best_v, &best);
    } else {
      // Closest hits skip triangles whose boxes miss the ray's piece in the
      // leaf (trace_kd_packet.cl says why the closest hit stays the same).
      float3 seg_lo, seg_hi;
      segment_box(o, d, b0, b1, &seg_lo, &seg_hi);
      consider_in_box(&frame, kd->tris, kd->sorted_ids, kd->refs, false, kd->leaf_home[leaf],
                      kd->leaf_home[leaf + 1], seg_lo, seg_hi, &t_best, &best_t, &best_u, &best_v,
                      &best);
      consider_in_box(&frame, kd->tris, kd->sorted_ids, kd->refs, true, foreign_begin, foreign_end,
                      seg_lo, seg_hi, &t_best, &best_t, &best_u, &best_v, &best);
    }
  }

  *out_t = best_t;
  *out_u = best_u;
  *out_v = best_v;
  return best;
}

// rays: 8 floats each (org, tmin, dir, tmax). any_hit != 0 stops at the first
// hit found. out: 5 words per ray (t, prim, u, v, mesh), or with bytes != 0
// one byte per ray (1 hit, 0 miss).
__kernel void trace_kd(__global const float* rays, uint ray_count, __global const KdNode* nodes,
                       __global const float* node_lo, __global const float* node_hi,
                       __global const uint* leaf_home, __global const uint* leaf_first,
                       __global const float* leaf_lo, __global const float* leaf_hi,
                       __global const uint* refs, __global const float* tris,
                       __global const uint* sorted_ids, __global const uint* node_first,
                       __global const uint* node_refs, uint root, __global const Grid* grid,
                       __global const uint* mesh_tri_first, uint mesh_count, uint tri_count,
                       uint any_hit, uint bytes, __global uint* out_words) {
  uint ray = get_global_id(0);
  if (ray >= ray_count) return;
  float3 o, d;
  float tmin, tmax;
  load_ray(rays, ray, &o, &d, &tmin, &tmax);
  float best_t = INFINITY, best_u = 0.0f, best_v = 0.0f;
  uint best = kNoChild;
  if (tri_count > 0) {
    KdTree kd = {nodes, node_lo, node_hi,    leaf_home,  leaf_first, leaf_lo, leaf_hi,
                 refs,  tris,    sorted_ids, node_first, node_refs,  grid,    root};
    best = kd_traverse(&kd, o, d, tmin, tmax, any_hit, &best_t, &best_u, &best_v);
  }
  write_hit(ray, best, best_t, best_u, best_v, sorted_ids, mesh_tri_first, mesh_count, bytes,
            out_words);
}

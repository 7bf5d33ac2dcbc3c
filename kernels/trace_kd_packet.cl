// Ray packets (packet.cl) through the kd-tree: the coherent kd packet
// traversal of Wald, Slusallek, Benthin and Wagner (2001). Every ray of a
// coherent packet points into one octant, so all lanes cross a split plane in
// the same order and the packet descends front to back as one ray does, with
// a t-interval per lane. At a node a lane goes to the near child, the far
// one, or both, by exactly the rule and the widened crossings of trace_kd.cl;
// the packet goes wherever any active lane goes, and a lane that does not is
// inactive there (its interval empty). So each lane meets the leaves and node
// lists its own ray meets, in the same order, with the same intervals: closest
// and any hits equal trace_kd's bit for bit at every packet width. (For
// closest hits a leaf's triangles whose boxes miss the packet's rays inside
// the leaf are skipped: they are hit, if at all, in another leaf the lane
// enters, which gives the same closest hit.)

// clip_to_box (trace_kd.cl) for every lane: no direction component is zero
// in a coherent packet.
inline intP clip_to_box_p(const RayPacket* p, floatP ix, floatP iy, floatP iz, float3 lo, float3 hi,
                          floatP* t0, floatP* t1) {
  floatP o[3] = {p->ox, p->oy, p->oz};
  floatP inv[3] = {ix, iy, iz};
  for (uint a = 0; a < 3; ++a) {
    float l = get_axis(lo, a), h = get_axis(hi, a);
    floatP ta = (l - o[a]) * inv[a], tb = (h - o[a]) * inv[a];
    floatP tn = fmin(ta, tb), tf = fmax(ta, tb);
    *t0 = fmax(*t0, tn - crossing_slack(l, o[a], inv[a], tn));
    *t1 = fmin(*t1, tf + crossing_slack(h, o[a], inv[a], tf));
  }
  return *t0 <= *t1;
}

typedef struct {
  uint ref;
  floatP t0, t1;  // per lane; t0 = +inf where the lane does not enter
} PacketEntry;

__kernel void trace_kd_packet(__global const float* rays, uint ray_count,
                              __global const KdNode* nodes, __global const float* node_lo,
                              __global const float* node_hi, __global const uint* leaf_home,
                              __global const uint* leaf_first, __global const float* leaf_lo,
                              __global const float* leaf_hi, __global const uint* refs,
                              __global const float* tris, __global const uint* sorted_ids,
                              __global const uint* node_first, __global const uint* node_refs,
                              uint root, __global const Grid* grid,
                              __global const uint* mesh_tri_first, uint mesh_count, uint tri_count,
                              uint any_hit, uint bytes, __global uint* out_words) {
  uint first = get_global_id(0) * kLanes;
  if (first >= ray_count) return;
  KdTree kd = {nodes, node_lo, node_hi,    leaf_home,  leaf_first, leaf_lo, leaf_hi,
               refs,  tris,    sorted_ids, node_first, node_refs,  grid,    root};

  PacketRays in = load_packet_rays(rays, ray_count, first);
  if (!packet_coherent(&in) || tri_count == 0) {
    for (uint k = 0; k < in.lanes; ++k) {  // one ray at a time
      float3 o, d;
      float tmin, tmax;
      load_ray(rays, first + k, &o, &d, &tmin, &tmax);
      float best_t = INFINITY, best_u = 0.0f, best_v = 0.0f;
      uint best = kNoChild;
      if (tri_count > 0) {
        best = kd_traverse(&kd, o, d, tmin, tmax, any_hit, &best_t, &best_u, &best_v);
      }
      write_hit(first + k, best, best_t, best_u, best_v, sorted_ids, mesh_tri_first, mesh_count,
                bytes, out_words);
    }
    return;
  }

  RayPacket p = make_packet(&in);
  PacketHits h = no_packet_hits();
  // trace_kd's 1 / d (the packet's box reciprocals are the BVH's safe ones).
  floatP ix = 1.0f / in.dx, iy = 1.0f / in.dy, iz = 1.0f / in.dz;
  floatP t_best = in.tmax;
  floatP inf = (floatP)(INFINITY);
  intP done = !(in.tmin <= in.tmax);  // no ray, an empty or NaN window

  floatP t0 = in.tmin, t1 = t_best;
  float3 root_lo = vload3(0, grid->bounds_lo), root_hi = vload3(0, grid->bounds_hi);
  done |= !clip_to_box_p(&p, ix, iy, iz, root_lo, root_hi, &t0, &t1);

  PacketEntry stack[kStackSize];
  uint top = 0;
  if (!all_lane(done)) {
    stack[0].ref = root;
    stack[0].t0 = done ? inf : t0;
    stack[0].t1 = t1;
    top = 1;
  }
  while (top > 0) {
    --top;
    uint ref = stack[top].ref;
    t0 = stack[top].t0;
    t1 = fmin(stack[top].t1, t_best);
    intP active = (t0 <= t1) & !done;
    bool gone = false;  // every lane finished inside a node list
    while (!ref_is_leaf(ref) && any_lane(active)) {
      // The box of the node's contents (trace_kd).
      uint ni = ref_index(ref);
      KdNode node = nodes[ni];
      if (node_clips(node)) {
        active &= clip_to_box_p(&p, ix, iy, iz, vload3(ni, node_lo), vload3(ni, node_hi), &t0, &t1);
        t0 = active ? t0 : inf;
        if (!any_lane(active)) break;
      }
      if (node_has_list(node)) {
        // Closest hits skip a listed triangle whose box misses the lanes' pieces
        // of ray in the node, as a leaf's (below): a hit it has lies in another
        // of the pieces its surface is stored at, which the lane enters.
        float3 seg_lo = (float3)(-INFINITY), seg_hi = (float3)(INFINITY);
        if (!any_hit) segment_box_p(&in, active, t0, fmin(t1, t_best), &seg_lo, &seg_hi);
        uint end = node_first[ref_index(ref) + 1];
        for (uint k = node_first[ref_index(ref)]; k < end; ++k) {
          uint r = node_refs[k];
          float3 a, b, c, tlo, thi;
          load_triangle(tris, r, &a, &b, &c);
          triangle_box(a, b, c, &tlo, &thi);
          if (any3((thi < seg_lo) | (tlo > seg_hi))) continue;
          intP hit = consider_vertices_p(&p, sorted_ids, r, a, b, c, active, &t_best, &h);
          if (any_hit) {
            done |= hit;
            active &= !hit;
            if (!any_lane(active)) break;
          }
        }
        t1 = fmin(t1, t_best);
        active &= t0 <= t1;
        if (!any_lane(active)) {
          gone = true;
          break;
        }
      }
      uint axis = node_axis(node);
      float plane = node.plane;
      floatP oa = axis == 0 ? p.ox : (axis == 1 ? p.oy : p.oz);
      floatP ia = axis == 0 ? ix : (axis == 1 ? iy : iz);
      float da = axis == 0 ? in.dx.s0 : (axis == 1 ? in.dy.s0 : in.dz.s0);  // one sign for all
      uint near = da > 0.0f ? node_left(node) : node_right(node);
      uint far = da > 0.0f ? node_right(node) : node_left(node);
      floatP tp = (plane - oa) * ia;
      floatP slack = crossing_slack(plane, oa, ia, tp);
      // trace_kd: near only when the crossing lies beyond the interval, far
      // only when before it, else both with the interval split there. The
      // split intervals equal the unsplit ones for near-only and far-only lanes.
      intP near_only = tp - slack > t1;
      intP far_only = !near_only & (tp + slack < t0);
      intP to_near = active & !far_only, to_far = active & !near_only;
      if (any_lane(to_far)) {
        if (!any_lane(to_near)) {
          ref = far;
          active = to_far;
          t0 = to_far ? t0 : inf;
          continue;
        }
        stack[top].ref = far;
        stack[top].t0 = to_far ? fmax(t0, tp - slack) : inf;
        stack[top].t1 = t1;
        ++top;
      }
      ref = near;
      active = to_near;
      t0 = to_near ? t0 : inf;
      t1 = fmin(t1, tp + slack);
    }
    if (gone || !any_lane(active)) continue;
    uint leaf = ref_index(ref);
    // The box of the leaf's contents (trace_kd).
    floatP b0 = t0, b1 = fmin(t1, t_best);
    active &= clip_to_box_p(&p, ix, iy, iz, vload3(leaf, leaf_lo), vload3(leaf, leaf_hi), &b0, &b1);
    if (!any_lane(active)) continue;
    // Closest hits: a triangle whose box misses every active lane's piece of
    // ray in the leaf is not hit there, and a hit it has elsewhere lies in a
    // leaf of its own that the lane enters (its region touches the triangle,
    // and intervals are conservative), so it is tested there and the closest
    // hit is the same. Any hit keeps trace_kd's order of tests.
    float3 seg_lo = (float3)(-INFINITY), seg_hi = (float3)(INFINITY);
    if (!any_hit) segment_box_p(&in, active, b0, b1, &seg_lo, &seg_hi);
    uint home_end = leaf_home[leaf + 1], foreign_begin = leaf_first[leaf];
    uint foreign_end = leaf_first[leaf + 1];
    uint total = home_end - leaf_home[leaf] + foreign_end - foreign_begin;
    prefetch_foreign(tris, refs, foreign_begin, foreign_end);
    for (uint i = 0; i < total; ++i) {
      uint home_i = leaf_home[leaf] + i;
      uint r = home_i < home_end ? home_i : refs[foreign_begin + (home_i - home_end)];
      float3 a, b, c, tlo, thi;
      load_triangle(tris, r, &a, &b, &c);
      triangle_box(a, b, c, &tlo, &thi);
      if (any3((thi < seg_lo) | (tlo > seg_hi))) continue;
      intP hit = consider_vertices_p(&p, sorted_ids, r, a, b, c, active, &t_best, &h);
      if (any_hit) {
        done |= hit;
        active &= !hit;
        if (!any_lane(active)) break;
      }
    }
  }

  write_packet_hits(first, in.lanes, &h, sorted_ids, mesh_tri_first, mesh_count, bytes, out_words);
}

// Ray packets (packet.cl) through the 4-wide BVH (bvh.cl). The classic masked packet traversal
// (Wald, Slusallek, Benthin, Wagner 2001): a node is entered when any lane's ray enters it, each
// stack entry keeps every lane's entry distance, and a lane whose own entry lies beyond its best
// hit sits the node out.
//
// Every lane computes exactly what trace_bvh.cl computes for its ray: the
// same conservative slab test and the same watertight triangle test
// (triangle_test.cl), operation for operation with FP_CONTRACT off, and a
// packet only adds boxes a lane would have pruned. Closest hits therefore do
// not depend on the packet width; any-hit answers report some hit of the
// lane's ray, and which one depends on the visiting order, as with any
// traversal order.
//
// A packet that is not coherent (packet_coherent) is traced one ray at a time
// with bvh_traverse: incoherent batches cost what they cost without packets,
// and zero direction components keep their flat slab test (trace_bvh.cl).

// Where each lane enters box `c` of the node (+inf when it misses or enters
// beyond its best hit): enter_boxes of trace_bvh.cl, per lane.
inline floatP enter_box_p(const RayPacket* p, float lx, float ly, float lz, float hx, float hy,
                          float hz, floatP t_far) {
  floatP tx0 = (lx - p->ox) * p->ix, tx1 = (hx - p->ox) * p->ix;
  floatP ty0 = (ly - p->oy) * p->iy, ty1 = (hy - p->oy) * p->iy;
  floatP tz0 = (lz - p->oz) * p->iz, tz1 = (hz - p->oz) * p->iz;
  floatP enter = max_p(max_p(min_p(tx0, tx1), min_p(ty0, ty1)), max_p(min_p(tz0, tz1), p->tmin));
  floatP leave = min_p(min_p(max_p(tx0, tx1), max_p(ty0, ty1)), min_p(max_p(tz0, tz1), t_far));
  leave += fabs(leave) * kWidening;
  enter -= fabs(enter) * kWidening;
  return enter <= leave ? enter : (floatP)(INFINITY);
}

__kernel void trace_bvh_packet(__global const float* rays, uint ray_count,
                               __global const Bvh4Node* nodes, __global const uint* leaf_home,
                               __global const float* tris, __global const uint* sorted_ids,
                               uint root, __global const uint* mesh_tri_first, uint mesh_count,
                               uint tri_count, uint any_hit, uint bytes, __global uint* out_words) {
  uint first = get_global_id(0) * kLanes;
  if (first >= ray_count) return;

  PacketRays in = load_packet_rays(rays, ray_count, first);
  if (!packet_coherent(&in) || tri_count == 0) {
    // One ray at a time.
    for (uint k = 0; k < in.lanes; ++k) {
      float3 o, d;
      float t0, t1;
      load_ray(rays, first + k, &o, &d, &t0, &t1);
      float t_best = t1, best_u = 0.0f, best_v = 0.0f;
      uint best = kNoChild;
      if (tri_count > 0) {
        best = bvh_traverse(o, d, t0, &t_best, &best_u, &best_v, any_hit, nodes, leaf_home, tris,
                            sorted_ids, root);
      }
      write_hit(first + k, best, t_best, best_u, best_v, sorted_ids, mesh_tri_first, mesh_count,
                bytes, out_words);
    }
    return;
  }

  RayPacket p = make_packet(&in);
  PacketHits h = no_packet_hits();
  floatP t_best = in.tmax;  // narrowed to each lane's best hit
  // Lanes with nothing (more) to do: no ray, an empty or NaN window (as
  // trace_bvh: no traversal), or with any-hit a hit found.
  intP done = !(p.tmin <= t_best);

  uint stack_ref[kStackSize * 3 + 4];
  floatP stack_t[kStackSize * 3 + 4];
  stack_ref[0] = root;
  stack_t[0] = p.tmin;
  uint top = 1;
  while (top > 0) {
    --top;
    uint ref = stack_ref[top];
    intP active = (stack_t[top] <= t_best) & !done;
    if (!any_lane(active)) continue;
    if (ref_is_leaf(ref)) {
      uint leaf = ref_index(ref);
      uint end = leaf_home[leaf + 1];
      for (uint r = leaf_home[leaf]; r < end; ++r) {
        intP hit = consider_triangle_p(&p, tris, sorted_ids, r, active, &t_best, &h);
        if (any_hit) {
          done |= hit;
          active &= !hit;
          if (!any_lane(active)) break;
        }
      }
      continue;
    }
    __global const Bvh4Node* node = nodes + ref_index(ref);
    float4 lx = node->lo_x, ly = node->lo_y, lz = node->lo_z;
    float4 hx = node->hi_x, hy = node->hi_y, hz = node->hi_z;
    uint4 child = node->child;
    floatP e0 = enter_box_p(&p, lx.x, ly.x, lz.x, hx.x, hy.x, hz.x, t_best);
    floatP e1 = enter_box_p(&p, lx.y, ly.y, lz.y, hx.y, hy.y, hz.y, t_best);
    floatP e2 = enter_box_p(&p, lx.z, ly.z, lz.z, hx.z, hy.z, hz.z, t_best);
    floatP e3 = enter_box_p(&p, lx.w, ly.w, lz.w, hx.w, hy.w, hz.w, t_best);
    floatP inf = (floatP)(INFINITY);
    e0 = active ? e0 : inf;
    e1 = active ? e1 : inf;
    e2 = active ? e2 : inf;
    e3 = active ? e3 : inf;
    // Children ordered by the packet's nearest entry, pushed far to near.
    float t0 = hmin_p(e0), t1 = hmin_p(e1), t2 = hmin_p(e2), t3 = hmin_p(e3);
    uint c0 = 0, c1 = 1, c2 = 2, c3 = 3;
    kCompareSwap(0, 1);
    kCompareSwap(2, 3);
    kCompareSwap(0, 2);
    kCompareSwap(1, 3);
    kCompareSwap(1, 2);
    floatP entries[4] = {e0, e1, e2, e3};
    uint refs[4] = {child.x, child.y, child.z, child.w};
    if (t3 != INFINITY) {
      stack_ref[top] = refs[c3];
      stack_t[top++] = entries[c3];
    }
    if (t2 != INFINITY) {
      stack_ref[top] = refs[c2];
      stack_t[top++] = entries[c2];
    }
    if (t1 != INFINITY) {
      stack_ref[top] = refs[c1];
      stack_t[top++] = entries[c1];
    }
    if (t0 != INFINITY) {
      stack_ref[top] = refs[c0];
      stack_t[top++] = entries[c0];
    }
  }

  write_packet_hits(first, in.lanes, &h, sorted_ids, mesh_tri_first, mesh_count, bytes, out_words);
}

// Ray packets through the 4-wide BVH (bvh.cl): one work-item traces
// PATHKD_PACKET (8 or 16) consecutive rays of the batch, one per lane of
// OpenCL vectors, so that the CPU's vector units run the box and triangle
// tests of all lanes at once (PoCL does not vectorize a traversal loop across
// work-items, see engine/README). The classic masked packet traversal (Wald,
// Slusallek, Benthin, Wagner 2001): a node is entered when any lane's ray
// enters it, each stack entry keeps every lane's entry distance, and a lane
// whose own entry lies beyond its best hit sits the node out.
//
// Every lane computes exactly what trace_bvh.cl computes for its ray: the
// same conservative slab test and the same watertight triangle test
// (triangle_test.cl), operation for operation with FP_CONTRACT off, and a
// packet only adds boxes a lane would have pruned. Closest hits therefore do
// not depend on the packet width; any-hit answers report some hit of the
// lane's ray, and which one depends on the visiting order, as with any
// traversal order.
//
// Packets whose rays point into different octants go nowhere together: such
// a work-item traces its rays one by one with bvh_traverse (incoherent
// batches cost what they cost without packets), as it does a packet with a
// ray whose direction has a zero component (the flat slab test of
// trace_bvh.cl, kept out of the packet's box test).

#ifndef PATHKD_PACKET
#define PATHKD_PACKET 8
#endif
#define kLanes PATHKD_PACKET
#define PK_CAT2(a, b) a##b
#define PK_CAT(a, b) PK_CAT2(a, b)
#define floatP PK_CAT(float, PATHKD_PACKET)
#define intP PK_CAT(int, PATHKD_PACKET)
#define uintP PK_CAT(uint, PATHKD_PACKET)
#define vloadP PK_CAT(vload, PATHKD_PACKET)
#define vstoreP PK_CAT(vstore, PATHKD_PACKET)
#define convert_uintP PK_CAT(convert_uint, PATHKD_PACKET)
#ifdef PATHKD_HAS_FP64
#define doubleP PK_CAT(double, PATHKD_PACKET)
#define longP PK_CAT(long, PATHKD_PACKET)
#define convert_doubleP PK_CAT(convert_double, PATHKD_PACKET)
#define convert_floatP PK_CAT(convert_float, PATHKD_PACKET)
#define convert_intP PK_CAT(convert_int, PATHKD_PACKET)
#endif

// A vector of F(lane, a) for every lane.
#if PATHKD_PACKET == 16
#define PK_LANES(F, a)                                                                      \
  (floatP)(F(0, a), F(1, a), F(2, a), F(3, a), F(4, a), F(5, a), F(6, a), F(7, a), F(8, a), \
           F(9, a), F(10, a), F(11, a), F(12, a), F(13, a), F(14, a), F(15, a))
#define PK_LANES_INT (intP)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
#else
#define PK_LANES(F, a) \
  (floatP)(F(0, a), F(1, a), F(2, a), F(3, a), F(4, a), F(5, a), F(6, a), F(7, a))
#define PK_LANES_INT (intP)(0, 1, 2, 3, 4, 5, 6, 7)
#endif

// The lanes' rays, one vector per quantity.
typedef struct {
  floatP ox, oy, oz;  // origin
  floatP ix, iy, iz;  // safe reciprocal direction (box test)
  floatP tmin;        // window start
  floatP sx, sy, sz;  // the sheared frame of make_ray_frame
  intP kx, ky, kz;    // its axis permutation, per lane
  // When every lane has the same permutation (nearly every coherent packet):
  // that permutation, and the origin in its order.
  bool uniform;
  uint ukx, uky, ukz;
  floatP okx, oky, okz;
#ifdef PATHKD_HAS_FP64
  doubleP dx, dy, dz;  // direction, for t in double
#endif
} RayPacket;

inline floatP min_p(floatP a, floatP b) { return a < b ? a : b; }
inline floatP max_p(floatP a, floatP b) { return a > b ? a : b; }

// Smallest lane (no NaN reaches it).
inline float hmin_p(floatP v) {
#if PATHKD_PACKET == 16
  float8 a = v.lo < v.hi ? v.lo : v.hi;
#else
  float8 a = v;
#endif
  float4 b = a.lo < a.hi ? a.lo : a.hi;
  float2 c = b.lo < b.hi ? b.lo : b.hi;
  return c.x < c.y ? c.x : c.y;
}

// Component `axis` (per lane 0, 1 or 2) of the vector (x, y, z).
inline floatP pick_axis_p(intP axis, floatP x, floatP y, floatP z) {
  return axis == 0 ? x : (axis == 1 ? y : z);
}

// make_ray_frame and safe_reciprocal of trace_bvh.cl for every lane at once:
// the same operations, so the same values.
inline RayPacket make_packet(floatP ox, floatP oy, floatP oz, floatP dx, floatP dy, floatP dz,
                             floatP tmin) {
  RayPacket p;
  p.ox = ox;
  p.oy = oy;
  p.oz = oz;
  p.tmin = tmin;
  floatP big = (floatP)(0x1.0p100f), tiny = (floatP)(0x1.0p-100f);
  p.ix = fabs(dx) < tiny ? copysign(big, dx) : 1.0f / dx;
  p.iy = fabs(dy) < tiny ? copysign(big, dy) : 1.0f / dy;
  p.iz = fabs(dz) < tiny ? copysign(big, dz) : 1.0f / dz;
  floatP ax = fabs(dx), ay = fabs(dy), az = fabs(dz);
  intP zero = (intP)(0), one = (intP)(1), two = (intP)(2);
  intP kz = ax > ay ? (ax > az ? zero : two) : (ay > az ? one : two);
  intP kx = kz == 2 ? zero : kz + 1;
  intP ky = kx == 2 ? zero : kx + 1;
  floatP dkz = pick_axis_p(kz, dx, dy, dz);
  intP flip = dkz < 0.0f;
  intP swapped = flip ? ky : kx;
  ky = flip ? kx : ky;
  kx = swapped;
  p.kx = kx;
  p.ky = ky;
  p.kz = kz;
  p.sx = pick_axis_p(kx, dx, dy, dz) / dkz;
  p.sy = pick_axis_p(ky, dx, dy, dz) / dkz;
  p.sz = 1.0f / dkz;
  p.uniform = all(kx == kx.s0) && all(ky == ky.s0) && all(kz == kz.s0);
  p.ukx = (uint)kx.s0;
  p.uky = (uint)ky.s0;
  p.ukz = (uint)kz.s0;
  p.okx = pick_axis_p(kx, ox, oy, oz);
  p.oky = pick_axis_p(ky, ox, oy, oz);
  p.okz = pick_axis_p(kz, ox, oy, oz);
#ifdef PATHKD_HAS_FP64
  p.dx = convert_doubleP(dx);
  p.dy = convert_doubleP(dy);
  p.dz = convert_doubleP(dz);
#endif
  return p;
}

// Vertex v relative to each lane's origin, in the lane's axis order (x, y,
// z of the sheared frame): get_axis(v - org, k) as intersect_triangle takes it.
inline void relative_p(const RayPacket* p, float3 v, floatP* rx, floatP* ry, floatP* rz) {
  if (p->uniform) {
    *rx = get_axis(v, p->ukx) - p->okx;
    *ry = get_axis(v, p->uky) - p->oky;
    *rz = get_axis(v, p->ukz) - p->okz;
    return;
  }
  floatP a0 = v.x - p->ox, a1 = v.y - p->oy, a2 = v.z - p->oz;
  *rx = pick_axis_p(p->kx, a0, a1, a2);
  *ry = pick_axis_p(p->ky, a0, a1, a2);
  *rz = pick_axis_p(p->kz, a0, a1, a2);
}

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

// intersect_triangle (triangle_test.cl) for every lane in `active`: returns
// the lanes hit within [tmin, t_best] and their t, u, v.
inline intP intersect_triangle_p(const RayPacket* p, float3 v0, float3 v1, float3 v2, floatP t_best,
                                 intP active, floatP* t_out, floatP* u_out, floatP* v_out) {
  floatP Akx, Aky, Az, Bkx, Bky, Bz, Ckx, Cky, Cz;
  relative_p(p, v0, &Akx, &Aky, &Az);
  relative_p(p, v1, &Bkx, &Bky, &Bz);
  relative_p(p, v2, &Ckx, &Cky, &Cz);
  floatP Ax = Akx - p->sx * Az, Ay = Aky - p->sy * Az;
  floatP Bx = Bkx - p->sx * Bz, By = Bky - p->sy * Bz;
  floatP Cx = Ckx - p->sx * Cz, Cy = Cky - p->sy * Cz;
  floatP U = Cx * By - Cy * Bx;
  floatP V = Ax * Cy - Ay * Cx;
  floatP W = Bx * Ay - By * Ax;
#ifdef PATHKD_HAS_FP64
  intP zero = (U == 0.0f) | (V == 0.0f) | (W == 0.0f);
  if (any(zero & active)) {
    doubleP dAx = convert_doubleP(Ax), dAy = convert_doubleP(Ay);
    doubleP dBx = convert_doubleP(Bx), dBy = convert_doubleP(By);
    doubleP dCx = convert_doubleP(Cx), dCy = convert_doubleP(Cy);
    floatP U2 = convert_floatP(dCx * dBy - dCy * dBx);
    floatP V2 = convert_floatP(dAx * dCy - dAy * dCx);
    floatP W2 = convert_floatP(dBx * dAy - dBy * dAx);
    U = zero ? U2 : U;
    V = zero ? V2 : V;
    W = zero ? W2 : W;
  }
#endif
  intP hit =
      active & !(((U < 0.0f) | (V < 0.0f) | (W < 0.0f)) & ((U > 0.0f) | (V > 0.0f) | (W > 0.0f)));
  floatP det = U + V + W;
  hit &= det != 0.0f;
  if (!any(hit)) return hit;
  floatP rcp = 1.0f / det;
  floatP u = U * rcp, v = V * rcp, w = W * rcp;
#ifdef PATHKD_HAS_FP64
  double3 p0 = convert_double3(v0);
  double3 e1 = convert_double3(v1) - p0, e2 = convert_double3(v2) - p0;
  double3 n = cross(e1, e2);
  doubleP ax = p0.x - convert_doubleP(p->ox), ay = p0.y - convert_doubleP(p->oy),
          az = p0.z - convert_doubleP(p->oz);
  doubleP num = n.x * ax + n.y * ay + n.z * az;
  doubleP den = n.x * p->dx + n.y * p->dy + n.z * p->dz;
  hit &= convert_intP(den != 0.0);
  doubleP td = num / den;
  double3 ae1 = fabs(e1), ae2 = fabs(e2);
  doubleP err = (ae1.x + ae1.y + ae1.z) * (ae2.x + ae2.y + ae2.z) *
                (fabs(ax) + fabs(ay) + fabs(az)) / fabs(den) * 0x1.0p-48;
  doubleP tmin_d = convert_doubleP(p->tmin);
  hit &= convert_intP(td >= tmin_d - err);
  floatP t = convert_floatP(fmax(td, tmin_d));
  hit &= t <= t_best;
#else
  floatP t = (u * Az + v * Bz + w * Cz) * p->sz;
  hit &= (t >= p->tmin) & (t <= t_best);
#endif
  *t_out = t;
  *u_out = v;
  *v_out = w;
  return hit;
}

__kernel void trace_bvh_packet(__global const float* rays, uint ray_count,
                               __global const Bvh4Node* nodes, __global const uint* leaf_home,
                               __global const float* tris, __global const uint* sorted_ids,
                               uint root, __global const uint* mesh_tri_first, uint mesh_count,
                               uint tri_count, uint any_hit, uint bytes, __global uint* out_words) {
  uint first = get_global_id(0) * kLanes;
  if (first >= ray_count) return;
  uint lanes = min(ray_count - first, (uint)kLanes);

  // The lanes' rays, one vector per quantity, gathered straight from the
  // batch (through private arrays, the vectors stalled on store forwarding).
  // A lane past the batch's end repeats its last ray and is marked done.
  uint last = ray_count - 1;
#define PK_RAY_FIELD(k, f) rays[8 * min(first + (k), last) + (f)]
  floatP ox = PK_LANES(PK_RAY_FIELD, 0), oy = PK_LANES(PK_RAY_FIELD, 1),
         oz = PK_LANES(PK_RAY_FIELD, 2), tmin = PK_LANES(PK_RAY_FIELD, 3);
  floatP dx = PK_LANES(PK_RAY_FIELD, 4), dy = PK_LANES(PK_RAY_FIELD, 5),
         dz = PK_LANES(PK_RAY_FIELD, 6), tmax = PK_LANES(PK_RAY_FIELD, 7);
#undef PK_RAY_FIELD
  intP octant = (dx < 0.0f ? (intP)(1) : (intP)(0)) | (dy < 0.0f ? (intP)(2) : (intP)(0)) |
                (dz < 0.0f ? (intP)(4) : (intP)(0));
  intP lane = PK_LANES_INT;
  intP missing = lane >= (int)lanes;
  tmin = missing ? (floatP)(INFINITY) : tmin;
  tmax = missing ? (floatP)(-INFINITY) : tmax;

  // Diverging directions, or a zero direction component (whose slabs
  // bvh_traverse tests on their own): one ray at a time.
  intP zero_dir = (dx == 0.0f) | (dy == 0.0f) | (dz == 0.0f);
  if (!all(octant == octant.s0) || any(zero_dir) || tri_count == 0) {
    for (uint k = 0; k < lanes; ++k) {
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

  RayPacket p = make_packet(ox, oy, oz, dx, dy, dz, tmin);
  floatP t_best = tmax;  // narrowed to each lane's best hit
  floatP best_t = (floatP)(INFINITY), best_u = (floatP)(0.0f), best_v = (floatP)(0.0f);
  uintP best = (uintP)(kNoChild), best_id = (uintP)(kNoChild);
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
    if (!any(active)) continue;
    if (ref_is_leaf(ref)) {
      uint leaf = ref_index(ref);
      uint end = leaf_home[leaf + 1];
      for (uint r = leaf_home[leaf]; r < end; ++r) {
        float3 a, b, c;
        load_triangle(tris, r, &a, &b, &c);
        floatP t, u, v;
        intP hit = intersect_triangle_p(&p, a, b, c, t_best, active, &t, &u, &v);
        if (!any(hit)) continue;
        // The smaller id wins a tie, as in consider_triangle.
        uint id = sorted_ids[r];
        hit &= (best == kNoChild) | (t < best_t) | (id < best_id);
        best_t = hit ? t : best_t;
        t_best = hit ? t : t_best;
        best_u = hit ? u : best_u;
        best_v = hit ? v : best_v;
        best = hit ? (uintP)(r) : best;
        best_id = hit ? (uintP)(id) : best_id;
        if (any_hit) {
          done |= hit;
          active &= !hit;
          if (!any(active)) break;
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

  float out_t[kLanes], out_u[kLanes], out_v[kLanes];
  uint out_best[kLanes];
  vstoreP(best_t, 0, out_t);
  vstoreP(best_u, 0, out_u);
  vstoreP(best_v, 0, out_v);
  vstoreP(best, 0, out_best);
  for (uint k = 0; k < lanes; ++k) {
    write_hit(first + k, out_best[k], out_t[k], out_u[k], out_v[k], sorted_ids, mesh_tri_first,
              mesh_count, bytes, out_words);
  }
}

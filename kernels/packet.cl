// Ray packets: PATHKD_PACKET (8 or 16) consecutive rays of a batch traced by
// one work-item, one per lane of OpenCL vectors, so that the CPU's vector
// units run the box, slab and triangle tests of all lanes at once (PoCL does
// not vectorize a traversal loop across work-items, see engine/README). The
// lanes' rays, their sheared frames and the packet form of the watertight
// triangle test, shared by trace_bvh_packet.cl and trace_kd_packet.cl.
//
// Every lane computes exactly what the one-ray test of triangle_test.cl
// computes for its ray, operation for operation with FP_CONTRACT off, so a
// lane's hits do not depend on the packet it is traced in.

#ifndef PATHKD_PACKET
#define PATHKD_PACKET 8
#endif
#define kLanes PATHKD_PACKET
#define PK_CAT2(a, b) a##b
#define PK_CAT(a, b) PK_CAT2(a, b)
#define floatP PK_CAT(float, PATHKD_PACKET)
#define intP PK_CAT(int, PATHKD_PACKET)
#define uintP PK_CAT(uint, PATHKD_PACKET)
#define vstoreP PK_CAT(vstore, PATHKD_PACKET)
#define vloadP PK_CAT(vload, PATHKD_PACKET)
#ifdef PATHKD_HAS_FP64
#define doubleP PK_CAT(double, PATHKD_PACKET)
#define convert_doubleP PK_CAT(convert_double, PATHKD_PACKET)
#define convert_floatP PK_CAT(convert_float, PATHKD_PACKET)
#define convert_intP PK_CAT(convert_int, PATHKD_PACKET)
#endif

// Whether any lane / every lane of a mask is set (its sign bit, as any() and
// all() read it). On x86 with AVX one vmovmskps per 8 lanes: PoCL's any()
// and all() reduce the lanes with a test and a branch for each pair, and the
// packet traversals ask at every node.
#if defined(__AVX__) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_movmskps256)
#define PATHKD_LANE_MASKS 1
#endif
#endif
#ifdef PATHKD_LANE_MASKS
#if PATHKD_PACKET == 16
inline int lane_bits(intP m) {
  return __builtin_ia32_movmskps256(as_float8(m.lo)) |
         (__builtin_ia32_movmskps256(as_float8(m.hi)) << 8);
}
#else
inline int lane_bits(intP m) { return __builtin_ia32_movmskps256(as_float8(m)); }
#endif
inline bool any_lane(intP m) { return lane_bits(m) != 0; }
inline bool all_lane(intP m) { return lane_bits(m) == (1 << kLanes) - 1; }
#else
inline bool any_lane(intP m) { return any(m) != 0; }
inline bool all_lane(intP m) { return all(m) != 0; }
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

// A packet's rays as loaded: one vector per quantity. A lane past the
// batch's end repeats the batch's last ray with an empty window.
typedef struct {
  floatP ox, oy, oz, tmin, dx, dy, dz, tmax;
  uint lanes;  // rays of the batch in this packet
} PacketRays;

// Gathered straight from the batch into vectors (through private arrays, the
// vectors stalled on store forwarding).
inline PacketRays load_packet_rays(__global const float* rays, uint ray_count, uint first) {
  PacketRays in;
  uint last = ray_count - 1;
  in.lanes = min(ray_count - first, (uint)kLanes);
#define PK_RAY_FIELD(k, f) rays[8 * min(first + (k), last) + (f)]
  in.ox = PK_LANES(PK_RAY_FIELD, 0);
  in.oy = PK_LANES(PK_RAY_FIELD, 1);
  in.oz = PK_LANES(PK_RAY_FIELD, 2);
  in.tmin = PK_LANES(PK_RAY_FIELD, 3);
  in.dx = PK_LANES(PK_RAY_FIELD, 4);
  in.dy = PK_LANES(PK_RAY_FIELD, 5);
  in.dz = PK_LANES(PK_RAY_FIELD, 6);
  in.tmax = PK_LANES(PK_RAY_FIELD, 7);
#undef PK_RAY_FIELD
  intP missing = PK_LANES_INT >= (int)in.lanes;
  in.tmin = missing ? (floatP)(INFINITY) : in.tmin;
  in.tmax = missing ? (floatP)(-INFINITY) : in.tmax;
  return in;
}

// Whether the rays go through the structure together: every direction in
// one octant (so a kd plane is crossed in one order by all), and no zero
// component (whose slab tests the one-ray traversals handle on their own).
inline bool packet_coherent(const PacketRays* in) {
  intP octant = (in->dx < 0.0f ? (intP)(1) : (intP)(0)) | (in->dy < 0.0f ? (intP)(2) : (intP)(0)) |
                (in->dz < 0.0f ? (intP)(4) : (intP)(0));
  intP zero = (in->dx == 0.0f) | (in->dy == 0.0f) | (in->dz == 0.0f);
  return all(octant == octant.s0) && !any(zero);
}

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

// Largest lane (no NaN reaches it).
inline float hmax_p(floatP v) {
#if PATHKD_PACKET == 16
  float8 a = v.lo > v.hi ? v.lo : v.hi;
#else
  float8 a = v;
#endif
  float4 b = a.lo > a.hi ? a.lo : a.hi;
  float2 c = b.lo > b.hi ? b.lo : b.hi;
  return c.x > c.y ? c.x : c.y;
}

// Component `axis` (per lane 0, 1 or 2) of the vector (x, y, z).
inline floatP pick_axis_p(intP axis, floatP x, floatP y, floatP z) {
  return axis == 0 ? x : (axis == 1 ? y : z);
}

// make_ray_frame and safe_reciprocal of trace_bvh.cl for every lane at once:
// the same operations, so the same values.
inline RayPacket make_packet(const PacketRays* in) {
  floatP ox = in->ox, oy = in->oy, oz = in->oz, dx = in->dx, dy = in->dy, dz = in->dz;
  floatP tmin = in->tmin;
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

#ifdef PATHKD_HAS_FP64
// The lanes' edge functions where nU, nV or nW says a float one cannot be
// trusted, replaced by exact_edges (triangle_test.cl) of that lane's ray, as
// the one-ray test replaces them (rare: a ray within rounding of an edge).
inline void exact_edges_p(const RayPacket* p, float3 v0, float3 v1, float3 v2, intP nU, intP nV,
                          intP nW, floatP* U, floatP* V, floatP* W) {
  float u[kLanes], v[kLanes], w[kLanes], ox[kLanes], oy[kLanes], oz[kLanes];
  double dx[kLanes], dy[kLanes], dz[kLanes];
  int a[kLanes], b[kLanes], c[kLanes], kx[kLanes], ky[kLanes], kz[kLanes];
  vstoreP(*U, 0, u);
  vstoreP(*V, 0, v);
  vstoreP(*W, 0, w);
  vstoreP(nU, 0, a);
  vstoreP(nV, 0, b);
  vstoreP(nW, 0, c);
  vstoreP(p->ox, 0, ox);
  vstoreP(p->oy, 0, oy);
  vstoreP(p->oz, 0, oz);
  vstoreP(p->dx, 0, dx);
  vstoreP(p->dy, 0, dy);
  vstoreP(p->dz, 0, dz);
  vstoreP(p->kx, 0, kx);
  vstoreP(p->ky, 0, ky);
  vstoreP(p->kz, 0, kz);
  for (uint k = 0; k < kLanes; ++k) {
    if (!(a[k] | b[k] | c[k])) continue;
    double3 e = exact_edges((double3)((double)ox[k], (double)oy[k], (double)oz[k]),
                            (double3)(dx[k], dy[k], dz[k]),
                            (uint4)((uint)kx[k], (uint)ky[k], (uint)kz[k], 3u), v0, v1, v2);
    if (a[k]) u[k] = (float)e.x;
    if (b[k]) v[k] = (float)e.y;
    if (c[k]) w[k] = (float)e.z;
  }
  *U = vloadP(0, u);
  *V = vloadP(0, v);
  *W = vloadP(0, w);
}
#endif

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
  // The one-ray test's error bounds, lane by lane (the same operations),
  // after its cheaper bound on all three.
  floatP R = max_p(max_p(max_p(max_p(fabs(Akx), fabs(Aky)), max_p(fabs(Az), fabs(Bkx))),
                         max_p(max_p(fabs(Bky), fabs(Bz)), max_p(fabs(Ckx), fabs(Cky)))),
                   fabs(Cz));
  floatP aAx = fabs(Ax), aAy = fabs(Ay), aBx = fabs(Bx), aBy = fabs(By), aCx = fabs(Cx),
         aCy = fabs(Cy);
  floatP S = max_p(max_p(max_p(aAx, aAy), max_p(aBx, aBy)), max_p(aCx, aCy));
  floatP smallest = min_p(min_p(fabs(U), fabs(V)), fabs(W));
  if (any_lane(active & (smallest <= kEdgeError * 8.0f * (R * S)))) {
    floatP asx = fabs(p->sx), asy = fabs(p->sy);
    floatP mAx = fabs(Akx) + asx * fabs(Az), mAy = fabs(Aky) + asy * fabs(Az);
    floatP mBx = fabs(Bkx) + asx * fabs(Bz), mBy = fabs(Bky) + asy * fabs(Bz);
    floatP mCx = fabs(Ckx) + asx * fabs(Cz), mCy = fabs(Cky) + asy * fabs(Cz);
    intP nU =
        active & (fabs(U) <= kEdgeError * ((mCx * aBy + mBx * aCy) + (mCy * aBx + mBy * aCx)));
    intP nV =
        active & (fabs(V) <= kEdgeError * ((mAx * aCy + mCx * aAy) + (mAy * aCx + mCy * aAx)));
    intP nW =
        active & (fabs(W) <= kEdgeError * ((mBx * aAy + mAx * aBy) + (mBy * aAx + mAy * aBx)));
    if (any_lane(nU | nV | nW)) exact_edges_p(p, v0, v1, v2, nU, nV, nW, &U, &V, &W);
  }
#endif
  intP hit =
      active & !(((U < 0.0f) | (V < 0.0f) | (W < 0.0f)) & ((U > 0.0f) | (V > 0.0f) | (W > 0.0f)));
  floatP det = U + V + W;
  hit &= det != 0.0f;
  if (!any_lane(hit)) return hit;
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

// Each lane's closest hit so far.
typedef struct {
  floatP t, u, v;
  uintP best;  // sorted position, kNoChild for none yet
  uintP id;    // its global id, for the tie-break
} PacketHits;

inline PacketHits no_packet_hits(void) {
  PacketHits h;
  h.t = (floatP)(INFINITY);
  h.u = h.v = (floatP)(0.0f);
  h.best = h.id = (uintP)(kNoChild);
  return h;
}

// consider_triangle (triangle_test.cl) for the active lanes: tests sorted
// triangle r, keeps it where it is closer (equal t: the smaller id), narrows
// those lanes' t_best, and returns the lanes where r became the best.
inline intP consider_vertices_p(const RayPacket* p, __global const uint* sorted_ids, uint r,
                                float3 a, float3 b, float3 c, intP active, floatP* t_best,
                                PacketHits* h) {
  floatP t, u, v;
  intP hit = intersect_triangle_p(p, a, b, c, *t_best, active, &t, &u, &v);
  if (!any_lane(hit)) return hit;
  uint id = sorted_ids[r];
  hit &= (h->best == kNoChild) | (t < h->t) | (id < h->id);
  h->t = hit ? t : h->t;
  *t_best = hit ? t : *t_best;
  h->u = hit ? u : h->u;
  h->v = hit ? v : h->v;
  h->best = hit ? (uintP)(r) : h->best;
  h->id = hit ? (uintP)(id) : h->id;
  return hit;
}

inline intP consider_triangle_p(const RayPacket* p, __global const float* tris,
                                __global const uint* sorted_ids, uint r, intP active,
                                floatP* t_best, PacketHits* h) {
  float3 a, b, c;
  load_triangle(tris, r, &a, &b, &c);
  return consider_vertices_p(p, sorted_ids, r, a, b, c, active, t_best, h);
}

// The box holding every active lane's ray over [t0, t1], each end o + t d
// widened by 2^-20 of |o| + |t| |d| (its rounding is under 2^-23 of that).
// t0 and t1 are finite on the active lanes.
inline void segment_box_p(const PacketRays* in, intP active, floatP t0, floatP t1, float3* lo,
                          float3* hi) {
  floatP at = fabs(t0) > fabs(t1) ? fabs(t0) : fabs(t1);
  floatP inf = (floatP)(INFINITY);
#define PK_SEGMENT_AXIS(o, d, l, h)                      \
  {                                                      \
    floatP e0 = o + t0 * d, e1 = o + t1 * d;             \
    floatP m = 0x1.0p-20f * (fabs(o) + at * fabs(d));    \
    l = hmin_p(active ? (e0 < e1 ? e0 : e1) - m : inf);  \
    h = hmax_p(active ? (e0 > e1 ? e0 : e1) + m : -inf); \
  }
  float lx, ly, lz, hx, hy, hz;
  PK_SEGMENT_AXIS(in->ox, in->dx, lx, hx);
  PK_SEGMENT_AXIS(in->oy, in->dy, ly, hy);
  PK_SEGMENT_AXIS(in->oz, in->dz, lz, hz);
#undef PK_SEGMENT_AXIS
  *lo = (float3)(lx, ly, lz);
  *hi = (float3)(hx, hy, hz);
}

// write_hit for each ray of the packet.
inline void write_packet_hits(uint first, uint lanes, const PacketHits* h,
                              __global const uint* sorted_ids, __global const uint* mesh_tri_first,
                              uint mesh_count, uint bytes, __global uint* out_words) {
  float out_t[kLanes], out_u[kLanes], out_v[kLanes];
  uint out_best[kLanes];
  vstoreP(h->t, 0, out_t);
  vstoreP(h->u, 0, out_u);
  vstoreP(h->v, 0, out_v);
  vstoreP(h->best, 0, out_best);
  for (uint k = 0; k < lanes; ++k) {
    write_hit(first + k, out_best[k], out_t[k], out_u[k], out_v[k], sorted_ids, mesh_tri_first,
              mesh_count, bytes, out_words);
  }
}

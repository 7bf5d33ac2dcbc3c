// The ray/triangle test shared by both traversals (trace_kd.cl, trace_bvh.cl):
// a watertight test (Woop, Benthin, Wald, JCGT 2013): edge functions in a
// ray-aligned sheared space, so a ray through a shared edge or vertex hits at
// least one of the triangles that meet there; the closest-hit bookkeeping with
// its tie-break; and the output record.

// Watertightness rests on each edge function being evaluated the same way for
// both triangles sharing the edge: fusing a*b - c*d into an FMA rounds the two
// products differently and lets a ray slip through the edge.
#pragma OPENCL FP_CONTRACT OFF

#ifdef cl_khr_fp64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define PATHKD_HAS_FP64 1
#endif

typedef struct {
  float3 org;
  float tmin;
  float tmax;
  uint4 perm;  // (kx, ky, kz, 3): shuffles a vertex into the ray's axis order (kz: the
               // direction's largest component, kx and ky keeping the winding)
  float sx, sy, sz;
#ifdef PATHKD_HAS_FP64
  double3 dir_d;  // the direction, for t in double
#endif
} RayFrame;

inline RayFrame make_ray_frame(float3 o, float3 d, float tmin, float tmax) {
  RayFrame f;
  f.org = o;
#ifdef PATHKD_HAS_FP64
  f.dir_d = convert_double3(d);
#endif
  f.tmin = tmin;
  f.tmax = tmax;
  float3 ad = fabs(d);
  uint kz = (ad.x > ad.y) ? ((ad.x > ad.z) ? 0u : 2u) : ((ad.y > ad.z) ? 1u : 2u);
  uint kx = kz == 2u ? 0u : kz + 1u;
  uint ky = kx == 2u ? 0u : kx + 1u;
  if (get_axis(d, kz) < 0.0f) {
    uint t = kx;
    kx = ky;
    ky = t;
  }
  f.perm = (uint4)(kx, ky, kz, 3u);
  float dz = get_axis(d, kz);
  f.sx = get_axis(d, kx) / dz;
  f.sy = get_axis(d, ky) / dz;
  f.sz = 1.0f / dz;
  return f;
}

#ifdef PATHKD_HAS_FP64
inline double pick_axis_d(double3 v, uint k) { return k == 0u ? v.x : (k == 1u ? v.y : v.z); }

// The three edge functions (U, V, W) of intersect_triangle in double, from the
// vertices themselves: translated, sheared and multiplied in double, with the
// frame's axis order perm and the direction d. Differences of floats are
// exact in double, so the only errors are the shear's and the products'
// roundings, 2^-50 or so of the float test's own: a ray that misses an edge by
// a sixteenth of a float ulp (one did on the benchmark's slivers) is told
// apart. The packet test (packet.cl) calls it too, lane by lane, so both
// give the same bits.
inline double3 exact_edges(double3 o, double3 d, uint4 perm, float3 v0, float3 v1, float3 v2) {
  double dz = pick_axis_d(d, perm.z);
  double sx = pick_axis_d(d, perm.x) / dz, sy = pick_axis_d(d, perm.y) / dz;
  double3 a = convert_double3(v0) - o, b = convert_double3(v1) - o, c = convert_double3(v2) - o;
  double Az = pick_axis_d(a, perm.z), Bz = pick_axis_d(b, perm.z), Cz = pick_axis_d(c, perm.z);
  double Ax = pick_axis_d(a, perm.x) - sx * Az, Ay = pick_axis_d(a, perm.y) - sy * Az;
  double Bx = pick_axis_d(b, perm.x) - sx * Bz, By = pick_axis_d(b, perm.y) - sy * Bz;
  double Cx = pick_axis_d(c, perm.x) - sx * Cz, Cy = pick_axis_d(c, perm.y) - sy * Cz;
  return (double3)(Cx * By - Cy * Bx, Ax * Cy - Ay * Cx, Bx * Ay - By * Ax);
}
#endif

// A bound on a float edge function's error against exact arithmetic on the
// same float inputs. The sheared coordinates carry the rounding of the
// translation and shear before their cancellation, about FLT_EPSILON times
// m = |k| + |s z| (the magnitudes the shear subtracts), so the edge function
// px qy - py qx of vertices p and q errs by about 4 FLT_EPSILON (m_px |q_y| +
// m_qx |p_y| + m_py |q_x| + m_qy |p_x|), its own products and difference
// adding less. The bound is 2^-20 (8 FLT_EPSILON) times that sum, added in an
// order that does not depend on which vertex is p (both triangles on an edge
// compute the same bound). An edge function within it has no sign the float
// test can trust. Measured: Precision.RaysGrazingSliverEdgesTakeTheExactSide
// (rays a billionth either side of sliver edges) passes with 2^-23 and fails
// with 2^-24, so this bound holds a factor of 8 over the rounding seen.
#define kEdgeError 0x1.0p-20f

// Watertight test; on a hit with t in [tmin, t_best] writes t, u, v.
inline bool intersect_triangle(const RayFrame* f, float3 v0, float3 v1, float3 v2, float t_best,
                               float* t_out, float* u_out, float* v_out) {
  // The vertices relative to the origin in the ray's axis order (one shuffle
  // each instead of selecting every component by axis).
  float4 A = permute_axes((float4)(v0 - f->org, 0.0f), f->perm);
  float4 B = permute_axes((float4)(v1 - f->org, 0.0f), f->perm);
  float4 C = permute_axes((float4)(v2 - f->org, 0.0f), f->perm);
  float Az = A.z, Bz = B.z, Cz = C.z;
  float Ax = A.x - f->sx * Az, Ay = A.y - f->sy * Az;
  float Bx = B.x - f->sx * Bz, By = B.y - f->sy * Bz;
  float Cx = C.x - f->sx * Cz, Cy = C.y - f->sy * Cz;
  float U = Cx * By - Cy * Bx;
  float V = Ax * Cy - Ay * Cx;
  float W = Bx * Ay - By * Ax;
#ifdef PATHKD_HAS_FP64
  // An edge function within its error bound of zero (the paper re-evaluates
  // exactly zero ones in double) is taken from exact_edges instead. Each
  // edge's bound depends only on its own two vertices (the same for both
  // triangles sharing the edge, which compute the same function negated), so
  // neighbours still decide a shared edge alike: the test stays watertight.
  // First a cheaper bound on all three (every magnitude above is at most the
  // largest relative coordinate R, twice that with the shear, |s| <= 1, and
  // every sheared one at most S; rounding is monotonic, so the float bound
  // below is never under the three): nearly every test stops here.
  // (Compare and select: no NaN reaches them, and fmax's NaN rules cost.)
  float4 aA = fabs(A), aB = fabs(B), aC = fabs(C);
  float4 r4 = aA > aB ? aA : aB;
  r4 = r4 > aC ? r4 : aC;
  float4 s4 = fabs((float4)(Ax, Ay, Bx, By)), c4 = fabs((float4)(Cx, Cy, Cx, Cy));
  s4 = s4 > c4 ? s4 : c4;
  float R = r4.x > r4.y ? r4.x : r4.y;
  R = R > r4.z ? R : r4.z;
  float2 s2max = s4.xy > s4.zw ? s4.xy : s4.zw;
  float S = s2max.x > s2max.y ? s2max.x : s2max.y;
  float aU = fabs(U), aV = fabs(V), aW = fabs(W);
  float smallest = aU < aV ? aU : aV;
  smallest = smallest < aW ? smallest : aW;
  if (smallest <= kEdgeError * 8.0f * (R * S)) {
    float2 s2 = fabs((float2)(f->sx, f->sy));
    float2 mA = fabs(A.xy) + s2 * fabs(Az), mB = fabs(B.xy) + s2 * fabs(Bz),
           mC = fabs(C.xy) + s2 * fabs(Cz);
    // Edge (p, q) of each function: U (C, B), V (A, C), W (B, A).
    float3 px = fabs((float3)(Cx, Ax, Bx)), py = fabs((float3)(Cy, Ay, By));
    float3 qx = fabs((float3)(Bx, Cx, Ax)), qy = fabs((float3)(By, Cy, Ay));
    float3 mpx = (float3)(mC.x, mA.x, mB.x), mpy = (float3)(mC.y, mA.y, mB.y);
    float3 mqx = (float3)(mB.x, mC.x, mA.x), mqy = (float3)(mB.y, mC.y, mA.y);
    float3 bound = kEdgeError * ((mpx * qy + mqx * py) + (mpy * qx + mqy * px));
    int3 near = fabs((float3)(U, V, W)) <= bound;
    if (any(near)) {
      double3 e = exact_edges(convert_double3(f->org), f->dir_d, f->perm, v0, v1, v2);
      U = near.x ? (float)e.x : U;
      V = near.y ? (float)e.y : V;
      W = near.z ? (float)e.z : W;
    }
  }
#endif
  // Signs of all three at once (one branch: a test is mostly a miss, on an
  // edge no branch predictor can guess).
  if (((U < 0.0f) | (V < 0.0f) | (W < 0.0f)) & ((U > 0.0f) | (V > 0.0f) | (W > 0.0f))) return false;
  float det = U + V + W;
  if (det == 0.0f) return false;
  float rcp = 1.0f / det;
  float u = U * rcp, v = V * rcp, w = W * rcp;
#ifdef PATHKD_HAS_FP64
  // t from the plane through the three vertices, in double. Differences of
  // float coordinates are exact in double, so the normal errs only by the
  // rounding of its products (relative 2^-52 of |e1||e2|, against a normal of
  // |e1||e2| times the sliver's aspect), and t by that over the ray's cosine.
  // Any float formula relative to the ray origin (interpolating the vertices'
  // distances by barycentrics, or a float normal) errs on a sliver by the
  // coordinates' ulp over its width, about 1e-2 of the vertex distances, and
  // lets a ray leaving the surface hit its own triangle. A t within the error
  // bound below tmin (an origin on the triangle with tmin = 0) counts as tmin.
  double3 o = convert_double3(f->org);
  double3 p0 = convert_double3(v0);
  double3 e1 = convert_double3(v1) - p0, e2 = convert_double3(v2) - p0;
  double3 n = cross(e1, e2);
  double3 a = p0 - o;
  //
  // The products are spelled out (not dot()) so that the packet test
  // (trace_bvh_packet.cl) computes the same bits. The window's far end is
  // checked on the float t only: a double comparison would let two triangles
  // at the same float t win by the order they are met in (see consider_triangle).
  double num = n.x * a.x + n.y * a.y + n.z * a.z;
  double den = n.x * f->dir_d.x + n.y * f->dir_d.y + n.z * f->dir_d.z;
  if (den == 0.0) return false;  // the ray lies in the plane
  double td = num / den;
  double3 ae1 = fabs(e1), ae2 = fabs(e2), aa = fabs(a);
  double err = (ae1.x + ae1.y + ae1.z) * (ae2.x + ae2.y + ae2.z) * (aa.x + aa.y + aa.z) /
               fabs(den) * 0x1.0p-48;
  if (!(td >= (double)f->tmin - err)) return false;
  float t = (float)fmax(td, (double)f->tmin);
  if (!(t <= t_best)) return false;
#else
  // Without fp64: the normalized barycentrics interpolate the vertices'
  // distances along the ray (no overflow up to 1e13, no underflow to 1e-12),
  // exact to float rounding except on slivers (see above).
  float t = (u * Az + v * Bz + w * Cz) * f->sz;
  if (!(t >= f->tmin && t <= t_best)) return false;
#endif
  *t_out = t;
  *u_out = v;
  *v_out = w;
  return true;
}

// Corner `corner` of sorted triangle r relative to the ray's origin, in the
// ray's axis order (intersect_triangle's A, B, C).
inline float4 relative_corner(const RayFrame* f, __global const float* tris, uint r, uint corner) {
  return permute_axes((float4)(vload3(3 * r + corner, tris) - f->org, 0.0f), f->perm);
}

// The part of intersect_triangle that rejects most triangles, for four at
// once (lanes are triangles; one ray): the float edge functions and the cheap
// bound on their error, spelled as intersect_triangle spells them, so each
// lane holds the same bits. A lane is false only where intersect_triangle
// rejects the triangle on the signs of its float edge functions without
// reevaluating any of them; every other triangle goes to intersect_triangle,
// which decides it alone, so hits do not depend on the grouping. (Dragon,
// incoherent rays through the BVH: 5% fewer trace samples; through the
// kd-tree's leaves and node lists, about 10% less time on the dragon's and
// the bunny's incoherent rays.)
inline int4 may_hit4(const RayFrame* f, __global const float* tris, uint4 r) {
  float4 A0 = relative_corner(f, tris, r.x, 0), B0 = relative_corner(f, tris, r.x, 1),
         C0 = relative_corner(f, tris, r.x, 2);
  float4 A1 = relative_corner(f, tris, r.y, 0), B1 = relative_corner(f, tris, r.y, 1),
         C1 = relative_corner(f, tris, r.y, 2);
  float4 A2 = relative_corner(f, tris, r.z, 0), B2 = relative_corner(f, tris, r.z, 1),
         C2 = relative_corner(f, tris, r.z, 2);
  float4 A3 = relative_corner(f, tris, r.w, 0), B3 = relative_corner(f, tris, r.w, 1),
         C3 = relative_corner(f, tris, r.w, 2);
  float4 XA = (float4)(A0.x, A1.x, A2.x, A3.x), YA = (float4)(A0.y, A1.y, A2.y, A3.y),
         ZA = (float4)(A0.z, A1.z, A2.z, A3.z);
  float4 XB = (float4)(B0.x, B1.x, B2.x, B3.x), YB = (float4)(B0.y, B1.y, B2.y, B3.y),
         ZB = (float4)(B0.z, B1.z, B2.z, B3.z);
  float4 XC = (float4)(C0.x, C1.x, C2.x, C3.x), YC = (float4)(C0.y, C1.y, C2.y, C3.y),
         ZC = (float4)(C0.z, C1.z, C2.z, C3.z);
  float4 Ax = XA - f->sx * ZA, Ay = YA - f->sy * ZA;
  float4 Bx = XB - f->sx * ZB, By = YB - f->sy * ZB;
  float4 Cx = XC - f->sx * ZC, Cy = YC - f->sy * ZC;
  float4 U = Cx * By - Cy * Bx;
  float4 V = Ax * Cy - Ay * Cx;
  float4 W = Bx * Ay - By * Ax;
  int4 mixed = ((U < 0.0f) | (V < 0.0f) | (W < 0.0f)) & ((U > 0.0f) | (V > 0.0f) | (W > 0.0f));
#ifdef PATHKD_HAS_FP64
  float4 rx = fabs(XA) > fabs(XB) ? fabs(XA) : fabs(XB);
  float4 ry = fabs(YA) > fabs(YB) ? fabs(YA) : fabs(YB);
  float4 rz = fabs(ZA) > fabs(ZB) ? fabs(ZA) : fabs(ZB);
  rx = rx > fabs(XC) ? rx : fabs(XC);
  ry = ry > fabs(YC) ? ry : fabs(YC);
  rz = rz > fabs(ZC) ? rz : fabs(ZC);
  float4 R = rx > ry ? rx : ry;
  R = R > rz ? R : rz;
  float4 sAx = fabs(Ax) > fabs(Cx) ? fabs(Ax) : fabs(Cx);
  float4 sAy = fabs(Ay) > fabs(Cy) ? fabs(Ay) : fabs(Cy);
  float4 sBx = fabs(Bx) > fabs(Cx) ? fabs(Bx) : fabs(Cx);
  float4 sBy = fabs(By) > fabs(Cy) ? fabs(By) : fabs(Cy);
  float4 Sx = sAx > sBx ? sAx : sBx, Sy = sAy > sBy ? sAy : sBy;
  float4 S = Sx > Sy ? Sx : Sy;
  float4 aU = fabs(U), aV = fabs(V), aW = fabs(W);
  float4 smallest = aU < aV ? aU : aV;
  smallest = smallest < aW ? smallest : aW;
  int4 reevaluated = smallest <= kEdgeError * 8.0f * (R * S);
  return reevaluated | ~mixed;
#else
  return ~mixed;
#endif
}

// The lanes of may_hit4 as bits, lane k at bit k, of the first `count`.
inline uint lane_bits4(int4 m, uint count) {
  uint bits = (m.x < 0 ? 1u : 0u) | (m.y < 0 ? 2u : 0u) | (m.z < 0 ? 4u : 0u) | (m.w < 0 ? 8u : 0u);
  return bits & ((1u << count) - 1u);
}

// The lowest set bit's position (OpenCL C 1.2 has clz, not ctz).
inline uint lowest_lane(uint bits) { return 31u - (uint)clz(bits & (~bits + 1u)); }

// Tests sorted triangle r and keeps it if it is closer than the best so far.
// Equal (float) distances resolve to the smaller id, so the closest hit is the
// smallest (t, id) of the triangles met, whatever the order references were
// written or met in (a packet meets them in another order than a single ray).
// Returns whether r became the best.
inline bool consider_triangle(const RayFrame* f, __global const float* tris,
                              __global const uint* sorted_ids, uint r, float* t_best, float* best_t,
                              float* best_u, float* best_v, uint* best) {
  float3 a, b, c;
  load_triangle(tris, r, &a, &b, &c);
  float t, u, v;
  if (!intersect_triangle(f, a, b, c, *t_best, &t, &u, &v)) return false;
  if (!(*best == kNoChild || t < *best_t || sorted_ids[r] < sorted_ids[*best])) return false;
  *best_t = *t_best = t;
  *best_u = u;
  *best_v = v;
  *best = r;
  return true;
}

// Sorted triangles group.x .. group.w, the first `count` of them, through
// may_hit4, then those it keeps through consider_triangle in lane order.
// Returns whether one of them hit and any_hit asks the trace to stop.
inline bool consider_group4(const RayFrame* f, __global const float* tris,
                            __global const uint* sorted_ids, uint4 group, uint count, uint any_hit,
                            float* t_best, float* best_t, float* best_u, float* best_v,
                            uint* best) {
  for (uint left = lane_bits4(may_hit4(f, tris, group), count); left != 0; left &= left - 1u) {
    uint lane = lowest_lane(left);
    uint r = lane == 0u ? group.x : (lane == 1u ? group.y : (lane == 2u ? group.z : group.w));
    if (consider_triangle(f, tris, sorted_ids, r, t_best, best_t, best_u, best_v, best) &&
        any_hit) {
      return true;
    }
  }
  return false;
}

// Sorted triangles begin .. end (a leaf's own range), four at a time as
// consider_group4 takes them. Returns whether the trace should stop.
inline bool consider_range(const RayFrame* f, __global const float* tris,
                           __global const uint* sorted_ids, uint begin, uint end, uint any_hit,
                           float* t_best, float* best_t, float* best_u, float* best_v, uint* best) {
  for (uint r = begin; r < end; r += 4u) {
    uint4 group = min((uint4)(r) + (uint4)(0u, 1u, 2u, 3u), (uint4)(end - 1u));
    // Lane k is triangle r + k: no select of the group's lane.
    for (uint left = lane_bits4(may_hit4(f, tris, group), min(4u, end - r)); left != 0;
         left &= left - 1u) {
      if (consider_triangle(f, tris, sorted_ids, r + lowest_lane(left), t_best, best_t, best_u,
                            best_v, best) &&
          any_hit) {
        return true;
      }
    }
  }
  return false;
}

// The sorted triangles list[begin .. end] (a kd leaf's foreign references, a
// node's list), four at a time (consider_group4). Returns whether the trace
// should stop.
inline bool consider_list(const RayFrame* f, __global const float* tris,
                          __global const uint* sorted_ids, __global const uint* list, uint begin,
                          uint end, uint any_hit, float* t_best, float* best_t, float* best_u,
                          float* best_v, uint* best) {
  for (uint k = begin; k < end; k += 4u) {
    uint4 at = min((uint4)(k) + (uint4)(0u, 1u, 2u, 3u), (uint4)(end - 1u));
    uint4 group = (uint4)(list[at.x], list[at.y], list[at.z], list[at.w]);
    if (consider_group4(f, tris, sorted_ids, group, min(4u, end - k), any_hit, t_best, best_t,
                        best_u, best_v, best)) {
      return true;
    }
  }
  return false;
}

// The box of the ray (o, d) over [t0, t1] (finite), each end o + t d
// widened by 2^-20 of |o| + |t| |d| (its rounding is under 2^-23 of that).
inline void segment_box(float3 o, float3 d, float t0, float t1, float3* lo, float3* hi) {
  float3 e0 = o + t0 * d, e1 = o + t1 * d;
  float3 m = 0x1.0p-20f * (fabs(o) + fmax(fabs(t0), fabs(t1)) * fabs(d));
  *lo = (e0 < e1 ? e0 : e1) - m;
  *hi = (e0 > e1 ? e0 : e1) + m;
}

// Closest hits: the sorted triangles begin .. end (or list[begin .. end]
// with use_list) whose boxes meet [lo, hi], four at a time as
// consider_group4 takes them. A triangle whose box misses the ray's piece
// inside a leaf or node is not hit there; the traversals call this only where
// a hit elsewhere is found in another leaf or node the ray enters.
inline void consider_in_box(const RayFrame* f, __global const float* tris,
                            __global const uint* sorted_ids, __global const uint* list,
                            bool use_list, uint begin, uint end, float3 lo, float3 hi,
                            float* t_best, float* best_t, float* best_u, float* best_v,
                            uint* best) {
  uint g[4];
  uint n = 0;
  for (uint k = begin; k < end; ++k) {
    uint r = use_list ? list[k] : k;
    float3 a, b, c, tlo, thi;
    load_triangle(tris, r, &a, &b, &c);
    triangle_box(a, b, c, &tlo, &thi);
    if (any3((thi < lo) | (tlo > hi))) continue;
    g[n++] = r;
    if (n == 4u) {
      consider_group4(f, tris, sorted_ids, (uint4)(g[0], g[1], g[2], g[3]), 4u, 0u, t_best, best_t,
                      best_u, best_v, best);
      n = 0;
    }
  }
  if (n > 0) {
    uint last = g[n - 1];
    uint4 group = (uint4)(g[0], n > 1 ? g[1] : last, n > 2 ? g[2] : last, last);
    consider_group4(f, tris, sorted_ids, group, n, 0u, t_best, best_t, best_u, best_v, best);
  }
}

// Ray `ray` of a batch: 8 floats each, origin, tmin, direction, tmax.
inline void load_ray(__global const float* rays, uint ray, float3* o, float3* d, float* tmin,
                     float* tmax) {
  float4 r0 = vload4(2 * ray, rays), r1 = vload4(2 * ray + 1, rays);
  *o = r0.xyz;
  *d = r1.xyz;
  *tmin = r0.w;
  *tmax = r1.w;
}

// Writes ray `ray`'s result: 5 words (t, prim, u, v, mesh) or, with bytes,
// one byte (1 hit, 0 miss).
inline void write_hit(uint ray, uint best, float best_t, float best_u, float best_v,
                      __global const uint* sorted_ids, __global const uint* mesh_tri_first,
                      uint mesh_count, uint bytes, __global uint* out_words) {
  if (bytes) {
    ((__global uchar*)out_words)[ray] = best == kNoChild ? 0 : 1;
    return;
  }
  __global uint* out = out_words + 5 * ray;
  if (best == kNoChild) {
    out[0] = as_uint(INFINITY);
    out[1] = kNoChild;
    out[2] = as_uint(0.0f);
    out[3] = as_uint(0.0f);
    out[4] = kNoChild;
  } else {
    uint2 mp = mesh_of_triangle(mesh_tri_first, mesh_count, sorted_ids[best]);
    out[0] = as_uint(best_t);
    out[1] = mp.y;
    out[2] = as_uint(best_u);
    out[3] = as_uint(best_v);
    out[4] = mp.x;
  }
}

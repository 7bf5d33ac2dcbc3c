// Types and helpers shared by every pathkd program. The host prepends this file
// to each kernel file before building it (engine/src/cl_programs.cpp); the
// layouts here are mirrored in engine/src/device_types.hpp. Before it the host
// defines, from its own constants, the numbers both sides count by
// (host_constants in cl_programs.cpp; meanings in device_types.hpp): each
// work-item's share of the streaming passes (kMortonChunk, kRunChunk,
// kScatterChunk) and of the top-down walks (kRegionBlock), the build header's
// words (kHeader*) and an instance record's words (kInstanceWords).

#define kNoChild 0xFFFFFFFFu
#define kOversized 0xFFFFFFFFu
// Traversal stack entries. A path from the root consumes one distinct Morton
// bit per internal node (the highest differing bits strictly decrease), so
// the depth is at most the 63 code bits and 64 entries can never overflow.
#define kStackSize 64
// No parent: the root's entry in parent arrays.
#define kNoParent 0xFFFFFFFFu

// A hint to start loading the cache line at p, for gathers whose addresses
// are known some iterations ahead. PoCL's prefetch() is an empty function, so
// where the compiler is clang its builtin (prefetcht0 on x86) stands in.
#if defined(__has_builtin)
#if __has_builtin(__builtin_prefetch)
#define prefetch_line(p) __builtin_prefetch(p)
#endif
#endif
#ifndef prefetch_line
#define prefetch_line(p) prefetch(p, 1)
#endif

// The Morton grid (see engine/include/pathkd/tree_view.hpp, GridView).
typedef struct {
  float origin[4];
  float cell[4];
  float inv_cell[4];
  float bounds_lo[4];  // root region: bounds of all triangle vertices
  float bounds_hi[4];
  uint bits[4];
  uint code_bits;
  uint id_bits;
  uint pad0;
  uint pad1;
  uchar axis_of_bit[64];  // 3 marks an unused bit
  uchar level_of_bit[64];
} Grid;

// A split node: plane position, and two child references (index << 1 | leaf).
// The left word carries the node's own axis in its top two bits; each child
// writes its parent's word, so the child computes that axis (tree.cl).
typedef struct {
  float plane;
  uint axis_left;
  uint right;
} KdNode;

// A 4-wide BVH node (bvh.cl): its children's boxes side by side, so that a
// ray tests all four as float4 slabs, and their references (leaf << 1 | 1,
// node << 1, or 0xFFFFFFFF for an empty slot, whose box is +inf on every side,
// so that no ray enters it).
typedef struct {
  float4 lo_x, lo_y, lo_z;
  float4 hi_x, hi_y, hi_z;
  uint4 child;
} Bvh4Node;

inline uint node_axis(KdNode n) { return n.axis_left >> 30; }
// The right word's top bit: the node holds a list of triangles, tested when a
// ray enters it (references.cl). Child references stay below 2^31.
#define kNodeHasList 0x80000000u
// The right word's next bit: traversal clips a ray to the box of the node's
// contents (references.cl, node_content_boxes). Child references stay below
// 2^30.
#define kNodeClips 0x40000000u
inline uint node_right(KdNode n) { return n.right & ~(kNodeHasList | kNodeClips); }
inline bool node_clips(KdNode n) { return (n.right & kNodeClips) != 0; }
inline bool node_has_list(KdNode n) { return (n.right & kNodeHasList) != 0; }
inline uint node_left(KdNode n) { return n.axis_left & 0x3FFFFFFFu; }
inline bool ref_is_leaf(uint ref) { return (ref & 1u) != 0; }
inline uint ref_index(uint ref) { return ref >> 1; }

// An axis-aligned box. As a node's or leaf's region (regions.cl), a side that
// no plane bounds is an infinity.
typedef struct {
  float lo[3];
  float hi[3];
} Box;

inline float3 load_vertex(__global const float* v, uint i) { return vload3(i, v); }

// Sorted triangle r's vertices: 9 floats at tris[9 r].
inline void load_triangle(__global const float* tris, uint r, float3* a, float3* b, float3* c) {
  *a = vload3(3 * r + 0, tris);
  *b = vload3(3 * r + 1, tris);
  *c = vload3(3 * r + 2, tris);
}

// Maps a global triangle id to (mesh, triangle within the mesh).
inline uint2 mesh_of_triangle(__global const uint* mesh_tri_first, uint mesh_count, uint id) {
  uint lo = 0, hi = mesh_count;
  while (hi - lo > 1) {
    uint mid = (lo + hi) / 2;
    if (mesh_tri_first[mid] <= id)
      lo = mid;
    else
      hi = mid;
  }
  return (uint2)(lo, id - mesh_tri_first[lo]);
}

// The scene's triangles as the build reads them: local positions, global
// vertex ids (3 per triangle), each mesh's row-major 3x4 transform and its
// first triangle. World positions are not stored: every kernel that needs
// them applies the transform with the same explicit fused operations, so
// bounds, keys and the sorted copy agree to the bit.
typedef struct {
  __global const float* local_pos;
  __global const uint* tri_vertices;
  __global const float* transforms;
  __global const uint* mesh_tri_first;
  uint mesh_count;
} SceneInput;

// The transform by columns (c3 the translation), loaded once per triangle
// into private memory (from __global the compiler reloads all twelve for
// every vertex, as the output may alias them: a third of a refit's time on
// the dragon). Per component the same fused operations as row by row,
// fma(r.x, p.x, fma(r.y, p.y, fma(r.z, p.z, r.w))), so every kernel's world
// positions agree bit for bit; by columns they are three vector fmas.
//
// A mesh placed by the identity (a single mesh, a skinned mesh streamed in
// world space: the common case) skips the arithmetic: the fmas give p back
// exactly but for -0 becoming +0, which no comparison tells apart, and every
// kernel takes the same branch, so they still agree. Without the fmas the
// refit pass of the dragon had a fifth fewer samples (median of 6 interleaved
// rounds of 66 frames: 1,885 against 2,430).
typedef struct {
  float3 c0, c1, c2, c3;
  int identity;
} Transform;

inline Transform load_transform(__global const float* m) {
  float4 r0 = vload4(0, m), r1 = vload4(1, m), r2 = vload4(2, m);
  Transform t;
  t.c0 = (float3)(r0.x, r1.x, r2.x);
  t.c1 = (float3)(r0.y, r1.y, r2.y);
  t.c2 = (float3)(r0.z, r1.z, r2.z);
  t.c3 = (float3)(r0.w, r1.w, r2.w);
  int4 same = (r0 == (float4)(1.0f, 0.0f, 0.0f, 0.0f)) & (r1 == (float4)(0.0f, 1.0f, 0.0f, 0.0f)) &
              (r2 == (float4)(0.0f, 0.0f, 1.0f, 0.0f));
  t.identity = all(same);
  return t;
}

inline float3 transform_point(Transform t, float3 p) {
  if (t.identity) return p;
  return fma(t.c0, (float3)(p.x), fma(t.c1, (float3)(p.y), fma(t.c2, (float3)(p.z), t.c3)));
}

// The transform of global triangle t's mesh into *m, loaded only when that
// mesh is not *mesh (start a loop with *mesh = mesh_count, no mesh): a loop
// over triangles loads it once per mesh instead of reloading and transposing
// it for every triangle (its stores may alias the transforms).
inline void transform_of(SceneInput in, uint t, uint* mesh, Transform* m) {
  uint at = in.mesh_count > 1 ? mesh_of_triangle(in.mesh_tri_first, in.mesh_count, t).x : 0u;
  if (at != *mesh) {
    *m = load_transform(in.transforms + 12 * at);
    *mesh = at;
  }
}

// The vertices with ids idx, placed by transform m.
inline void transform_corners(Transform m, __global const float* local_pos, uint3 idx, float3* a,
                              float3* b, float3* c) {
  *a = transform_point(m, vload3(idx.x, local_pos));
  *b = transform_point(m, vload3(idx.y, local_pos));
  *c = transform_point(m, vload3(idx.z, local_pos));
}

// World-space vertices of global triangle t, whose vertex ids are idx.
inline void load_world_corners(SceneInput in, uint t, uint3 idx, float3* a, float3* b, float3* c) {
  Transform m =
      load_transform(in.transforms + 12 * mesh_of_triangle(in.mesh_tri_first, in.mesh_count, t).x);
  transform_corners(m, in.local_pos, idx, a, b, c);
}

// How many triangles ahead the passes that gather vertices in a triangle
// order (the sorted copy, the refit) ask for the vertices they will read:
// meshes index their vertices in their own order, so each load would
// otherwise miss and wait its turn; asked for this far ahead, several misses
// are in flight at once. (The bounds pass, in file order, gained nothing.)
#define kGatherAhead 16u

// Asks for the three vertices with ids idx (see prefetch_line).
inline void prefetch_vertices(__global const float* local_pos, uint3 idx) {
  prefetch_line(local_pos + 3 * idx.x);
  prefetch_line(local_pos + 3 * idx.y);
  prefetch_line(local_pos + 3 * idx.z);
}

// Asks for the vertices of global triangle min(t + kGatherAhead, last).
inline void prefetch_triangle_ahead(SceneInput in, uint t, uint last) {
  prefetch_vertices(in.local_pos, vload3(min(t + kGatherAhead, last), in.tri_vertices));
}

// Asks for sorted triangles refs[begin .. end): the foreign triangles of a kd
// leaf lie anywhere in the sorted array, so passes that read a leaf's
// contents ask for them on entering it, and they load while its home
// triangles (contiguous) are read (on the dragon's primary rays the packet
// traversal's samples fell by 12 to 16%).
inline void prefetch_foreign(__global const float* tris, __global const uint* refs, uint begin,
                             uint end) {
  for (uint j = begin; j < end; ++j) {
    __global const float* t = tris + 9 * refs[j];
    prefetch_line(t);
    prefetch_line(t + 8);  // a triangle's 36 bytes may end on the next line
  }
}

// A bottom-up climb's hand-off at a node of `children` children (a
// work-item per leaf climbs; at each node every child but the last to arrive
// stops, the last, which then knows all of them are done, goes on): whether
// this arrival (of `count` children at once) is the last. The fences order the earlier arrivals'
// stores before their counts and the last one's loads after it (x86 atomics are fences; GPUs need
// them).
inline bool last_arrivals(__global uint* visits, uint node, uint count, uint children) {
  mem_fence(CLK_GLOBAL_MEM_FENCE);
  if (atomic_add(&visits[node], count) + count != children) return false;
  mem_fence(CLK_GLOBAL_MEM_FENCE);
  return true;
}
inline bool last_arrival(__global uint* visits, uint node, uint children) {
  return last_arrivals(visits, node, 1u, children);
}

// 10 bits of v spread to every third bit (3D Morton codes of 10 bits an axis:
// ray_order.cl's ray keys, tree.cl's sub codes).
inline uint spread10(uint v) {
  v &= 0x3FFu;
  v = (v | (v << 16)) & 0x030000FFu;
  v = (v | (v << 8)) & 0x0300F00Fu;
  v = (v | (v << 4)) & 0x030C30C3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

// World-space vertices of global triangle t.
inline void load_world_triangle(SceneInput in, uint t, float3* a, float3* b, float3* c) {
  load_world_corners(in, t, vload3(t, in.tri_vertices), a, b, c);
}

// Minimum and maximum by compare and select, for finite operands (positions
// are validated finite): fmin and fmax also order NaNs, which takes two more
// instructions per call on the CPU device; for finite values the result is
// the same.
inline float3 min_finite(float3 a, float3 b) { return select(a, b, b < a); }
inline float3 max_finite(float3 a, float3 b) { return select(a, b, b > a); }

// The bounding box of triangle (a, b, c).
inline void triangle_box(float3 a, float3 b, float3 c, float3* lo, float3* hi) {
  *lo = min_finite(min_finite(a, b), c);
  *hi = max_finite(max_finite(a, b), c);
}

// A box grown by a point (a NaN point is ignored: the comparisons are false).
inline void grow_box(float3* lo, float3* hi, float3 p) {
  *lo = min_finite(*lo, p);
  *hi = max_finite(*hi, p);
}

// v's components in the order perm names (shuffle with a mask known only at
// run time). On x86 with AVX that is one vpermilps: PoCL's shuffle() with
// such a mask stores the vector and loads each component back, and every
// triangle test waited on those loads (the bunny's incoherent rays: a tenth
// of the test's samples on the first). Elsewhere, shuffle().
#if defined(__AVX__) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_vpermilvarps)
#define PATHKD_PERMUTED 1
#endif
#endif
inline float4 permute_axes(float4 v, uint4 perm) {
#ifdef PATHKD_PERMUTED
  return __builtin_ia32_vpermilvarps(v, as_int4(perm));
#else
  return shuffle(v, perm);
#endif
}

// Whether any / every lane of a 3-lane mask is set (the sign bits any() and
// all() read): one vmovmskps on x86, where PoCL's any() and all() extract the
// lanes one by one (with a branch each for any()).
#if defined(__has_builtin)
#if __has_builtin(__builtin_ia32_movmskps)
#define PATHKD_MASK_BITS 1
#endif
#endif
inline bool any3(int3 m) {
#ifdef PATHKD_MASK_BITS
  return (__builtin_ia32_movmskps(as_float4(m)) & 7) != 0;
#else
  return any(m) != 0;
#endif
}
inline bool all3(int3 m) {
#ifdef PATHKD_MASK_BITS
  return (__builtin_ia32_movmskps(as_float4(m)) & 7) == 7;
#else
  return all(m) != 0;
#endif
}

// Component a of v. With vpermilps no branch depends on the axis: the
// compiler turned the selects into branches on it, and a kd node's axis is
// as good as random.
inline float get_axis(float3 v, uint a) {
#ifdef PATHKD_PERMUTED
  return permute_axes((float4)(v, 0.0f), (uint4)(a)).x;
#else
  return a == 0 ? v.x : (a == 1 ? v.y : v.z);
#endif
}

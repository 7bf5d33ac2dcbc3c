// Stage 4: leaves from runs of equal codes, split planes from the highest
// differing bit of adjacent codes, and parent links by path compression.
//
// Paper, Observation 1: for two adjacent sorted codes, the highest differing
// bit names a split plane (its axis is the axis that bit encodes, its position
// the cell boundary at that level). Runs of equal codes ("trunks") become
// leaves; between leaves i and i+1 sits the split node i. These are the
// essential nodes of the conceptual complete tree over the grid: the levels
// where all codes of a subtree agree are compressed away.
//
// Path compression: a node's essential parent is its nearest essential
// ancestor in the conceptual tree. For split node i (bit h_i) covering runs
// [l, r] (the maximal run sharing the code bits above h_i), the candidates are
// the split nodes just outside the run, l - 1 and r; both split on higher
// bits, and the parent is the lower of the two, since the higher one is also
// an ancestor of the lower. A leaf is the run [k, k]. link_bottom_up climbs
// from every leaf at once (compare Karras 2012 and Apetrei 2014).

inline ulong key_code(ulong key, uint id_bits) { return key >> id_bits; }

// Highest differing bit of two distinct codes.
inline uint highest_differing_bit(ulong a, ulong b) { return 63u - (uint)clz(a ^ b); }

// Per block: how many keys start a new code (the first key always does).
__kernel void unique_count(__global const ulong* keys, uint n, uint chunk, uint blocks,
                           uint id_bits, __global uint* sums) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint count = 0;
  for (uint i = begin; i < end; ++i) {
    count += (i == 0 || key_code(keys[i], id_bits) != key_code(keys[i - 1], id_bits)) ? 1u : 0u;
  }
  sums[g] = count;
}

// The kd-tree's runs (the paper's trunks): writes the distinct codes in
// order, where each run of equal codes starts in the sorted keys
// (trunk_start), and the highest differing bit of each two adjacent distinct
// codes (split_bits[j] for codes j and j + 1: split node j's bit); the scan
// total is the number of distinct codes.
__kernel void unique_compact(__global const ulong* keys, uint n, uint chunk, uint blocks,
                             uint id_bits, __global const uint* offsets, __global ulong* codes,
                             __global uint* trunk_start, __global uchar* split_bits) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint out = offsets[g];
  ulong before = begin > 0 ? key_code(keys[begin - 1], id_bits) : 0;
  for (uint i = begin; i < end; ++i) {
    ulong c = key_code(keys[i], id_bits);
    if (i == 0 || c != before) {
      codes[out] = c;
      trunk_start[out] = i;
      if (out > 0) split_bits[out - 1] = (uchar)highest_differing_bit(before, c);
      ++out;
    }
    before = c;
  }
}

// The BVH's runs: every triangle is a run of its own, so that triangles
// sharing a code are split below it instead of making one leaf (as Embree's
// Morton builder splits them). A run of equal codes longer than a leaf is
// first ordered by a code of its own: 10 bits per axis on the bounds of its
// centroids (mark_long_runs, order_long_runs); the radix tree is then over the sorted values
// (code, sub code, id), its splits on code bits, then sub code bits, then id
// bits (exact duplicates). Sub codes live in `subs` (0 outside long runs).
// The BVH's nodes need no planes, so none are derived from these bits.
#define kSubBits 30u

// The sub code of centre c in a run whose centres span lo + [0, 1024 / scale].
inline uint sub_code(float3 c, float3 lo, float3 scale) {
  float3 q = clamp((c - lo) * scale, 0.0f, 1023.0f);
  return (spread10((uint)q.x) << 2) | (spread10((uint)q.y) << 1) | spread10((uint)q.z);
}

// Two passes, one work-item per block each, so that no work-item reads keys
// another is rewriting. mark_long_runs finds the runs of equal codes that
// start in its block (reading the keys only). Each run longer than
// max_leaf_size is listed by its first position in the block's own part of
// `runs` (runs[begin + m]: fewer runs start in a block than it has keys),
// their number in run_count[block], its length in subs at its first position
// (the host zeroed subs), and gets, at each of its positions in scratch, its
// sub code (on the bounds of the run's centres, each triangle's box centre
// as the bounds pass computes it) above its id.
__kernel void mark_long_runs(__global const ulong* keys, __global ulong* scratch, uint n,
                             uint chunk, uint blocks, uint id_bits, uint max_leaf_size,
                             __global const float* local_pos, __global const uint* tri_vertices,
                             __global const float* transforms, __global const uint* mesh_tri_first,
                             uint mesh_count, __global uint* runs, __global uint* run_count,
                             __global uint* subs) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  ulong id_mask = (((ulong)1) << id_bits) - 1;
  SceneInput in = {local_pos, tri_vertices, transforms, mesh_tri_first, mesh_count};
  uint i = begin;
  if (i > 0 && i < end) {
    // Skip the end of the run that started in the block before.
    ulong before = key_code(keys[i - 1], id_bits);
    while (i < end && key_code(keys[i], id_bits) == before) ++i;
  }
  uint listed = 0;
  while (i < end) {
    ulong code = key_code(keys[i], id_bits);
    uint j = i + 1;
    while (j < n && key_code(keys[j], id_bits) == code) ++j;
    if (j - i > max_leaf_size) {
      runs[begin + listed] = i;
      subs[i] = j - i;
      ++listed;
      float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
      for (uint k = i; k < j; ++k) {
        float3 a, b, c, tlo, thi;
        load_world_triangle(in, (uint)(keys[k] & id_mask), &a, &b, &c);
        triangle_box(a, b, c, &tlo, &thi);
        float3 centre = 0.5f * (tlo + thi);
        lo = min_finite(lo, centre);
        hi = max_finite(hi, centre);
      }
      // 1024 cells an axis (none on an axis whose centres are all equal, or
      // too close for a finite scale).
      float3 scale = 1024.0f / (hi - lo);
      scale = select((float3)(0.0f), scale, (hi > lo) & isfinite(scale));
      for (uint k = i; k < j; ++k) {
        uint id = (uint)(keys[k] & id_mask);
        float3 a, b, c, tlo, thi;
        load_world_triangle(in, id, &a, &b, &c);
        triangle_box(a, b, c, &tlo, &thi);
        scratch[k] = ((ulong)sub_code(0.5f * (tlo + thi), lo, scale) << 32) | id;
      }
    }
    i = j;
  }
  run_count[g] = listed;
}

// Then order_long_runs reorders each run its block listed by (sub code, id)
// with a stable LSD radix sort of 10 bits a pass, between scratch and the
// run's own range of keys, and writes its keys back (same code, ids in the
// new order) with their sub codes; every other key keeps its place and the
// sub code 0 the host filled in.
__kernel void order_long_runs(__global ulong* keys, __global ulong* scratch, uint chunk,
                              uint blocks, uint id_bits, __global const uint* runs,
                              __global const uint* run_count, __global uint* subs) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk;
  uint next[1024];
  for (uint m = 0; m < run_count[g]; ++m) {
    uint i = runs[begin + m], j = i + subs[i];
    ulong code = key_code(keys[i], id_bits);
    // Three passes: scratch -> keys -> scratch -> keys; ids start in order,
    // so the run ends ordered by (sub code, id).
    __global ulong* from = scratch;
    __global ulong* to = keys;
    for (uint pass = 0; pass < 3; ++pass) {
      uint shift = 32 + 10 * pass;
      for (uint q = 0; q < 1024; ++q) next[q] = 0;
      for (uint k = i; k < j; ++k) next[(uint)(from[k] >> shift) & 1023u] += 1;
      uint sum = i;
      for (uint q = 0; q < 1024; ++q) {
        uint count = next[q];
        next[q] = sum;
        sum += count;
      }
      for (uint k = i; k < j; ++k) {
        ulong v = from[k];
        to[next[(uint)(v >> shift) & 1023u]++] = v;
      }
      __global ulong* t = from;
      from = to;
      to = t;
    }
    for (uint k = i; k < j; ++k) {
      ulong v = keys[k];
      subs[k] = (uint)(v >> 32);
      keys[k] = (code << id_bits) | (v & 0xFFFFFFFFul);
    }
  }
}

// The BVH's split bit between sorted triangles a and b: of the values
// (code, sub code, id) laid out as code bits above kSubBits sub code bits
// above id_bits id bits.
inline uint bvh_split_bit(ulong key_a, uint sub_a, ulong key_b, uint sub_b, uint id_bits) {
  ulong ca = key_a >> id_bits, cb = key_b >> id_bits;
  if (ca != cb) return id_bits + kSubBits + highest_differing_bit(ca, cb);
  if (sub_a != sub_b) return id_bits + 31u - (uint)clz(sub_a ^ sub_b);
  return highest_differing_bit(key_a, key_b);
}

// The BVH's runs, one per triangle: trunk_start the identity, split_bits each
// adjacent pair's split bit; the count goes to header[kHeaderLeaves]. (The
// BVH's nodes need no planes, so no codes are kept.)
__kernel void bvh_runs(__global const ulong* keys, __global const uint* subs, uint n, uint id_bits,
                       __global uint* trunk_start, __global uchar* split_bits,
                       __global uint* header) {
  uint i = get_global_id(0);
  if (i >= n) return;
  if (i == 0) header[kHeaderLeaves] = n;
  ulong key = keys[i];
  trunk_start[i] = i;
  if (i + 1 < n)
    split_bits[i] = (uchar)bvh_split_bit(key, subs[i], keys[i + 1], subs[i + 1], id_bits);
}

// Triangles (by centroid) in the runs [l, r].
inline uint triangles_in(__global const uint* trunk_start, uint count, uint n, uint l, uint r) {
  return (r + 1 < count ? trunk_start[r + 1] : n) - trunk_start[l];
}

// The plane position of a split on bit `bit` whose right side starts with
// code `right`: the right code's cell index on that axis, cut to the levels
// at and above the bit, mapped back to space. Clamped into the root region so
// that float rounding never puts a plane outside it.
inline float split_plane(__global const Grid* grid, __global const uint* extract, ulong right,
                         uint bit) {
  uint a = grid->axis_of_bit[bit];
  ulong masked = right & ~((((ulong)1) << bit) - 1);
  __global const uint* t = extract + a * 8 * 256;
  uint k = 0;
  for (uint byte = 0; byte < 8; ++byte) k |= t[byte * 256 + (uint)((masked >> (8 * byte)) & 255)];
  float p = grid->origin[a] + (float)k * grid->cell[a];
  return clamp(p, grid->bounds_lo[a], grid->bounds_hi[a]);
}

#define kNoBound 0xFFFFFFFFu

// Path compression, bottom up (the paper's "upward tracing every path
// starting from leaf nodes"; the hand-off between the two children of a node
// follows Apetrei 2014). One work-item per run k starts at the leaf [k, k] and
// climbs: the parent of the node covering runs [l, r] is split node r when
// bit(r) < bit(l - 1) (it is then the left child), else split node l - 1 (the
// right child), where bit(j) is the highest differing bit of codes j and
// j + 1 (split_bits, from unique_compact or bvh_runs: a byte each instead of two 8-byte
// codes each, which took 10-25% off this kernel's samples on the dragon): the
// nearer essential ancestor is the one on the lower bit. Each child
// writes its reference into its side of the parent, then swaps its outer
// bound into the parent's bound word: the first to arrive stops, the second
// learns the parent's whole range and climbs on. Every split node is reached
// exactly twice, so the work is linear and no search is needed.
//
// A node whose runs hold at most max_leaf_size triangles is collapsed: it is
// written into its parent as the leaf of its first run. in_tree[k] says
// whether split node k is a node of the final tree, leaf_used[k] whether run
// k starts one of its leaves. Which work-item climbs on is decided by timing,
// but every value written is a function of the codes alone, so the result is
// the same on every run.
__kernel void link_bottom_up(__global const uchar* split_bits, __global const uint* trunk_start,
                             uint n, uint max_leaf_size, __global uint* children,
                             __global uint* bounds, __global uint* in_tree,
                             __global uint* leaf_used, __global uint* header) {
  uint k = get_global_id(0);
  uint count = header[kHeaderLeaves];
  if (k >= count) return;
  uint l = k, r = k;
  uint ref = (k << 1) | 1u;
  for (;;) {
    bool is_leaf = l == r || triangles_in(trunk_start, count, n, l, r) <= max_leaf_size;
    uint my_ref = is_leaf ? ((l << 1) | 1u) : ref;
    if (l == 0 && r + 1 == count) {
      header[kHeaderRoot] = my_ref;
      if (is_leaf) leaf_used[0] = 1u;
      return;
    }
    bool as_left;  // this node is the left child of split node r
    if (l == 0) {
      as_left = true;
    } else if (r + 1 == count) {
      as_left = false;
    } else {
      as_left = split_bits[r] < split_bits[l - 1];
    }
    uint parent = as_left ? r : l - 1;
    // Two plain words, not the halves of a uint2: a vector component store
    // may be compiled as a read-modify-write of the whole vector, which
    // would race with the sibling's store.
    children[2 * parent + (as_left ? 0u : 1u)] = my_ref;
    uint other = atomic_xchg(&bounds[parent], as_left ? l : r);
    if (other == kNoBound) return;  // the sibling climbs on
    if (as_left) {
      r = other;
    } else {
      l = other;
    }
    // The second arrival knows the parent's runs [l, r], hence whether it is
    // a node of the final tree and which of its children are leaves (a leaf
    // child is named by its first run: l on the left, parent + 1 on the right).
    bool kept = triangles_in(trunk_start, count, n, l, r) > max_leaf_size;
    in_tree[parent] = kept ? 1u : 0u;
    if (kept) {
      if (l == parent || triangles_in(trunk_start, count, n, l, parent) <= max_leaf_size)
        leaf_used[l] = 1u;
      if (parent + 1 == r || triangles_in(trunk_start, count, n, parent + 1, r) <= max_leaf_size)
        leaf_used[parent + 1] = 1u;
    }
    ref = parent << 1;
  }
}

inline uint compact_ref(uint ref, __global const uint* node_ids, __global const uint* leaf_ids) {
  return ref_is_leaf(ref) ? ((leaf_ids[ref_index(ref)] << 1) | 1u)
                          : (node_ids[ref_index(ref)] << 1);
}

// Whether element k of a flag array is set, read back from its exclusive scan
// `ids` (done in place) and the scan's total.
inline bool flag_of_scan(__global const uint* ids, uint k, uint size, uint total) {
  return (k + 1 < size ? ids[k + 1] : total) != ids[k];
}

// The final tree, compacted: node_ids and leaf_ids are the exclusive scans of
// link_bottom_up's in_tree and leaf_used, so nodes and leaves keep their
// in-order (Morton) order without gaps. One work-item per run k writes the
// first triangle of leaf k's runs (leaf_home) when run k starts a leaf, and
// split node k when it is in the tree: its plane from the highest differing
// bit of codes k and k + 1 (the paper's Observation 1), its children's
// compact references and its split leaf.
__kernel void compact_tree(__global const ulong* codes, __global const uchar* split_bits,
                           uint planes, __global const uint* trunk_start, uint n,
                           __global const Grid* grid, __global const uint* extract,
                           __global const uint* children, __global const uint* node_ids,
                           __global const uint* leaf_ids, __global KdNode* nodes,
                           __global uint* leaf_home, __global uint* split_leaf,
                           __global uint* header) {
  uint k = get_global_id(0);
  uint count = header[kHeaderLeaves];
  if (k >= count) return;
  uint leaf_total = header[kHeaderLeafCount];
  if (flag_of_scan(leaf_ids, k, count, leaf_total)) leaf_home[leaf_ids[k]] = trunk_start[k];
  if (k == 0) leaf_home[leaf_total] = n;
  if (k + 1 >= count) return;
  if (!flag_of_scan(node_ids, k, count - 1, header[kHeaderNodes])) return;
  uint2 c = (uint2)(children[2 * k], children[2 * k + 1]);
  KdNode node;
  // The BVH reads only a node's children (planes 0): its nodes get no plane.
  uint axis = 0;
  node.plane = 0.0f;
  if (planes) {
    uint bit = split_bits[k];
    axis = grid->axis_of_bit[bit];
    node.plane = split_plane(grid, extract, codes[k + 1], bit);
  }
  node.axis_left = (axis << 30) | compact_ref(c.x, node_ids, leaf_ids);
  node.right = compact_ref(c.y, node_ids, leaf_ids);
  nodes[node_ids[k]] = node;
  // The right subtree's leftmost leaf starts at run k + 1: the left subtree
  // holds the leaves numbered below it (tree_regions).
  split_leaf[node_ids[k]] = leaf_ids[k + 1];
}

// The root's compact reference (one work-item, after compact_tree has read
// the old one).
__kernel void compact_root(__global const uint* node_ids, __global const uint* leaf_ids,
                           __global uint* header) {
  header[kHeaderRoot] = compact_ref(header[kHeaderRoot], node_ids, leaf_ids);
}

// Each sorted triangle's global id (sorted_ids), and each triangle's place
// in the Morton order (rank, the inverse), from the sorted keys.
__kernel void sorted_ranks(__global const ulong* keys, uint n, uint id_bits,
                           __global uint* sorted_ids, __global uint* rank) {
  uint r = get_global_id(0);
  if (r >= n) return;
  uint id = (uint)(keys[r] & ((((ulong)1) << id_bits) - 1));
  sorted_ids[r] = id;
  rank[id] = r;
}

// The triangles in Morton order, each as 9 floats: a work-item per triangle
// in id order reads its vertices through the index buffer in file order and
// stores the triangle at its rank: traversal then reads leaf triangles from
// nearby memory. Scattered stores overlap where the scattered loads of
// gathering in Morton order waited on each other (dragon, 2 cores: the
// stage's 21-23 ms went to 16-18). Asking kGatherAhead triangles ahead for
// the vertices and for the line the store will write took a further quarter
// off this kernel's samples.
__kernel void scatter_triangles(__global const uint* rank, uint n, __global const float* local_pos,
                                __global const uint* tri_vertices, __global const float* transforms,
                                __global const uint* mesh_tri_first, uint mesh_count,
                                __global float* sorted_tris) {
  uint t = get_global_id(0);
  if (t >= n) return;
  SceneInput in = {local_pos, tri_vertices, transforms, mesh_tri_first, mesh_count};
  prefetch_triangle_ahead(in, t, n - 1);
  prefetch_line(sorted_tris + 9 * rank[min(t + kGatherAhead, n - 1)]);
  float3 a, b, c;
  load_world_triangle(in, t, &a, &b, &c);
  uint r = rank[t];
  vstore3(a, 3 * r + 0, sorted_tris);
  vstore3(b, 3 * r + 1, sorted_tris);
  vstore3(c, 3 * r + 2, sorted_tris);
}

// The vertex ids of each triangle in Morton order, kept for the BVH refits:
// a refit then reads them in order instead of gathering them by triangle id.
__kernel void sorted_corners(__global const uint* sorted_ids, uint n,
                             __global const uint* tri_vertices, __global uint* corners) {
  uint r = get_global_id(0);
  if (r >= n) return;
  vstore3(vload3(sorted_ids[r], tri_vertices), r, corners);
}

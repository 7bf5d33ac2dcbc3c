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
// Path compression, all nodes at once: a node's essential parent is its
// nearest essential ancestor in the conceptual tree. For split node i (bit
// h_i) covering leaves [l, r] (the maximal run sharing the code bits above
// h_i), the candidates are the split nodes just outside the run, l - 1 and r;
// both split on higher bits, and the parent is the lower of the two, since
// the higher one is also an ancestor of the lower. A leaf is the run [k, k].
// Each node writes its own link into its parent, so no serial walk and no
// synchronisation is needed (compare Karras 2012 and Apetrei 2014).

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

// Writes the distinct codes in order and where each run starts in the sorted
// keys (trunk_start); the scan total is the number of distinct codes.
__kernel void unique_compact(__global const ulong* keys, uint n, uint chunk, uint blocks,
                             uint id_bits, __global const uint* offsets, __global ulong* codes,
                             __global uint* trunk_start) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint out = offsets[g];
  for (uint i = begin; i < end; ++i) {
    ulong c = key_code(keys[i], id_bits);
    if (i == 0 || c != key_code(keys[i - 1], id_bits)) {
      codes[out] = c;
      trunk_start[out] = i;
      ++out;
    }
  }
}

// Triangles (by centroid) in the runs [l, r].
inline uint triangles_in(__global const uint* trunk_start, uint count, uint n, uint l, uint r) {
  return (r + 1 < count ? trunk_start[r + 1] : n) - trunk_start[l];
}

// The run of codes around [lo, hi] that agree with codes[lo] above bit `bit`:
// grows left from lo and right from hi with galloping then binary search.
inline uint run_begin(__global const ulong* codes, uint lo, uint bit) {
  ulong prefix = codes[lo] >> bit;
  uint step = 1, l = lo;
  while (step <= l && (codes[l - step] >> bit) == prefix) {
    l -= step;
    step <<= 1;
  }
  // codes[l] matches; codes[l - step] (if it exists) does not.
  for (step >>= 1; step > 0; step >>= 1) {
    if (step <= l && (codes[l - step] >> bit) == prefix) l -= step;
  }
  return l;
}

inline uint run_end(__global const ulong* codes, uint hi, uint count, uint bit) {
  ulong prefix = codes[hi] >> bit;
  uint step = 1, r = hi;
  while (r + step < count && (codes[r + step] >> bit) == prefix) {
    r += step;
    step <<= 1;
  }
  for (step >>= 1; step > 0; step >>= 1) {
    if (r + step < count && (codes[r + step] >> bit) == prefix) r += step;
  }
  return r;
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

// One work-item per split node k: its plane and the run of leaves [l, r] it
// covers, stored for link_nodes.
__kernel void node_ranges(__global const ulong* codes, __global const uint* header,
                          __global const Grid* grid, __global const uint* extract,
                          __global KdNode* nodes, __global uint2* ranges) {
  uint k = get_global_id(0);
  uint count = header[kHeaderLeaves];
  if (k + 1 >= count) return;
  uint bit = highest_differing_bit(codes[k], codes[k + 1]);
  nodes[k].plane = split_plane(grid, extract, codes[k + 1], bit);
  ranges[k] = (uint2)(run_begin(codes, k, bit), run_end(codes, k + 1, count, bit));
}

// One work-item per leaf k; item k also handles split node k (k < count - 1).
// A split node whose runs hold at most max_leaf_size triangles is collapsed
// into one leaf, numbered by its first run: smaller trees, and far fewer
// references, since a leaf per triangle makes nearly every triangle straddle.
// Leaf slots that end up in the tree are flagged in leaf_used; their compact
// numbers come from a scan (relabel_leaves).
__kernel void link_nodes(__global const ulong* codes, __global const uint2* ranges,
                         __global const uint* trunk_start, uint n, uint max_leaf_size,
                         __global const Grid* grid, __global KdNode* nodes,
                         __global uint* leaf_used, __global uint* header) {
  uint k = get_global_id(0);
  uint count = header[kHeaderLeaves];
  if (k >= count) return;
  if (count == 1) {
    header[kHeaderRoot] = 1u;  // leaf 0
    leaf_used[0] = 1u;
    return;
  }
  for (uint pass = 0; pass < 2; ++pass) {
    uint l, r, ref;
    if (pass == 0) {
      l = r = k;
      ref = (k << 1) | 1u;  // the leaf of run k
    } else {
      if (k + 1 >= count) break;
      uint2 range = ranges[k];
      l = range.x;
      r = range.y;
      bool collapsed = triangles_in(trunk_start, count, n, l, r) <= max_leaf_size;
      ref = collapsed ? ((l << 1) | 1u) : (k << 1);
    }
    bool has_left = l > 0, has_right = r + 1 < count;
    uint parent = 0;
    bool as_left = false;
    if (has_left || has_right) {
      uint bit_left = has_left ? highest_differing_bit(codes[l - 1], codes[l]) : 64u;
      uint bit_right = has_right ? highest_differing_bit(codes[r], codes[r + 1]) : 64u;
      // The lower candidate (smaller bit) is the nearest essential ancestor.
      as_left = bit_right < bit_left;
      parent = as_left ? r : l - 1;
      uint2 pr = ranges[parent];
      if (triangles_in(trunk_start, count, n, pr.x, pr.y) <= max_leaf_size)
        continue;  // inside a leaf
      if (as_left) {
        nodes[parent].axis_left = ((uint)grid->axis_of_bit[bit_right] << 30) | ref;
      } else {
        nodes[parent].right = ref;
      }
    } else {
      header[kHeaderRoot] = ref;
    }
    if (ref_is_leaf(ref)) {
      leaf_used[ref_index(ref)] = 1u;
    } else {
      atomic_inc(&header[kHeaderNodes]);
    }
  }
}

inline uint relabel(uint ref, __global const uint* leaf_ids) {
  return ref_is_leaf(ref) ? ((leaf_ids[ref_index(ref)] << 1) | 1u) : ref;
}

// Renumbers leaf references from slots (one per distinct code) to compact
// leaf numbers, the exclusive scan of leaf_used. Node slots that are not in
// the tree still hold the fill pattern (right == kNoChild) and are skipped.
__kernel void relabel_leaves(__global KdNode* nodes, __global const uint* leaf_ids,
                             __global uint* header) {
  uint k = get_global_id(0);
  uint count = header[kHeaderLeaves];
  if (k == 0) header[kHeaderRoot] = relabel(header[kHeaderRoot], leaf_ids);
  if (k + 1 >= count) return;
  KdNode node = nodes[k];
  if (node.right == kNoChild) return;
  nodes[k].axis_left = (node.axis_left & 0xC0000000u) | relabel(node_left(node), leaf_ids);
  nodes[k].right = relabel(node.right, leaf_ids);
}

// The triangles in Morton order, each as 9 floats, with their global ids:
// traversal then reads leaf triangles from nearby memory.
__kernel void gather_triangles(__global const ulong* keys, uint n, uint id_bits,
                               __global const float* world, __global const uint* tri_vertices,
                               __global float* sorted_tris, __global uint* sorted_ids) {
  uint r = get_global_id(0);
  if (r >= n) return;
  uint id = (uint)(keys[r] & ((((ulong)1) << id_bits) - 1));
  uint3 idx = vload3(id, tri_vertices);
  vstore3(load_vertex(world, idx.x), 3 * r + 0, sorted_tris);
  vstore3(load_vertex(world, idx.y), 3 * r + 1, sorted_tris);
  vstore3(load_vertex(world, idx.z), 3 * r + 2, sorted_tris);
  sorted_ids[r] = id;
}

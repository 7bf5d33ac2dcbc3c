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
//
// Where more triangles than a leaf holds share a code (their centres in one
// cell: a detailed object in a much larger scene, a dense cluster), the code
// is extended below its lowest bit by a sub code on that cell (below), so
// that both structures split such a run instead of keeping it as one leaf.

inline ulong key_code(ulong key, uint id_bits) { return key >> id_bits; }

// Highest differing bit of two distinct codes.
inline uint highest_differing_bit(ulong a, ulong b) { return 63u - (uint)clz(a ^ b); }

// The cell index on axis a held by the code bits of `code`.
inline uint code_axis(__global const uint* extract, uint a, ulong code) {
  __global const uint* t = extract + a * 8 * 256;
  uint k = 0;
  for (uint byte = 0; byte < 8; ++byte) k |= t[byte * 256 + (uint)((code >> (8 * byte)) & 255)];
  return k;
}

// Cell boundary k on axis a, clamped into the root region so that float
// rounding never puts a plane outside it.
inline float cell_boundary(__global const Grid* grid, uint a, uint k) {
  float p = grid->origin[a] + (float)k * grid->cell[a];
  return clamp(p, grid->bounds_lo[a], grid->bounds_hi[a]);
}

// The plane position of a split on code bit `bit` whose right side starts
// with code `right`: the right code's cell index on that axis, cut to the
// levels at and above the bit, mapped back to space.
inline float split_plane(__global const Grid* grid, __global const uint* extract, ulong right,
                         uint bit) {
  uint a = grid->axis_of_bit[bit];
  ulong masked = right & ~((((ulong)1) << bit) - 1);
  return cell_boundary(grid, a, code_axis(extract, a, masked));
}

// Sub codes. A run of equal codes longer than max_leaf_size is ordered by a
// second Morton code of its triangles' box centres on its own cell: 10 bits
// an axis (x at bits 3i + 2, y at 3i + 1, z at 3i for level i, 9 the top),
// as Embree's Morton builder re-encodes such a run on its own bounds. The
// cell, not the run's centroid bounds, is the sub grid's frame so that a
// split on a sub code bit has a plane a function of the code and the sub code
// alone, nested in the code's cell (the kd-tree needs the plane; the BVH
// only the order). An axis gets only the sub levels float32 resolves at the
// cell's coordinates (cells no smaller than about 4 ulps, as grid_setup
// caps the code's): the rest stay 0. Together with the code, that reaches
// float resolution on the scene's own scale (the dragon's 44 code bits leave
// cells of 2^-15 of the scene, the sub code 2^-25).
#define kSubBits 30u

inline uint sub_axis(uint bit) { return 2u - bit % 3u; }
inline uint sub_level(uint bit) { return bit / 3u; }

// The 10-bit cell index on axis a held by sub code `sub`.
inline uint sub_code_axis(uint sub, uint a) {
  uint q = 0;
  for (uint i = 0; i < 10; ++i) q |= ((sub >> (3u * i + 2u - a)) & 1u) << i;
  return q;
}

// The frame of the sub grid of code `code`'s cell on each axis: its lower
// side, the sub cells per unit length (0 on an axis without code bits or
// without float resolution to spare), and the unused low levels.
typedef struct {
  float lo[3];
  float scale[3];
  uint shift[3];
} SubGrid;

inline SubGrid sub_grid_of(__global const Grid* grid, __global const uint* extract, ulong code) {
  SubGrid s;
  for (uint a = 0; a < 3; ++a) {
    float cell = grid->cell[a];
    float lo = cell_boundary(grid, a, code_axis(extract, a, code));
    float magnitude = fmax(fabs(lo), fabs(lo + cell));
    float ratio = cell / fmax(magnitude * 0x1.0p-21f, FLT_MIN);
    uint levels = (grid->bits[a] > 0 && ratio >= 2.0f) ? min(10u, (uint)floor(log2(ratio))) : 0u;
    s.lo[a] = lo;
    s.scale[a] = levels ? (float)(1u << levels) / cell : 0.0f;
    s.shift[a] = 10u - levels;
  }
  return s;
}

inline uint sub_code(SubGrid s, float3 centre) {
  float c[3] = {centre.x, centre.y, centre.z};
  uint sub = 0;
  for (uint a = 0; a < 3; ++a) {
    float top = (float)((1023u >> s.shift[a]));
    uint q = (uint)clamp((c[a] - s.lo[a]) * s.scale[a], 0.0f, top) << s.shift[a];
    sub |= spread10(q) << (2u - a);
  }
  return sub;
}

// The plane of a split on sub code bit `bit` whose right side starts with
// (code, sub): the sub cell boundary on that axis, cut to the levels at and
// above the bit, inside the code's cell.
inline float sub_plane(__global const Grid* grid, __global const uint* extract, ulong code,
                       uint sub, uint bit) {
  uint a = sub_axis(bit), level = sub_level(bit);
  uint k = code_axis(extract, a, code);
  float lo = cell_boundary(grid, a, k), hi = cell_boundary(grid, a, k + 1);
  uint q = (sub_code_axis(sub, a) >> level) << level;
  return clamp(lo + (float)q * (grid->cell[a] * (1.0f / 1024.0f)), lo, hi);
}

// Two passes, one work-item per block each, so that no work-item reads keys
// another is rewriting. mark_long_runs finds the runs of equal codes longer
// than max_leaf_size that start in its block (reading the keys only). Each is
// listed by its first position in the block's own part of `runs`
// (runs[begin + m]: fewer runs start in a block than it has keys), their
// number in run_count[block], its length in subs at its first position, and
// gets, at each of its positions in scratch, its sub code (of each
// triangle's box centre as the bounds pass computes it) above its id. Any
// long run sets header[kHeaderSubCodes]; without one, the passes after it
// need not read subs (nor clear_subs zero them). Without a run of equal sorted
// bits longer than a leaf (header[kHeaderMaybeLongRuns], from the sort) there
// is no long run, and the pass only says so.
//
// A run of more than L = max_leaf_size keys holds at least one position that
// is a multiple of L, so the pass looks only there: at each multiple m, unless
// m - L holds the same code (the run was met at an earlier multiple), it finds
// the run's start (fewer than L steps back) and, if that start is in the
// block, its end. It reads about 3 keys in L instead of every key (the
// dragon's BVH, whose sort does flag runs longer than its leaves of 8, spent
// 2.4% of a rebuild's samples reading them all).
__kernel void mark_long_runs(__global const ulong* keys, __global ulong* scratch, uint n,
                             uint chunk, uint blocks, uint id_bits, uint max_leaf_size,
                             __global const Grid* grid, __global const uint* extract,
                             __global const float* local_pos, __global const uint* tri_vertices,
                             __global const float* transforms, __global const uint* mesh_tri_first,
                             uint mesh_count, __global uint* runs, __global uint* run_count,
                             __global uint* subs, __global uint* header) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  if (header[kHeaderMaybeLongRuns] == 0u) {
    run_count[g] = 0u;
    return;
  }
  uint begin = g * chunk, end = min(n, begin + chunk);
  ulong id_mask = (((ulong)1) << id_bits) - 1;
  SceneInput in = {local_pos, tri_vertices, transforms, mesh_tri_first, mesh_count};
  uint step = max_leaf_size;
  // A run starting at s in the block holds a multiple of L in [s, s + L).
  uint last = min(n, end + step - 1u);
  uint listed = 0;
  for (uint m = (begin + step - 1u) / step * step; m < last; m += step) {
    ulong code = key_code(keys[m], id_bits);
    if (m >= step && key_code(keys[m - step], id_bits) == code) continue;
    uint i = m;
    while (i > 0 && key_code(keys[i - 1], id_bits) == code) --i;
    if (i < begin || i >= end) continue;  // another block's run
    uint j = m + 1;
    while (j < n && key_code(keys[j], id_bits) == code) ++j;
    if (j - i <= max_leaf_size) continue;
    runs[begin + listed] = i;
    subs[i] = j - i;
    ++listed;
    SubGrid frame = sub_grid_of(grid, extract, code);
    for (uint k = i; k < j; ++k) {
      uint id = (uint)(keys[k] & id_mask);
      float3 a, b, c, tlo, thi;
      load_world_triangle(in, id, &a, &b, &c);
      triangle_box(a, b, c, &tlo, &thi);
      scratch[k] = ((ulong)sub_code(frame, 0.5f * (tlo + thi)) << 32) | id;
    }
  }
  run_count[g] = listed;
  if (listed > 0) atomic_or(&header[kHeaderSubCodes], 1u);
}

// Where some run got sub codes, every key outside the long runs gets sub code
// 0 (the block's own keys but its listed runs' starts, which hold their
// lengths).
__kernel void clear_subs(uint n, uint chunk, uint blocks, __global const uint* runs,
                         __global const uint* run_count, __global const uint* header,
                         __global uint* subs) {
  uint g = get_global_id(0);
  if (g >= blocks || header[kHeaderSubCodes] == 0u) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint listed = run_count[g], m = 0;
  for (uint k = begin; k < end; ++k) {
    if (m < listed && runs[begin + m] == k) {
      ++m;
      continue;
    }
    subs[k] = 0u;
  }
}

// Then order_long_runs reorders each run its block listed by (sub code, id)
// with a stable LSD radix sort of 10 bits a pass, between scratch and the
// run's own range of keys, and writes its keys back (same code, ids in the
// new order) with their sub codes; every other key keeps its place and the
// sub code 0 clear_subs gave it.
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

// The kd-tree's runs: of equal (code, sub code), the sub code 0 outside the
// long runs. Per block: how many keys start a new run (the first key always
// does).
__kernel void unique_count(__global const ulong* keys, __global const uint* subs, uint n,
                           uint chunk, uint blocks, uint id_bits, __global const uint* header,
                           __global uint* sums) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint count = 0;
  if (header[kHeaderSubCodes]) {
    for (uint i = begin; i < end; ++i) {
      count += (i == 0 || key_code(keys[i], id_bits) != key_code(keys[i - 1], id_bits) ||
                subs[i] != subs[i - 1])
                   ? 1u
                   : 0u;
    }
  } else {
    for (uint i = begin; i < end; ++i)
      count += (i == 0 || key_code(keys[i], id_bits) != key_code(keys[i - 1], id_bits)) ? 1u : 0u;
  }
  sums[g] = count;
}

// The kd-tree's split byte between two adjacent runs: code bit b as
// kSubBits + b, above every sub code bit; link_bottom_up only compares them.
inline uint kd_split_bit(ulong code_a, uint sub_a, ulong code_b, uint sub_b) {
  if (code_a != code_b) return kSubBits + highest_differing_bit(code_a, code_b);
  return 31u - (uint)clz(sub_a ^ sub_b);
}

// Writes, for each run in order, where it starts in the sorted keys
// (trunk_start), the split byte of each two adjacent runs (split_bits[j] for
// runs j and j + 1: split node j's), and what compact_tree derives split node
// j's plane from (plane_keys[j + 1]): run j + 1's code for a split on a code
// bit, or the plane itself (its float's bits) for a split on a sub code bit,
// whose plane needs the sub code too. The scan total is the number of runs.
__kernel void unique_compact(__global const ulong* keys, __global const uint* subs, uint n,
                             uint chunk, uint blocks, uint id_bits, __global const uint* header,
                             __global const uint* offsets, __global const Grid* grid,
                             __global const uint* extract, __global ulong* plane_keys,
                             __global uint* trunk_start, __global uchar* split_bits) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint out = offsets[g];
  bool live = header[kHeaderSubCodes] != 0;
  ulong before = begin > 0 ? key_code(keys[begin - 1], id_bits) : 0;
  uint sub_before = (live && begin > 0) ? subs[begin - 1] : 0u;
  for (uint i = begin; i < end; ++i) {
    ulong c = key_code(keys[i], id_bits);
    uint sub = live ? subs[i] : 0u;
    if (i == 0 || c != before || sub != sub_before) {
      ulong plane_key = c;
      if (out > 0) {
        uint bit = kd_split_bit(before, sub_before, c, sub);
        split_bits[out - 1] = (uchar)bit;
        if (bit < kSubBits) plane_key = as_uint(sub_plane(grid, extract, c, sub, bit));
      }
      plane_keys[out] = plane_key;
      trunk_start[out] = i;
      ++out;
    }
    before = c;
    sub_before = sub;
  }
}

// The BVH's radix tree is over every triangle, so that triangles sharing a
// code are split below it instead of making one leaf (as Embree's Morton
// builder splits them): over the sorted values (code, sub code, id), its
// splits on code bits, then sub code bits, then id bits (exact duplicates).
// Its runs, where link_bottom_up's climbs start, are its leaves, found from
// those splits (bvh_leaf_starts). The BVH's nodes need no planes, so none
// are derived from these bits.
// The BVH's split bit between sorted triangles a and b: of the values
// (code, sub code, id) laid out as code bits above kSubBits sub code bits
// above id_bits id bits.
inline uint bvh_split_bit(ulong key_a, uint sub_a, ulong key_b, uint sub_b, uint id_bits) {
  ulong ca = key_a >> id_bits, cb = key_b >> id_bits;
  if (ca != cb) return id_bits + kSubBits + highest_differing_bit(ca, cb);
  if (sub_a != sub_b) return id_bits + 31u - (uint)clz(sub_a ^ sub_b);
  return highest_differing_bit(key_a, key_b);
}

// Keys (or runs) per work-item of bvh_triangle_splits, compact_tree and sorted_ranks
// (kRunChunk, from device_types.hpp): a work-item over consecutive keys reads
// each key and the header once, where one per key reread both.

// The split bit of each two adjacent sorted triangles (tri_bits[i] for
// triangles i and i + 1), from which bvh_leaf_starts reads the leaves.
__kernel void bvh_triangle_splits(__global const ulong* keys, __global const uint* subs, uint n,
                                  uint id_bits, __global uchar* tri_bits,
                                  __global const uint* header) {
  uint begin = get_global_id(0) * kRunChunk;
  if (begin + 1 >= n) return;
  uint end = min(n - 1, begin + kRunChunk);
  bool live = header[kHeaderSubCodes] != 0;
  ulong key = keys[begin];
  uint sub = live ? subs[begin] : 0u;
  for (uint i = begin; i < end; ++i) {
    ulong next = keys[i + 1];
    uint next_sub = live ? subs[i + 1] : 0u;
    tri_bits[i] = (uchar)bvh_split_bit(key, sub, next, next_sub, id_bits);
    key = next;
    sub = next_sub;
  }
}

// Leaves before links. Split j (between sorted runs j and j + 1, or
// triangles for the BVH) covers the runs out to the nearest split on a
// higher bit either side: the radix tree's node ranges (the split bits of
// distinct keys never tie inside one). Whether it stays in the tree (covers
// more than a leaf) is therefore decided by at most a leaf's split bits
// either side, without linking the nodes below the leaves; link_bottom_up
// then climbs from the leaves alone. Leaves larger than kLeafSearch would
// make the search cost more than the climb it saves: those builds climb from
// every run (kLeafSearch, from device_types.hpp).

// The high bit of each byte of w whose value is above `bit` (every byte,
// `bit` included, below 128: split bits are at most 63 + kSubBits). Each
// byte of (0x80 + bit) - byte lies in 1..255, so no borrow crosses bytes.
inline ulong bytes_above(ulong w, uint bit) {
  ulong high = 0x8080808080808080ul;
  return ~((high | (0x0101010101010101ul * (ulong)bit)) - w) & high;
}

// The runs of split j's node at or left of j (positions j, j - 1, ...), at
// most cap: 8 split bits compared at once (a byte loop near the start), the
// nearest one above j's ending the node. (A byte loop alone mispredicted its
// exits, a different one per split: the BVH's search took 648 perf samples
// per 30 dragon rebuilds against 334.) as_ulong reads the bytes
// little-endian, as every device this engine targets stores them.
inline uint reach_left(__global const uchar* bits, uint j, uint cap) {
  uint bit = bits[j], reach = 1;
  while (reach < cap) {
    if (j < reach + 7u) {
      while (reach < cap && reach <= j && bits[j - reach] < bit) ++reach;
      break;
    }
    // Bytes j - reach - 7 .. j - reach, the nearest in the top byte.
    ulong stop = bytes_above(as_ulong(vload8(0, bits + j - reach - 7u)), bit);
    if (stop != 0) {
      reach += (uint)clz(stop) / 8u;
      break;
    }
    reach += 8u;
  }
  return min(reach, cap);
}

// The runs of split j's node right of j (positions j + 1, j + 2, ...), at
// most cap, of `splits` splits.
inline uint reach_right(__global const uchar* bits, uint splits, uint j, uint cap) {
  uint bit = bits[j], reach = 1;
  while (reach < cap) {
    if (j + reach + 8u > splits) {
      while (reach < cap && j + reach < splits && bits[j + reach] < bit) ++reach;
      break;
    }
    // Bytes j + reach .. j + reach + 7, the nearest in the lowest byte.
    ulong stop = bytes_above(as_ulong(vload8(0, bits + j + reach)), bit);
    if (stop != 0) {
      reach += (63u - (uint)clz(stop & (~stop + 1ul))) / 8u;
      break;
    }
    reach += 8u;
  }
  return min(reach, cap);
}

// Whether split b between sorted triangles b and b + 1 (of n) stays in the
// BVH: whether it covers more than max_leaf_size triangles.
inline bool bvh_split_kept(__global const uchar* tri_bits, uint n, uint max_leaf_size, uint b) {
  uint left = reach_left(tri_bits, b, max_leaf_size + 1u);
  if (left > max_leaf_size) return true;
  return left + reach_right(tri_bits, n - 1u, b, max_leaf_size + 1u - left) > max_leaf_size;
}

// The BVH's leaves, the maximal subtrees of at most max_leaf_size triangles,
// found before any node is linked: a leaf starts at triangle 0 and after
// every kept split (starts[i] says whether triangle i starts one). Per block:
// how many leaves start in it. The climb (link_bottom_up) then starts from
// the leaves instead of from every triangle: the dragon's 871K climbers
// become its leaves, a fifth as many.
__kernel void bvh_leaf_starts(__global const uchar* tri_bits, uint n, uint chunk, uint blocks,
                              uint max_leaf_size, __global uchar* starts, __global uint* sums) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint count = 0;
  for (uint i = begin; i < end; ++i) {
    bool first =
        i == 0 || max_leaf_size > kLeafSearch || bvh_split_kept(tri_bits, n, max_leaf_size, i - 1);
    starts[i] = first ? 1 : 0;
    count += first ? 1u : 0u;
  }
  sums[g] = count;
}

// The BVH's runs are its leaves: where each starts (trunk_start) and the
// split bit of each two adjacent leaves (split_bits, the bit between the
// last triangle of one and the first of the next), at the places the scan of
// bvh_leaf_starts' counts gave; the scan total is the number of leaves. (The
// BVH's nodes need no planes, so no codes are kept.)
__kernel void bvh_leaf_compact(__global const uchar* tri_bits, __global const uchar* starts, uint n,
                               uint chunk, uint blocks, __global const uint* offsets,
                               __global uint* trunk_start, __global uchar* split_bits) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint out = offsets[g];
  for (uint i = begin; i < end; ++i) {
    if (!starts[i]) continue;
    if (out > 0) split_bits[out - 1] = tri_bits[i - 1];
    trunk_start[out] = i;
    ++out;
  }
}

// Triangles (by centroid) in the runs [l, r].
inline uint triangles_in(__global const uint* trunk_start, uint count, uint n, uint l, uint r) {
  return (r + 1 < count ? trunk_start[r + 1] : n) - trunk_start[l];
}

// The kd-tree's leaves from its runs the same way (a run holds one or more
// triangles, so a split spanning more than max_leaf_size runs stays): per
// block of runs, which start a leaf (starts) and how many.
__kernel void kd_leaf_starts(__global const uchar* split_bits, __global const uint* trunk_start,
                             uint count, uint n, uint chunk, uint blocks, uint max_leaf_size,
                             __global uchar* starts, __global uint* sums) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(count, begin + chunk);
  uint leaves = 0;
  for (uint k = begin; k < end; ++k) {
    bool first = k == 0;
    if (!first) {
      uint j = k - 1;  // the split before run k
      uint left = reach_left(split_bits, j, max_leaf_size + 1u);
      uint right = left > max_leaf_size
                       ? 0u
                       : reach_right(split_bits, count - 1u, j, max_leaf_size + 1u - left);
      first = left + right > max_leaf_size ||
              triangles_in(trunk_start, count, n, j + 1u - left, j + right) > max_leaf_size;
    }
    starts[k] = first ? 1 : 0;
    leaves += first ? 1u : 0u;
  }
  sums[g] = leaves;
}

// The kd-tree's runs merged into its leaves, at the places the scan of
// kd_leaf_starts' counts gave: each leaf's first triangle (leaf_start), the
// split bit between each two adjacent leaves (leaf_bits) and the plane key
// of each leaf's first run (leaf_plane_keys, compact_tree's plane of the
// split before it).
__kernel void kd_leaf_compact(__global const uchar* split_bits, __global const uint* trunk_start,
                              __global const ulong* plane_keys, __global const uchar* starts,
                              uint count, uint chunk, uint blocks, __global const uint* offsets,
                              __global uint* leaf_start, __global uchar* leaf_bits,
                              __global ulong* leaf_plane_keys) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(count, begin + chunk);
  uint out = offsets[g];
  for (uint k = begin; k < end; ++k) {
    if (!starts[k]) continue;
    if (out > 0) leaf_bits[out - 1] = split_bits[k - 1];
    leaf_start[out] = trunk_start[k];
    leaf_plane_keys[out] = plane_keys[k];
    ++out;
  }
}

#define kNoBound 0xFFFFFFFFu

// Path compression, bottom up (the paper's "upward tracing every path
// starting from leaf nodes"; the hand-off between the two children of a node
// follows Apetrei 2014). One work-item per run k starts at the leaf [k, k] and
// climbs: the parent of the node covering runs [l, r] is split node r when
// bit(r) < bit(l - 1) (it is then the left child), else split node l - 1 (the
// right child), where bit(j) is the highest differing bit of codes j and
// j + 1 (split_bits, from unique_compact or bvh_leaf_compact: a byte each instead of two 8-byte
// codes each, which took 10-25% off this kernel's samples on the dragon): the
// nearer essential ancestor is the one on the lower bit. Each child
// writes its reference into its side of the parent, then swaps its outer
// bound into the parent's bound word: the first to arrive stops, the second
// learns the parent's whole range and climbs on. Every split node is reached
// exactly twice, so the work is linear and no search is needed.
//
// A node whose runs hold at most max_leaf_size triangles is collapsed: it is
// written into its parent as the leaf of its first run. (The runs are the
// leaves already, merged by kd_leaf_starts or found by bvh_leaf_starts,
// unless leaves are larger than kLeafSearch; a run the search split off
// needlessly is merged back here.) in_tree[k] says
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
// in-order (Morton) order without gaps. A work-item per kRunChunk runs
// writes, for each of its runs k, the first triangle of leaf k's runs
// (leaf_home) when run k starts a leaf, and split node k when it is in the
// tree: its plane from the highest differing bit of runs k and k + 1 (the
// paper's Observation 1; for a split on a sub code bit, the plane
// unique_compact computed), its children's compact references and its split
// leaf.
__kernel void compact_tree(__global const ulong* plane_keys, __global const uchar* split_bits,
                           uint planes, __global const uint* trunk_start, uint n,
                           __global const Grid* grid, __global const uint* extract,
                           __global const uint* children, __global const uint* node_ids,
                           __global const uint* leaf_ids, __global KdNode* nodes,
                           __global uint* leaf_home, __global uint* split_leaf,
                           __global uint* header) {
  uint count = header[kHeaderLeaves];
  uint begin = get_global_id(0) * kRunChunk;
  if (begin >= count) return;
  uint end = min(count, begin + kRunChunk);
  uint leaf_total = header[kHeaderLeafCount], node_total = header[kHeaderNodes];
  if (begin == 0) leaf_home[leaf_total] = n;
  for (uint k = begin; k < end; ++k) {
    if (flag_of_scan(leaf_ids, k, count, leaf_total)) leaf_home[leaf_ids[k]] = trunk_start[k];
    if (k + 1 >= count || !flag_of_scan(node_ids, k, count - 1, node_total)) continue;
    uint2 c = (uint2)(children[2 * k], children[2 * k + 1]);
    KdNode node;
    // The BVH reads only a node's children (planes 0): its nodes get no plane.
    uint axis = 0;
    node.plane = 0.0f;
    if (planes) {
      uint bit = split_bits[k];
      ulong plane_key = plane_keys[k + 1];
      if (bit >= kSubBits) {
        axis = grid->axis_of_bit[bit - kSubBits];
        node.plane = split_plane(grid, extract, plane_key, bit - kSubBits);
      } else {
        axis = sub_axis(bit);
        node.plane = as_float((uint)plane_key);
      }
    }
    node.axis_left = (axis << 30) | compact_ref(c.x, node_ids, leaf_ids);
    node.right = compact_ref(c.y, node_ids, leaf_ids);
    nodes[node_ids[k]] = node;
    // The right subtree's leftmost leaf starts at run k + 1: the left subtree
    // holds the leaves numbered below it (tree_regions).
    split_leaf[node_ids[k]] = leaf_ids[k + 1];
  }
}

// The root's compact reference (one work-item, after compact_tree has read
// the old one).
__kernel void compact_root(__global const uint* node_ids, __global const uint* leaf_ids,
                           __global uint* header) {
  header[kHeaderRoot] = compact_ref(header[kHeaderRoot], node_ids, leaf_ids);
}

// Each sorted triangle's global id (sorted_ids), and each triangle's place
// in the Morton order (rank, the inverse), from the sorted keys; kRunChunk
// keys a work-item.
__kernel void sorted_ranks(__global const ulong* keys, uint n, uint id_bits,
                           __global uint* sorted_ids, __global uint* rank) {
  uint begin = get_global_id(0) * kRunChunk;
  if (begin >= n) return;
  uint end = min(n, begin + kRunChunk);
  ulong mask = (((ulong)1) << id_bits) - 1;
  for (uint r = begin; r < end; ++r) {
    uint id = (uint)(keys[r] & mask);
    sorted_ids[r] = id;
    rank[id] = r;
  }
}

// The triangles in Morton order, each as 9 floats: a work-item per
// kScatterChunk triangles in id order reads their vertices through the index
// buffer in file order and stores each triangle at its rank: traversal then
// reads leaf triangles from nearby memory. Scattered stores overlap where the
// scattered loads of gathering in Morton order waited on each other (dragon,
// 2 cores: the stage's 21-23 ms went to 16-18). Asking kGatherAhead
// triangles ahead for the vertices and for the line the store will write took
// a further quarter off this kernel's samples; taking several triangles per
// work-item loads their mesh's transform once (transform_of).
__kernel void scatter_triangles(__global const uint* rank, uint n, __global const float* local_pos,
                                __global const uint* tri_vertices, __global const float* transforms,
                                __global const uint* mesh_tri_first, uint mesh_count,
                                __global float* sorted_tris) {
  uint begin = get_global_id(0) * kScatterChunk;
  if (begin >= n) return;
  uint end = min(n, begin + kScatterChunk);
  SceneInput in = {local_pos, tri_vertices, transforms, mesh_tri_first, mesh_count};
  uint mesh = mesh_count;
  Transform m;
  for (uint t = begin; t < end; ++t) {
    prefetch_triangle_ahead(in, t, n - 1);
    prefetch_line(sorted_tris + 9 * rank[min(t + kGatherAhead, n - 1)]);
    transform_of(in, t, &mesh, &m);
    float3 a, b, c;
    transform_corners(m, local_pos, vload3(t, tri_vertices), &a, &b, &c);
    uint r = rank[t];
    vstore3(a, 3 * r + 0, sorted_tris);
    vstore3(b, 3 * r + 1, sorted_tris);
    vstore3(c, 3 * r + 2, sorted_tris);
  }
}

// The vertex ids of each triangle in Morton order, kept for the BVH refits:
// a refit then reads them in order instead of gathering them by triangle id.
__kernel void sorted_corners(__global const uint* sorted_ids, uint n,
                             __global const uint* tri_vertices, __global uint* corners) {
  uint r = get_global_id(0);
  if (r >= n) return;
  vstore3(vload3(sorted_ids[r], tri_vertices), r, corners);
}

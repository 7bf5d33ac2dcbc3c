// Stage 2: the Morton grid and each triangle's 64-bit key (code << id_bits | id).
//
// The paper quantizes primitives on a regular grid and interleaves the bits of
// x, y, z. Here the grid follows the scene's extents (extended Morton codes,
// Vinkler et al. 2017): each next bit, from the top, goes to the axis whose
// cells are currently longest, so a flat or long scene spends no bits on its
// thin axis. An axis gets no more bits than float32 can resolve at its
// coordinates' magnitude: finer cells would only produce coincident planes.

// One work-item: reduce the partial bounds and lay out the grid.
__kernel void grid_setup(__global const float* partials, uint partial_count, uint code_bit_budget,
                         uint id_bits, __global Grid* grid_out) {
  float3 cmin = (float3)(INFINITY), cmax = (float3)(-INFINITY);
  float3 bmin = (float3)(INFINITY), bmax = (float3)(-INFINITY);
  for (uint g = 0; g < partial_count; ++g) {
    __global const float* p = partials + 12 * g;
    cmin = fmin(cmin, vload3(0, p));
    cmax = fmax(cmax, vload3(1, p));
    bmin = fmin(bmin, vload3(2, p));
    bmax = fmax(bmax, vload3(3, p));
  }
  Grid grid;
  float c_lo[3] = {cmin.x, cmin.y, cmin.z};
  float c_hi[3] = {cmax.x, cmax.y, cmax.z};
  float b_lo[3] = {bmin.x, bmin.y, bmin.z};
  float b_hi[3] = {bmax.x, bmax.y, bmax.z};
  float extent[3];
  uint cap[3];
  for (uint a = 0; a < 3; ++a) {
    extent[a] = c_hi[a] - c_lo[a];
    float magnitude = fmax(fabs(c_lo[a]), fabs(c_hi[a]));
    // Cells no smaller than about 4 ulps of the coordinates (2^-21 relative).
    float ratio = extent[a] / fmax(magnitude * 0x1.0p-21f, FLT_MIN);
    cap[a] = (extent[a] > 0.0f && ratio >= 2.0f) ? min(24u, (uint)floor(log2(ratio))) : 0u;
    grid.bits[a] = 0;
  }
  // Greedy allocation from the top bit down: split the currently longest cell.
  uchar order[64];
  uint used = 0;
  float cell_len[3] = {extent[0], extent[1], extent[2]};
  while (used < code_bit_budget) {
    int best = -1;
    for (uint a = 0; a < 3; ++a) {
      if (grid.bits[a] < cap[a] && (best < 0 || cell_len[a] > cell_len[best])) best = (int)a;
    }
    if (best < 0) break;
    order[used++] = (uchar)best;
    grid.bits[best] += 1;
    cell_len[best] *= 0.5f;
  }
  grid.code_bits = used;
  grid.id_bits = id_bits;
  for (uint b = 0; b < 64; ++b) {
    grid.axis_of_bit[b] = 3;
    grid.level_of_bit[b] = 0;
  }
  uint taken[3] = {0, 0, 0};
  for (uint j = 0; j < used; ++j) {
    uint a = order[j];
    uint bit = used - 1 - j;  // the j-th split is the j-th highest bit
    grid.axis_of_bit[bit] = (uchar)a;
    grid.level_of_bit[bit] = (uchar)(grid.bits[a] - 1 - taken[a]);
    taken[a] += 1;
  }
  for (uint a = 0; a < 3; ++a) {
    float cells = (float)(1u << grid.bits[a]);
    grid.origin[a] = c_lo[a];
    grid.cell[a] = grid.bits[a] ? extent[a] / cells : 0.0f;
    grid.inv_cell[a] = grid.bits[a] ? cells / extent[a] : 0.0f;
    grid.bounds_lo[a] = b_lo[a];
    grid.bounds_hi[a] = b_hi[a];
  }
  grid.origin[3] = grid.cell[3] = grid.inv_cell[3] = 0.0f;
  grid.bounds_lo[3] = grid.bounds_hi[3] = 0.0f;
  grid.bits[3] = 0;
  grid.pad0 = grid.pad1 = 0;
  *grid_out = grid;
}

// Lookup tables that turn the general bit layout into a few table reads:
//   deposit[(a * 3 + byte) * 256 + v]: code bits for byte `byte` of q_a = v;
//   extract[(a * 8 + byte) * 256 + v]: q_a bits held by byte `byte` of a code = v.
// One work-item per table of 256 entries (3 * 8 extract tables, then 3 * 3
// deposit tables): each reads the layout of its 8 bits once into registers
// and ORs at most 8 of them an entry. (A work-item per entry that scanned all
// 64 code bits for each deposit entry was a fixed 0.3 ms or so of every
// build on 2 cores, a fifth of a small mesh's BVH rebuild.) kMortonTables
// (device_types.hpp): the work-items.

__kernel void morton_tables(__global const Grid* grid, __global ulong* deposit,
                            __global uint* extract) {
  uint g = get_global_id(0);
  if (g >= kMortonTables) return;
  if (g < 3u * 8u) {
    // Code byte `byte`'s bits of axis a, as the q_a bit each holds.
    uint a = g / 8u, byte = g % 8u;
    uint level_bit[8];
    for (uint j = 0; j < 8; ++j) {
      uint bit = 8u * byte + j;
      level_bit[j] = grid->axis_of_bit[bit] == a ? 1u << grid->level_of_bit[bit] : 0u;
    }
    for (uint v = 0; v < 256; ++v) {
      uint q = 0;
      for (uint j = 0; j < 8; ++j) q |= ((v >> j) & 1u) ? level_bit[j] : 0u;
      extract[g * 256u + v] = q;
    }
  } else {
    // q_a's byte `byte` bits, as the code bit each goes to.
    uint t = g - 3u * 8u;
    uint a = t / 3u, byte = t % 3u;
    ulong code_bit[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (uint b = 0; b < 64; ++b) {
      uint level = grid->level_of_bit[b];
      if (grid->axis_of_bit[b] == a && level / 8u == byte) code_bit[level % 8u] = (ulong)1 << b;
    }
    for (uint v = 0; v < 256; ++v) {
      ulong code = 0;
      for (uint j = 0; j < 8; ++j) code |= ((v >> j) & 1u) ? code_bit[j] : 0ul;
      deposit[t * 256u + v] = code;
    }
  }
}

// The cell of coordinate c: floor((c - origin) * inv_cell) clamped to the
// grid. Clamped to [0, top] first, the conversion's truncation is the floor
// (PoCL's floor() is a long software sequence; this gives the same cells).
inline uint quantize(float c, float origin, float inv_cell, uint bits) {
  if (bits == 0) return 0;
  float top = (float)((1u << bits) - 1u);
  return (uint)clamp((c - origin) * inv_cell, 0.0f, top);
}

inline ulong deposit_axis(__global const ulong* deposit, uint a, uint q) {
  __global const ulong* t = deposit + a * 3 * 256;
  return t[q & 255u] | t[256 + ((q >> 8) & 255u)] | t[512 + ((q >> 16) & 255u)];
}

// Key of every triangle: its bounding-box centre's code, with its id below.
// The centres come from triangle_bounds_partial (x, y in the key's own slot).
// A work-item takes kMortonChunk consecutive triangles with the grid's
// fields read once: for one key each, they were reloaded for every key (the
// key stores may alias the grid).
__kernel void morton_keys(__global const float* centre_z, uint tri_count, __global const Grid* grid,
                          __global const ulong* deposit, __global ulong* keys) {
  uint begin = get_global_id(0) * kMortonChunk;
  if (begin >= tri_count) return;
  uint end = min(tri_count, begin + kMortonChunk);
  float3 origin = (float3)(grid->origin[0], grid->origin[1], grid->origin[2]);
  float3 inv_cell = (float3)(grid->inv_cell[0], grid->inv_cell[1], grid->inv_cell[2]);
  uint3 bits = (uint3)(grid->bits[0], grid->bits[1], grid->bits[2]);
  uint id_bits = grid->id_bits;
  for (uint t = begin; t < end; ++t) {
    float2 xy = as_float2(keys[t]);
    uint qx = quantize(xy.x, origin.x, inv_cell.x, bits.x);
    uint qy = quantize(xy.y, origin.y, inv_cell.y, bits.y);
    uint qz = quantize(centre_z[t], origin.z, inv_cell.z, bits.z);
    ulong code =
        deposit_axis(deposit, 0, qx) | deposit_axis(deposit, 1, qy) | deposit_axis(deposit, 2, qz);
    keys[t] = (code << id_bits) | (ulong)t;
  }
}

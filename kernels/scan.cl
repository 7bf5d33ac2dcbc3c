// Exclusive prefix sums in three launches: per-block sums, a scan of the block
// sums (one work-item: there are at most a few hundred), then each block scans
// itself from its offset. Used for the radix histograms and the leaf counts.

__kernel void block_sums(__global const uint* in, uint n, uint chunk, uint blocks,
                         __global uint* sums) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint s = 0;
  for (uint i = begin; i < end; ++i) s += in[i];
  sums[g] = s;
}

// Exclusive scan of sums[0..blocks); the grand total goes to total[total_index].
__kernel void scan_block_sums(__global uint* sums, uint blocks, __global uint* total,
                              uint total_index) {
  uint running = 0;
  for (uint g = 0; g < blocks; ++g) {
    uint s = sums[g];
    sums[g] = running;
    running += s;
  }
  total[total_index] = running;
}

// out may alias in: each element is read before it is written.
__kernel void block_scan(__global const uint* in, __global uint* out, uint n, uint chunk,
                         uint blocks, __global const uint* sums) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint running = sums[g];
  for (uint i = begin; i < end; ++i) {
    uint v = in[i];
    out[i] = running;
    running += v;
  }
}

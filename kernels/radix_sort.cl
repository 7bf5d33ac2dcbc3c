// Stage 3: LSD radix sort of 64-bit keys, RADIX_BITS (a build option) per pass.
// Only the code bits are sorted: keys start in id order and every pass is
// stable, so equal codes stay in id order without sorting the id bits.
//
// Each work-item owns a contiguous block and walks it serially: a private
// histogram, then a stable scatter to offsets from an exclusive scan of the
// digit-major histogram table hist[digit * blocks + block]. On a CPU device
// this streams memory; on a GPU more, smaller blocks give the parallelism.

#define kRadix (1u << RADIX_BITS)

__kernel void radix_histogram(__global const ulong* keys, uint n, uint chunk, uint shift,
                              uint blocks, __global uint* hist) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint counts[kRadix];
  for (uint d = 0; d < kRadix; ++d) counts[d] = 0;
  uint begin = g * chunk, end = min(n, begin + chunk);
  for (uint i = begin; i < end; ++i) counts[(uint)(keys[i] >> shift) & (kRadix - 1u)] += 1;
  for (uint d = 0; d < kRadix; ++d) hist[d * blocks + g] = counts[d];
}

__kernel void radix_scatter(__global const ulong* keys_in, __global ulong* keys_out, uint n,
                            uint chunk, uint shift, uint blocks, __global const uint* offsets) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint next[kRadix];
  for (uint d = 0; d < kRadix; ++d) next[d] = offsets[d * blocks + g];
  uint begin = g * chunk, end = min(n, begin + chunk);
  for (uint i = begin; i < end; ++i) {
    ulong k = keys_in[i];
    uint d = (uint)(k >> shift) & (kRadix - 1u);
    keys_out[next[d]++] = k;
  }
}

// The end of a sort of the top code bits only (BuildRun::sort_keys): keys_in
// is ordered by the bits at and above run_shift and, within each run of equal
// such bits, by triangle id (the passes are stable). Ordering every run by the
// whole key gives exactly the order a sort of every code bit gives, as the
// whole key is (code, id). One work-item per block writes the runs that start
// in it to keys_out, each ordered by insertion (a run is a few keys: about one
// triangle per cell at the sorted bits); a run longer than max_run is copied
// as it is and its length put in header[kHeaderLongRun], and the build sorts
// every code bit instead. Each run is read and written by one work-item only.
__kernel void sort_runs(__global const ulong* keys_in, __global ulong* keys_out, uint n, uint chunk,
                        uint blocks, uint run_shift, uint max_run, __global uint* header) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(n, begin + chunk);
  uint i = begin;
  if (i > 0 && i < end) {
    // Skip the end of the run that started in the block before.
    ulong before = keys_in[i - 1] >> run_shift;
    while (i < end && (keys_in[i] >> run_shift) == before) ++i;
  }
  while (i < end) {
    ulong top = keys_in[i] >> run_shift;
    uint j = i + 1;
    while (j < n && (keys_in[j] >> run_shift) == top) ++j;
    if (j - i <= max_run) {
      for (uint k = i; k < j; ++k) {
        ulong key = keys_in[k];
        uint m = k;
        for (; m > i && keys_out[m - 1] > key; --m) keys_out[m] = keys_out[m - 1];
        keys_out[m] = key;
      }
    } else {
      for (uint k = i; k < j; ++k) keys_out[k] = keys_in[k];
      atomic_max(&header[kHeaderLongRun], j - i);
    }
    i = j;
  }
}

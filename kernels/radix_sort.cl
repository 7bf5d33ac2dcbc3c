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

// The rest of a sort of the top code bits only (BuildRun::sort_keys), after
// one radix_scatter pass on the top digit: that pass leaves every bucket of
// equal top digit contiguous (offsets is its scanned histogram), and one
// work-item per bucket sorts it alone by the lower sorted digits, first_bit
// upward, with stable LSD passes over the bucket's range only. A bucket is a
// few thousand keys, so after its first pass it stays in cache, where a pass
// of the whole array per digit streamed every key through memory (dragon, 2
// cores: the sort's kernels took ~half the samples).
//
// The keys are then ordered by the bits at and above first_bit and, within a
// run of equal such bits, by triangle id (every pass is stable). Ordering
// each run by the whole key gives exactly the order of sorting every code
// bit, as the whole key is (code, id): by insertion, a run being a few keys
// (about one triangle per cell at the sorted bits). A run longer than max_run
// is left as it is and its length put in header[kHeaderLongRun]; the build
// then sorts every code bit instead. A run longer than max_leaf_size sets
// header[kHeaderMaybeLongRuns]: only then can a run of equal codes be longer
// than a leaf (mark_long_runs, tree.cl). The sorted keys end in `keys`;
// scratch is the other buffer of the sort.
__kernel void sort_buckets(__global ulong* keys, __global ulong* scratch, uint n, uint blocks,
                           uint first_bit, uint passes, __global const uint* offsets, uint max_run,
                           uint max_leaf_size, __global uint* header) {
  uint d = get_global_id(0);
  if (d >= kRadix) return;
  uint begin = offsets[d * blocks];
  uint end = d + 1 < kRadix ? offsets[(d + 1) * blocks] : n;
  if (begin == end) return;
  __global ulong* from = keys;
  __global ulong* to = scratch;
  // A pass's histogram does not depend on the keys' order, so each scatter
  // also counts the next pass's digits (count) instead of reading the bucket
  // once more for them.
  uint next[kRadix], count[kRadix];
  for (uint q = 0; q < kRadix; ++q) count[q] = 0;
  if (passes > 0) {
    for (uint i = begin; i < end; ++i) count[(uint)(from[i] >> first_bit) & (kRadix - 1u)] += 1;
  }
  for (uint p = 0; p < passes; ++p) {
    uint shift = first_bit + p * RADIX_BITS;
    uint sum = begin;
    for (uint q = 0; q < kRadix; ++q) {
      next[q] = sum;
      sum += count[q];
      count[q] = 0;
    }
    uint next_shift = shift + RADIX_BITS;
    for (uint i = begin; i < end; ++i) {
      ulong k = from[i];
      to[next[(uint)(k >> shift) & (kRadix - 1u)]++] = k;
      count[(uint)(k >> next_shift) & (kRadix - 1u)] += 1;
    }
    __global ulong* t = from;
    from = to;
    to = t;
  }
  // Runs of equal sorted bits, from `from` into `keys` (in place when they
  // are the same buffer: insertion reads each key before it moves any).
  for (uint i = begin; i < end;) {
    ulong top = from[i] >> first_bit;
    uint j = i + 1;
    while (j < end && (from[j] >> first_bit) == top) ++j;
    if (j - i > max_leaf_size) header[kHeaderMaybeLongRuns] = 1u;
    if (j - i <= max_run) {
      for (uint k = i; k < j; ++k) {
        ulong key = from[k];
        uint m = k;
        for (; m > i && keys[m - 1] > key; --m) keys[m] = keys[m - 1];
        keys[m] = key;
      }
    } else {
      if (from != keys) {
        for (uint k = i; k < j; ++k) keys[k] = from[k];
      }
      atomic_max(&header[kHeaderLongRun], j - i);
    }
    i = j;
  }
}

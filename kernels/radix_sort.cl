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

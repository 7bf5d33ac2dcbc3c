// The exclusive scan (scan.cl) and the LSD radix sort of 64-bit keys
// (radix_sort.cl) that both the build (Morton keys) and sorted traces (ray
// keys) run.
#pragma once

#include <cstdint>

#include "engine_impl.hpp"

namespace pathkd::detail {

/// One set of the scan and sort kernels: a caller that may run beside another
/// (two traces) makes its own, since kernel arguments are per kernel object.
struct SortKernels {
  cl::Kernel histogram, scatter, block_sums, scan_block_sums, block_scan;
  SortKernels() = default;
  /// From programs built from scan.cl and from radix_sort.cl.
  SortKernels(const cl::Program& scan, const cl::Program& sort);
};

/// Exclusive scan of n uints from `in` to `out` (they may alias); the total
/// goes to total_buffer[total_index]. block_sums holds block_count(n) uints.
void exclusive_scan(cl::CommandQueue& queue, SortKernels& k, const cl::Buffer& in,
                    const cl::Buffer& out, uint32_t n, const cl::Buffer& block_sums,
                    const cl::Buffer& total_buffer, uint32_t total_index);

/// Stable LSD radix sort of n keys by their bits [first_bit, first_bit + bits),
/// radix_bits (the sort program's RADIX_BITS) a pass, between *in and *out.
/// Returns the one holding the sorted keys (the other is scratch). histogram
/// holds 2^radix_bits * block_count(n) uints, block_sums block_count of that;
/// the scans' totals go to total_buffer[total_index].
cl::Buffer* radix_sort(cl::CommandQueue& queue, SortKernels& k, cl::Buffer* in, cl::Buffer* out,
                       uint32_t n, uint32_t first_bit, uint32_t bits, uint32_t radix_bits,
                       const cl::Buffer& histogram, const cl::Buffer& block_sums,
                       const cl::Buffer& total_buffer, uint32_t total_index);

}  // namespace pathkd::detail

#include "device_sort.hpp"

#include <utility>

#include "scene_impl.hpp"  // block_count, chunk_size

namespace pathkd::detail {

SortKernels::SortKernels(const cl::Program& scan, const cl::Program& sort)
    : histogram(sort, "radix_histogram"),
      scatter(sort, "radix_scatter"),
      block_sums(scan, "block_sums"),
      scan_block_sums(scan, "scan_block_sums"),
      block_scan(scan, "block_scan") {}

void exclusive_scan(cl::CommandQueue& queue, SortKernels& k, const cl::Buffer& in,
                    const cl::Buffer& out, uint32_t n, const cl::Buffer& block_sums,
                    const cl::Buffer& total_buffer, uint32_t total_index) {
  const uint32_t blocks = block_count(n), chunk = chunk_size(n, blocks);
  set_args(k.block_sums, in, n, chunk, blocks, block_sums);
  enqueue(queue, k.block_sums, blocks, 1);
  set_args(k.scan_block_sums, block_sums, blocks, total_buffer, total_index);
  enqueue(queue, k.scan_block_sums, 1, 1);
  set_args(k.block_scan, in, out, n, chunk, blocks, block_sums);
  enqueue(queue, k.block_scan, blocks, 1);
}

cl::Buffer* radix_sort(cl::CommandQueue& queue, SortKernels& k, cl::Buffer* in, cl::Buffer* out,
                       uint32_t n, uint32_t first_bit, uint32_t bits, uint32_t radix_bits,
                       const cl::Buffer& histogram, const cl::Buffer& block_sums,
                       const cl::Buffer& total_buffer, uint32_t total_index) {
  const uint32_t blocks = block_count(n), chunk = chunk_size(n, blocks);
  const uint32_t digits = (1u << radix_bits) * blocks;
  for (uint32_t shift = first_bit; shift < first_bit + bits; shift += radix_bits) {
    set_args(k.histogram, *in, n, chunk, shift, blocks, histogram);
    enqueue(queue, k.histogram, blocks, 1);
    exclusive_scan(queue, k, histogram, histogram, digits, block_sums, total_buffer, total_index);
    set_args(k.scatter, *in, *out, n, chunk, shift, blocks, histogram);
    enqueue(queue, k.scatter, blocks, 1);
    std::swap(in, out);
  }
  return in;
}

}  // namespace pathkd::detail

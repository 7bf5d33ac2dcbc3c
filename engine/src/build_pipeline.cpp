// The per-frame build, from scratch: world positions, bounds and grid, Morton
// keys, radix sort, leaves and split nodes with parent links (path
// compression), leaf references. The host only sizes buffers and enqueues
// kernels; it reads back two small headers (leaf count, reference count) to
// size the frame's buffers exactly.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "scene_impl.hpp"

namespace pathkd {

using detail::enqueue;
using detail::set_args;

namespace {

uint32_t ceil_log2(uint32_t n) {
  uint32_t bits = 0;
  while (bits < 32 && (uint64_t(1) << bits) < n) ++bits;
  return bits;
}

}  // namespace

void Scene::Impl::exclusive_scan(const cl::Buffer& in, const cl::Buffer& out, uint32_t n,
                                 const cl::Buffer& total_buffer, uint32_t total_index) {
  const uint32_t blocks = block_count(n), chunk = chunk_size(n, blocks);
  set_args(k.block_sums, in, n, chunk, blocks, block_sums);
  enqueue(queue, k.block_sums, blocks, 1);
  set_args(k.scan_block_sums, block_sums, blocks, total_buffer, total_index);
  enqueue(queue, k.scan_block_sums, 1, 1);
  set_args(k.block_scan, in, out, n, chunk, blocks, block_sums);
  enqueue(queue, k.block_scan, blocks, 1);
}

std::shared_ptr<const Frame> Scene::Impl::build() {
  const auto start = std::chrono::steady_clock::now();
  auto frame = std::make_unique<Frame::Impl>();
  frame->engine = &engine;
  frame->mesh_count = mesh_count;
  frame->mesh_tri_first = mesh_tri_first_buffer;
  TreeStats& stats = frame->stats;
  stats.triangles = tri_count;
  const uint32_t n = tri_count;
  uint64_t frame_bytes = 0;
  // PATHKD_PROFILE=1: finish the queue after each stage and print its time.
  static const bool profile = [] {
    const char* e = std::getenv("PATHKD_PROFILE");
    return e && *e == '1';
  }();
  auto stage_start = start;
  auto stage = [&](const char* name) {
    if (!profile) return;
    queue.finish();
    auto now = std::chrono::steady_clock::now();
    std::fprintf(stderr, "pathkd: %-12s %8.3f ms\n", name,
                 std::chrono::duration<double, std::milli>(now - stage_start).count());
    stage_start = now;
  };
  auto frame_buffer = [&](size_t bytes) { return buffer(bytes, &frame_bytes); };

  try {
    frame->grid_buffer = frame_buffer(sizeof(detail::DeviceGrid));
    if (n == 0) {
      // An empty scene is valid: every ray misses. Buffers exist so that
      // tracing needs no special case on the host.
      frame->nodes = frame_buffer(4);
      frame->leaf_first = frame_buffer(8);
      frame->leaf_lo = frame->leaf_hi = frame_buffer(12);
      frame->refs = frame->oversized = frame->sorted_tris = frame->sorted_ids = frame_buffer(4);
      stats.build_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      return std::shared_ptr<const Frame>(new Frame(std::move(frame)));
    }
    const uint32_t id_bits = std::max(1u, ceil_log2(n));
    const uint32_t code_budget = std::min(config.max_code_bits, 64u - id_bits);
    const uint32_t blocks = block_count(n), chunk = chunk_size(n, blocks);

    // 1. World positions and bounds.
    if (transforms_dirty) {
      queue.enqueueWriteBuffer(transform_buffer, CL_FALSE, 0, transforms.size() * 4,
                               transforms.data());
      transforms_dirty = false;
    }
    set_args(k.transform_vertices, local_pos, world_pos, transform_buffer, mesh_vertex_first_buffer,
             mesh_count, vertex_count);
    enqueue(queue, k.transform_vertices, vertex_count);
    set_args(k.triangle_bounds_partial, world_pos, tri_vertices, n, chunk, partials);
    enqueue(queue, k.triangle_bounds_partial, blocks, 1);

    stage("bounds");
    // 2. Grid and Morton keys.
    set_args(k.grid_setup, partials, blocks, code_budget, id_bits, frame->grid_buffer);
    enqueue(queue, k.grid_setup, 1, 1);
    set_args(k.morton_tables, frame->grid_buffer, deposit, extract);
    enqueue(queue, k.morton_tables, 3 * 8 * 256);
    set_args(k.morton_keys, world_pos, tri_vertices, n, frame->grid_buffer, deposit, keys_a);
    enqueue(queue, k.morton_keys, n);

    stage("morton");
    // 3. Radix sort of the code bits only.
    const uint32_t radix = 1u << config.radix_bits;
    cl::Buffer* in = &keys_a;
    cl::Buffer* out = &keys_b;
    for (uint32_t shift = id_bits; shift < id_bits + code_budget; shift += config.radix_bits) {
      set_args(k.radix_histogram, *in, n, chunk, shift, blocks, histogram);
      enqueue(queue, k.radix_histogram, blocks, 1);
      exclusive_scan(histogram, histogram, radix * blocks, header, detail::kHeaderWords - 1);
      set_args(k.radix_scatter, *in, *out, n, chunk, shift, blocks, histogram);
      enqueue(queue, k.radix_scatter, blocks, 1);
      std::swap(in, out);
    }
    cl::Buffer& sorted = *in;
    cl::Buffer& codes = *out;  // free now: holds the distinct codes

    stage("sort");
    // 4. Leaves (distinct codes) and the Morton-ordered triangles.
    const uint32_t zero = 0;
    queue.enqueueFillBuffer(header, zero, 0, detail::kHeaderWords * 4);
    set_args(k.unique_count, sorted, n, chunk, blocks, id_bits, block_sums);
    enqueue(queue, k.unique_count, blocks, 1);
    set_args(k.scan_block_sums, block_sums, blocks, header, uint32_t(detail::kHeaderLeaves));
    enqueue(queue, k.scan_block_sums, 1, 1);
    cl::Buffer& trunk_start = tri_leaves;  // free until the reference count
    set_args(k.unique_compact, sorted, n, chunk, blocks, id_bits, block_sums, codes, trunk_start);
    enqueue(queue, k.unique_compact, blocks, 1);
    frame->sorted_tris = frame_buffer(size_t(n) * 36);
    frame->sorted_ids = frame_buffer(size_t(n) * 4);
    set_args(k.gather_triangles, sorted, n, id_bits, world_pos, tri_vertices, frame->sorted_tris,
             frame->sorted_ids);
    enqueue(queue, k.gather_triangles, n);
    if (keep_keys) {
      frame->sorted_keys = frame_buffer(size_t(n) * 8);
      queue.enqueueCopyBuffer(sorted, frame->sorted_keys, 0, 0, size_t(n) * 8);
    }
    uint32_t head[detail::kHeaderWords];
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    const uint32_t leaves = head[detail::kHeaderLeaves];

    stage("unique");
    // 5. Split nodes and parent links, every node at once, then compact
    // leaf numbers. Node slots start as all-ones: slots left out of the
    // tree (inside collapsed subtrees) keep the pattern.
    frame->nodes = frame_buffer(size_t(leaves - 1) * sizeof(detail::DeviceNode));
    const uint32_t all_ones = 0xFFFFFFFFu;
    if (leaves > 1)
      queue.enqueueFillBuffer(frame->nodes, all_ones, 0,
                              size_t(leaves - 1) * sizeof(detail::DeviceNode));
    cl::Buffer& ranges = sorted;  // the sorted keys are dead after the gather
    set_args(k.node_ranges, codes, header, frame->grid_buffer, extract, frame->nodes, ranges);
    enqueue(queue, k.node_ranges, leaves);
    cl::Buffer& leaf_ids = leaf_count;  // free until the reference count
    queue.enqueueFillBuffer(leaf_ids, zero, 0, size_t(leaves) * 4);
    set_args(k.link_nodes, codes, ranges, trunk_start, n, config.max_leaf_size, frame->grid_buffer,
             frame->nodes, leaf_ids, header);
    enqueue(queue, k.link_nodes, leaves);
    exclusive_scan(leaf_ids, leaf_ids, leaves, header, detail::kHeaderLeafCount);
    set_args(k.relabel_leaves, frame->nodes, leaf_ids, header);
    enqueue(queue, k.relabel_leaves, leaves);
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    const uint32_t leaf_total = head[detail::kHeaderLeafCount];
    stage("links");

    // 6. References: count, scan, write; and each leaf's content box.
    frame->leaf_lo = frame_buffer(size_t(leaf_total) * 12);
    frame->leaf_hi = frame_buffer(size_t(leaf_total) * 12);
    queue.enqueueFillBuffer(frame->leaf_lo, all_ones, 0, size_t(leaf_total) * 12);
    queue.enqueueFillBuffer(frame->leaf_hi, zero, 0, size_t(leaf_total) * 12);
    queue.enqueueFillBuffer(leaf_count, zero, 0, size_t(leaf_total) * 4);
    cl::Buffer& inline_leaves = key_storage;  // 4 uints per triangle; keys and codes are dead now
    set_args(k.count_references, frame->sorted_tris, n, frame->nodes, frame->grid_buffer,
             config.max_leaves_per_triangle, leaf_count, tri_leaves, inline_leaves, frame->leaf_lo,
             frame->leaf_hi, header);
    enqueue(queue, k.count_references, n);
    set_args(k.finish_leaf_boxes, frame->leaf_lo, frame->leaf_hi, leaf_total);
    enqueue(queue, k.finish_leaf_boxes, size_t(leaf_total) * 3);
    frame->leaf_first = frame_buffer((size_t(leaf_total) + 1) * 4);
    exclusive_scan(leaf_count, frame->leaf_first, leaf_total, frame->leaf_first, leaf_total);
    uint32_t total_refs = 0;
    queue.enqueueReadBuffer(frame->leaf_first, CL_FALSE, size_t(leaf_total) * 4, 4, &total_refs);
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    const uint32_t oversized = head[detail::kHeaderOversized];
    stage("count refs");
    frame->refs = frame_buffer(size_t(total_refs) * 4);
    frame->oversized = frame_buffer(size_t(oversized) * 4);
    queue.enqueueFillBuffer(cursor, zero, 0, 4);
    set_args(k.write_references, frame->sorted_tris, n, frame->nodes, frame->grid_buffer,
             tri_leaves, inline_leaves, leaf_count, frame->leaf_first, frame->refs,
             frame->oversized, cursor, header);
    enqueue(queue, k.write_references, n);
    queue.enqueueReadBuffer(frame->grid_buffer, CL_TRUE, 0, sizeof(detail::DeviceGrid),
                            &frame->grid);

    stage("write refs");
    frame->root = head[detail::kHeaderRoot];
    stats.nodes = head[detail::kHeaderNodes];
    stats.leaves = head[detail::kHeaderLeafCount];
    frame->node_slots = leaves - 1;
    stats.max_depth = head[detail::kHeaderMaxDepth];
    stats.references = total_refs;
    stats.oversized = oversized;
    for (int a = 0; a < 3; ++a) stats.code_bits[a] = frame->grid.bits[a];
    stats.tree_bytes = uint64_t(leaves - 1) * sizeof(detail::DeviceNode) +
                       (uint64_t(leaf_total) + 1) * 4 + uint64_t(leaf_total) * 24 +
                       uint64_t(total_refs) * 4 + uint64_t(oversized) * 4;
    stats.triangle_bytes = uint64_t(n) * 40;
    stats.peak_build_bytes = persistent_bytes + frame_bytes;
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "building a frame of " + std::to_string(n) + " triangles");
  }
  stats.build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return std::shared_ptr<const Frame>(new Frame(std::move(frame)));
}

}  // namespace pathkd

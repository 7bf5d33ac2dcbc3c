// The per-frame build, from scratch: bounds and grid, Morton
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
      frame->leaf_first = frame->leaf_home = frame_buffer(8);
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
    set_args(k.triangle_bounds_partial, local_pos, tri_vertices, transform_buffer,
             mesh_tri_first_buffer, mesh_count, n, chunk, partials);
    enqueue(queue, k.triangle_bounds_partial, blocks, 1);

    stage("bounds");
    // 2. Grid and Morton keys.
    set_args(k.grid_setup, partials, blocks, code_budget, id_bits, frame->grid_buffer);
    enqueue(queue, k.grid_setup, 1, 1);
    set_args(k.morton_tables, frame->grid_buffer, deposit, extract);
    enqueue(queue, k.morton_tables, 3 * 8 * 256);
    set_args(k.morton_keys, local_pos, tri_vertices, transform_buffer, mesh_tri_first_buffer,
             mesh_count, n, frame->grid_buffer, deposit, keys_a);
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
    set_args(k.gather_triangles, sorted, n, id_bits, local_pos, tri_vertices, transform_buffer,
             mesh_tri_first_buffer, mesh_count, frame->sorted_tris, frame->sorted_ids);
    enqueue(queue, k.gather_triangles, n);
    if (keep_keys) {
      frame->sorted_keys = frame_buffer(size_t(n) * 8);
      queue.enqueueCopyBuffer(sorted, frame->sorted_keys, 0, 0, size_t(n) * 8);
    }
    uint32_t head[detail::kHeaderWords];
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    const uint32_t leaves = head[detail::kHeaderLeaves];

    stage("unique");
    // 5. Split nodes and parent links by path compression, bottom up, then the
    // final tree compacted: nodes and leaves numbered in order by scans.
    cl::Buffer& children = sorted;    // the sorted keys are dead after the gather
    cl::Buffer& bounds = leaf_count;  // free until the reference count
    const uint32_t no_bound = 0xFFFFFFFFu;
    if (leaves > 1) queue.enqueueFillBuffer(bounds, no_bound, 0, size_t(leaves - 1) * 4);
    queue.enqueueFillBuffer(leaf_used, zero, 0, size_t(leaves) * 4);
    set_args(k.link_bottom_up, codes, trunk_start, n, config.max_leaf_size, children, bounds,
             in_tree, leaf_used, header);
    enqueue(queue, k.link_bottom_up, leaves);
    if (leaves > 1) exclusive_scan(in_tree, in_tree, leaves - 1, header, detail::kHeaderNodes);
    exclusive_scan(leaf_used, leaf_used, leaves, header, detail::kHeaderLeafCount);
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    const uint32_t node_total = head[detail::kHeaderNodes];
    const uint32_t leaf_total = head[detail::kHeaderLeafCount];
    frame->nodes = frame_buffer(size_t(node_total) * sizeof(detail::DeviceNode));
    frame->leaf_home = frame_buffer((size_t(leaf_total) + 1) * 4);
    // The scans ran in place: compact_tree reads each flag back as the
    // difference of consecutive ids.
    set_args(k.compact_tree, codes, trunk_start, n, frame->grid_buffer, extract, children, in_tree,
             leaf_used, frame->nodes, frame->leaf_home, bounds, header);
    enqueue(queue, k.compact_tree, leaves);
    set_args(k.compact_root, in_tree, leaf_used, header);
    enqueue(queue, k.compact_root, 1, 1);
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    stage("links");

    // 6. Regions of every node and leaf, top down; each triangle's home leaf.
    const uint32_t region_items = (leaf_total + detail::kRegionBlock - 1) / detail::kRegionBlock;
    cl::Buffer& split_leaf = bounds;   // written by compact_tree, read here
    cl::Buffer& tri_leaf = leaf_used;  // the leaf ids are dead after compact_tree
    cl::Buffer node_region = frame_buffer(size_t(node_total) * 24);
    cl::Buffer node_parent = frame_buffer(size_t(node_total) * 4);
    cl::Buffer leaf_parent = frame_buffer(size_t(leaf_total) * 4);
    set_args(k.tree_regions, frame->nodes, split_leaf, frame->leaf_home, header, node_region,
             node_parent, leaf_parent, tri_leaf);
    enqueue(queue, k.tree_regions, region_items);
    stage("regions");

    // 7. Foreign references: count, scan, write, sort per leaf; the
    // always-tested list by a scan; each leaf's content box.
    cl::Buffer& inline_leaves = key_storage;  // 4 uints per triangle; keys and codes are dead now
    cl::Buffer& tri_foreign = trunk_start;    // dead after compact_tree
    cl::Buffer& oversized_flag = in_tree;     // the node ids are dead after compact_tree
    queue.enqueueFillBuffer(leaf_count, zero, 0, size_t(leaf_total) * 4);
    set_args(k.count_references, frame->sorted_tris, n, frame->nodes, frame->grid_buffer, tri_leaf,
             leaf_parent, node_region, node_parent, config.max_leaves_per_triangle, leaf_count,
             tri_foreign, inline_leaves, oversized_flag, header);
    enqueue(queue, k.count_references, n);
    frame->leaf_first = frame_buffer((size_t(leaf_total) + 1) * 4);
    exclusive_scan(leaf_count, frame->leaf_first, leaf_total, frame->leaf_first, leaf_total);
    exclusive_scan(oversized_flag, oversized_flag, n, header, detail::kHeaderOversized);
    uint32_t foreign_refs = 0;
    queue.enqueueReadBuffer(frame->leaf_first, CL_FALSE, size_t(leaf_total) * 4, 4, &foreign_refs);
    queue.enqueueReadBuffer(header, CL_TRUE, 0, sizeof(head), head);
    const uint32_t oversized = head[detail::kHeaderOversized];
    stage("count refs");
    frame->refs = frame_buffer(size_t(foreign_refs) * 4);
    frame->oversized = frame_buffer(size_t(oversized) * 4);
    set_args(k.write_references, frame->sorted_tris, n, frame->nodes, frame->grid_buffer, tri_leaf,
             leaf_parent, node_region, node_parent, tri_foreign, inline_leaves, leaf_count,
             frame->leaf_first, frame->refs, oversized_flag, frame->oversized, header);
    enqueue(queue, k.write_references, n);
    set_args(k.sort_leaf_references, frame->leaf_first, leaf_total, frame->refs);
    enqueue(queue, k.sort_leaf_references, leaf_total);
    frame->leaf_lo = frame_buffer(size_t(leaf_total) * 12);
    frame->leaf_hi = frame_buffer(size_t(leaf_total) * 12);
    set_args(k.leaf_content_boxes, frame->sorted_tris, frame->grid_buffer, frame->leaf_home,
             frame->leaf_first, frame->refs, frame->nodes, leaf_parent, node_region, leaf_total,
             frame->leaf_lo, frame->leaf_hi);
    enqueue(queue, k.leaf_content_boxes, leaf_total);
    queue.enqueueReadBuffer(header, CL_FALSE, 0, sizeof(head), head);
    queue.enqueueReadBuffer(frame->grid_buffer, CL_TRUE, 0, sizeof(detail::DeviceGrid),
                            &frame->grid);
    const uint64_t total_refs = uint64_t(n) + foreign_refs;  // home references are implicit

    stage("write refs");
    frame->root = head[detail::kHeaderRoot];
    stats.nodes = head[detail::kHeaderNodes];
    stats.leaves = head[detail::kHeaderLeafCount];
    frame->node_slots = node_total;
    stats.max_depth = head[detail::kHeaderMaxDepth];
    stats.references = total_refs;
    stats.oversized = oversized;
    for (int a = 0; a < 3; ++a) stats.code_bits[a] = frame->grid.bits[a];
    // Nodes, the two leaf tables, content boxes, foreign references and the
    // always-tested list.
    stats.tree_bytes = uint64_t(node_total) * sizeof(detail::DeviceNode) +
                       (uint64_t(leaf_total) + 1) * 8 + uint64_t(leaf_total) * 24 +
                       uint64_t(foreign_refs) * 4 + uint64_t(oversized) * 4;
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

// The per-frame build, from scratch, and the stages both structures share:
// bounds and grid, Morton keys, radix sort, runs of equal codes with the
// Morton-ordered triangles, and the binary radix tree by path compression
// (tree.cl), compacted. The kd-tree then places its straddling references
// (build_kd.cpp); the BVH computes boxes and 4-wide nodes, or refits the
// previous frame's (build_bvh.cpp). The host only sizes buffers and enqueues
// kernels; it reads back a few counts (runs, nodes and leaves, references) to
// size the frame's buffers exactly.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "build_run.hpp"
#include "device_sort.hpp"

namespace pathkd {

using detail::enqueue;
using detail::set_args;

namespace {

uint32_t ceil_log2(uint32_t n) {
  uint32_t bits = 0;
  while (bits < 32 && (uint64_t(1) << bits) < n) ++bits;
  return bits;
}

bool profiling() {
  static const bool on = [] {
    const char* e = std::getenv("PATHKD_PROFILE");
    return e && *e == '1';
  }();
  return on;
}

}  // namespace

void Scene::Impl::exclusive_scan(const cl::Buffer& in, const cl::Buffer& out, uint32_t n,
                                 const cl::Buffer& total_buffer, uint32_t total_index) {
  detail::exclusive_scan(queue, k.sort, in, out, n, block_sums, total_buffer, total_index);
}

namespace detail {

BuildRun::BuildRun(Scene::Impl& s) : scene(s), frame(std::make_unique<Frame::Impl>()) {
  start = stage_start = std::chrono::steady_clock::now();
  scene.frame_pool.begin_use();
  frame->engine = &scene.engine;
  frame->mesh_count = scene.mesh_count;
  frame->mesh_tri_first = scene.mesh_tri_first_buffer;
  frame->structure = scene.config.structure;
  frame->rays_per_work_item = scene.config.rays_per_work_item;
  frame->ray_order = scene.config.ray_order;
  frame->stats.structure = scene.config.structure;
  frame->stats.triangles = n = scene.tri_count;
  id_bits = std::max(1u, ceil_log2(n));
  bvh = scene.config.structure == Structure::kBvh;
  code_budget = std::min(scene.config.max_code_bits, 64u - id_bits);
  blocks = block_count(n);
  chunk = chunk_size(n, blocks);
}

void BuildRun::stage(const char* name) {
  if (!profiling()) return;
  scene.queue.finish();
  const auto now = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - stage_start).count();
  std::fprintf(stderr, "pathkd: %-12s %8.3f ms\n", name, ms);
  frame->stage_ms.emplace_back(name, ms);
  stage_start = now;
}

void BuildRun::read_header() {
  scene.queue.enqueueReadBuffer(scene.header, CL_TRUE, 0, sizeof(head), head);
}

void BuildRun::clear_header() {
  const uint32_t zero = 0;
  scene.queue.enqueueFillBuffer(scene.header, zero, 0, kHeaderWords * 4);
}

// 1. Bounds of the triangles and of their box centres (world space: each
// mesh's transform applied on the fly), the grid, and each triangle's key.
void BuildRun::bounds_and_keys() {
  Scene::Impl& s = scene;
  if (s.transforms_dirty) {
    s.queue.enqueueWriteBuffer(s.transform_buffer, CL_FALSE, 0, s.transforms.size() * 4,
                               s.transforms.data());
    s.transforms_dirty = false;
  }
  set_args(s.k.triangle_bounds_partial, s.local_pos, s.tri_vertices, s.transform_buffer,
           s.mesh_tri_first_buffer, s.mesh_count, n, chunk, s.partials, s.keys_a, s.keys_b);
  enqueue(s.queue, s.k.triangle_bounds_partial, blocks, 1);
  stage("bounds");
  set_args(s.k.grid_setup, s.partials, blocks, code_budget, id_bits, frame->grid_buffer);
  enqueue(s.queue, s.k.grid_setup, 1, 1);
  set_args(s.k.morton_tables, frame->grid_buffer, s.deposit, s.extract);
  enqueue(s.queue, s.k.morton_tables, kMortonTables);
  // The centres the bounds pass left in keys_a (x, y) and keys_b (z).
  set_args(s.k.morton_keys, s.keys_b, n, frame->grid_buffer, s.deposit, s.keys_a);
  enqueue(s.queue, s.k.morton_keys, (n + kMortonChunk - 1) / kMortonChunk);
  stage("morton");
}

// 2. LSD radix sort of the code bits (keys start in id order and every pass
// is stable, so equal codes stay in id order). A scene's codes are mostly
// distinct well above their lowest bits, so by default only the top bits are
// sorted, enough for about 2^kSortSlackBits cells per triangle, and each run
// of equal top bits (a few keys) is then ordered by its whole key: the same
// order as sorting every bit, in fewer passes (the dragon: 32 of its 44 bits).
// Only the top digit's pass goes over the whole array; the lower digits are
// sorted bucket by bucket (sort_buckets). A scene with a run too long for
// that (clustered centroids) sorts every bit, from that frame on.
void BuildRun::sort_keys() {
  Scene::Impl& s = scene;
  clear_header();
  const uint32_t radix = s.config.radix_bits;
  const uint32_t top = (id_bits + kSortSlackBits + radix - 1) / radix * radix;
  if (s.sort_all_code_bits || top >= code_budget) {
    sort_all_bits();
  } else {
    // One pass on the top digit over the whole array, then each bucket of
    // equal top digit sorted alone by the lower digits and its runs ordered
    // (sort_buckets), from the scanned histogram the pass leaves.
    const uint32_t first_bit = id_bits + code_budget - top;
    sorted = radix_sort(s.queue, s.k.sort, &s.keys_a, &s.keys_b, n, first_bit + top - radix, radix,
                        radix, s.histogram, s.block_sums, s.header, kHeaderWords - 1);
    codes = sorted == &s.keys_a ? &s.keys_b : &s.keys_a;  // scratch, then the distinct codes
    set_args(s.k.sort_buckets, *sorted, *codes, n, blocks, first_bit, top / radix - 1, s.histogram,
             kMaxSortedRun, leaf_size_of(s.config), s.header);
    enqueue(s.queue, s.k.sort_buckets, size_t(1) << radix, 1);
    sorted_top_bits = true;
  }
  stage("sort");
}

void BuildRun::sort_all_bits() {
  Scene::Impl& s = scene;
  // From the keys as morton_keys wrote them, or as a sort of the top bits left them.
  cl::Buffer* from = sorted ? sorted : &s.keys_a;
  cl::Buffer* to = from == &s.keys_a ? &s.keys_b : &s.keys_a;
  sorted = radix_sort(s.queue, s.k.sort, from, to, n, id_bits, code_budget, s.config.radix_bits,
                      s.histogram, s.block_sums, s.header, kHeaderWords - 1);
  codes = sorted == &s.keys_a ? &s.keys_b : &s.keys_a;  // free now: holds the distinct codes
  sorted_top_bits = false;
  // No run lengths known: mark_long_runs looks at every run.
  const uint32_t one = 1;
  s.queue.enqueueFillBuffer(s.header, one, kHeaderMaybeLongRuns * 4, 4);
}

// 3. Runs (of equal codes for the kd-tree, the paper's trunks; of single
// triangles for the BVH), long runs of equal codes first ordered by sub codes
// on their cell, and the triangles in Morton order, each as 9 floats, with
// their global ids.
void BuildRun::runs_and_triangles() {
  enqueue_runs_and_triangles();
  read_header();
  if (sorted_top_bits && head[kHeaderLongRun] != 0) {
    // A run of equal top bits was too long to order alone: sort every bit of
    // the keys as they are (equal codes are still in id order) and find the
    // runs again. The scene keeps sorting every bit.
    scene.sort_all_code_bits = true;
    clear_header();
    sort_all_bits();
    enqueue_runs_and_triangles();
    read_header();
  }
  runs = head[kHeaderLeaves];
  stage("unique");
}

void BuildRun::enqueue_runs_and_triangles() {
  Scene::Impl& s = scene;
  cl::Buffer& trunk_start = s.tri_leaves;
  // A run of equal codes longer than a leaf ordered by (sub code, id), the
  // others getting sub code 0 (tree.cl). leaf_used, in_tree and block_sums
  // are free until the radix tree (block_sums again after order_long_runs).
  cl::Buffer& subs = s.leaf_used;
  cl::Buffer& long_runs = s.in_tree;
  // Without a run of equal sorted bits longer than a leaf, mark_long_runs
  // writes no sub codes, and the passes after it do not read them; the copy
  // kept for the tests gets the zeros they would be.
  const uint32_t zero = 0;
  if (s.keep_keys) s.queue.enqueueFillBuffer(subs, zero, 0, size_t(n) * 4);
  set_args(s.k.mark_long_runs, *sorted, *codes, n, chunk, blocks, id_bits, leaf_size_of(s.config),
           frame->grid_buffer, s.extract, s.local_pos, s.tri_vertices, s.transform_buffer,
           s.mesh_tri_first_buffer, s.mesh_count, long_runs, s.block_sums, subs, s.header);
  enqueue(s.queue, s.k.mark_long_runs, blocks, 1);
  set_args(s.k.clear_subs, n, chunk, blocks, long_runs, s.block_sums, s.header, subs);
  enqueue(s.queue, s.k.clear_subs, blocks, 1);
  set_args(s.k.order_long_runs, *sorted, *codes, chunk, blocks, id_bits, long_runs, s.block_sums,
           subs);
  enqueue(s.queue, s.k.order_long_runs, blocks, 1);
  if (bvh) {
    // The split bit of every two adjacent triangles (in the BVH's dead codes
    // buffer), then the leaves, found from them, as the runs: the climb
    // starts from the leaves (tree.cl, bvh_leaf_starts). The start flags go
    // to long_runs, dead after order_long_runs.
    cl::Buffer& tri_bits = *codes;
    set_args(s.k.bvh_triangle_splits, *sorted, subs, n, id_bits, tri_bits, s.header);
    enqueue(s.queue, s.k.bvh_triangle_splits, (n + kRunChunk - 1) / kRunChunk);
    set_args(s.k.bvh_leaf_starts, tri_bits, n, chunk, blocks, leaf_size_of(s.config), long_runs,
             s.block_sums);
    enqueue(s.queue, s.k.bvh_leaf_starts, blocks, 1);
    set_args(s.k.sort.scan_block_sums, s.block_sums, blocks, s.header, uint32_t(kHeaderLeaves));
    enqueue(s.queue, s.k.sort.scan_block_sums, 1, 1);
    set_args(s.k.bvh_leaf_compact, tri_bits, long_runs, n, chunk, blocks, s.block_sums, trunk_start,
             s.split_bits);
    enqueue(s.queue, s.k.bvh_leaf_compact, blocks, 1);
  } else {
    set_args(s.k.unique_count, *sorted, subs, n, chunk, blocks, id_bits, s.header, s.block_sums);
    enqueue(s.queue, s.k.unique_count, blocks, 1);
    set_args(s.k.sort.scan_block_sums, s.block_sums, blocks, s.header, uint32_t(kHeaderLeaves));
    enqueue(s.queue, s.k.sort.scan_block_sums, 1, 1);
    set_args(s.k.unique_compact, *sorted, subs, n, chunk, blocks, id_bits, s.header, s.block_sums,
             frame->grid_buffer, s.extract, *codes, trunk_start, s.split_bits);
    enqueue(s.queue, s.k.unique_compact, blocks, 1);
  }
  if (!frame->sorted_tris()) {
    frame->sorted_tris = frame_buffer(size_t(n) * 36);
    frame->sorted_ids = frame_buffer(size_t(n) * 4);
  }
  // Each triangle's rank, then the triangles stored at their ranks (see
  // scatter_triangles). leaf_count is free until the radix tree.
  cl::Buffer& rank = s.leaf_count;
  set_args(s.k.sorted_ranks, *sorted, n, id_bits, frame->sorted_ids, rank);
  enqueue(s.queue, s.k.sorted_ranks, (n + kRunChunk - 1) / kRunChunk);
  set_args(s.k.scatter_triangles, rank, n, s.local_pos, s.tri_vertices, s.transform_buffer,
           s.mesh_tri_first_buffer, s.mesh_count, frame->sorted_tris);
  enqueue(s.queue, s.k.scatter_triangles, (n + kScatterChunk - 1) / kScatterChunk);
  if (s.keep_keys) {
    if (!frame->sorted_keys()) {
      frame->sorted_keys = frame_buffer(size_t(n) * 8);
      frame->sorted_subs = frame_buffer(size_t(n) * 4);
    }
    s.queue.enqueueCopyBuffer(*sorted, frame->sorted_keys, 0, 0, size_t(n) * 8);
    s.queue.enqueueCopyBuffer(subs, frame->sorted_subs, 0, 0, size_t(n) * 4);
  }
}

// 4. Split nodes and parent links by path compression, bottom up, then the
// final tree compacted: nodes and leaves numbered in order by scans.
void BuildRun::radix_tree() {
  Scene::Impl& s = scene;
  const uint32_t zero = 0, no_bound = 0xFFFFFFFFu;
  // The kd-tree's runs merged into its leaves first (the BVH's runs are its
  // leaves already): the climb then starts from the leaves alone.
  cl::Buffer leaf_start, leaf_bits, leaf_plane_keys;
  if (!bvh && runs > 1 && leaf_size_of(s.config) <= kLeafSearch) {
    const uint32_t run_blocks = block_count(runs), run_chunk = chunk_size(runs, run_blocks);
    cl::Buffer& starts = s.in_tree;  // free until link_bottom_up
    set_args(s.k.kd_leaf_starts, s.split_bits, s.tri_leaves, runs, n, run_chunk, run_blocks,
             leaf_size_of(s.config), starts, s.block_sums);
    enqueue(s.queue, s.k.kd_leaf_starts, run_blocks, 1);
    set_args(s.k.sort.scan_block_sums, s.block_sums, run_blocks, s.header, uint32_t(kHeaderLeaves));
    enqueue(s.queue, s.k.sort.scan_block_sums, 1, 1);
    read_header();
    const uint32_t leaves = head[kHeaderLeaves];
    leaf_start = frame_buffer(size_t(leaves) * 4);
    leaf_bits = frame_buffer(leaves);
    leaf_plane_keys = frame_buffer(size_t(leaves) * 8);
    set_args(s.k.kd_leaf_compact, s.split_bits, s.tri_leaves, *codes, starts, runs, run_chunk,
             run_blocks, s.block_sums, leaf_start, leaf_bits, leaf_plane_keys);
    enqueue(s.queue, s.k.kd_leaf_compact, run_blocks, 1);
    runs = leaves;
  }
  cl::Buffer& trunk_start = leaf_start() ? leaf_start : s.tri_leaves;
  cl::Buffer& split_bits = leaf_bits() ? leaf_bits : s.split_bits;
  cl::Buffer& plane_keys = leaf_plane_keys() ? leaf_plane_keys : *codes;
  cl::Buffer& children = *sorted;     // the sorted keys are dead after the gather
  cl::Buffer& bounds = s.leaf_count;  // free until the reference count
  if (runs > 1) s.queue.enqueueFillBuffer(bounds, no_bound, 0, size_t(runs - 1) * 4);
  s.queue.enqueueFillBuffer(s.leaf_used, zero, 0, size_t(runs) * 4);
  set_args(s.k.link_bottom_up, split_bits, trunk_start, n, leaf_size_of(s.config), children, bounds,
           s.in_tree, s.leaf_used, s.header);
  enqueue(s.queue, s.k.link_bottom_up, runs);
  if (runs > 1) s.exclusive_scan(s.in_tree, s.in_tree, runs - 1, s.header, kHeaderNodes);
  s.exclusive_scan(s.leaf_used, s.leaf_used, runs, s.header, kHeaderLeafCount);
  read_header();
  node_total = head[kHeaderNodes];
  leaf_total = head[kHeaderLeafCount];
  frame->nodes = frame_buffer(size_t(node_total) * sizeof(DeviceNode));
  frame->leaf_home = frame_buffer((size_t(leaf_total) + 1) * 4);
  frame->node_slots = node_total;
  // The scans ran in place: compact_tree reads each flag back as the
  // difference of consecutive ids. It also writes each node's split leaf
  // into `bounds`, which the top-down walks read.
  // The kd-tree's planes from its runs' split bits and plane keys; the BVH
  // needs none.
  set_args(s.k.compact_tree, plane_keys, split_bits, uint32_t(bvh ? 0 : 1), trunk_start, n,
           frame->grid_buffer, s.extract, children, s.in_tree, s.leaf_used, frame->nodes,
           frame->leaf_home, bounds, s.header);
  enqueue(s.queue, s.k.compact_tree, (runs + kRunChunk - 1) / kRunChunk);
  set_args(s.k.compact_root, s.in_tree, s.leaf_used, s.header);
  enqueue(s.queue, s.k.compact_root, 1, 1);
  stage("links");
}

void BuildRun::finish_stats() {
  Scene::Impl& s = scene;
  s.queue.enqueueReadBuffer(frame->grid_buffer, CL_FALSE, 0, sizeof(DeviceGrid), &frame->grid);
  read_header();
  TreeStats& stats = frame->stats;
  frame->root = head[kHeaderRoot];
  stats.max_depth = head[kHeaderMaxDepth];
  for (int a = 0; a < 3; ++a) stats.code_bits[a] = frame->grid.bits[a];
  stats.triangle_bytes = uint64_t(n) * 40;
  stats.rebuilt_triangles = n;  // one tree over every triangle, rebuilt or refitted
  stats.peak_build_bytes = s.persistent_bytes + frame_bytes;
  stats.build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace detail

std::shared_ptr<const Frame> Scene::Impl::build() {
  detail::BuildRun run(*this);
  const uint32_t n = tri_count;
  try {
    run.frame->grid_buffer = run.frame_buffer(sizeof(detail::DeviceGrid));
    if (n == 0) {
      // An empty scene is valid: every ray misses. Buffers exist so that
      // tracing needs no special case on the host.
      Frame::Impl& f = *run.frame;
      f.nodes = f.wide_nodes = run.frame_buffer(4);
      f.leaf_first = f.leaf_home = run.frame_buffer(8);
      f.leaf_lo = f.leaf_hi = f.node_lo = f.node_hi = run.frame_buffer(12);
      f.refs = f.node_first = f.node_refs = f.sorted_tris = f.sorted_ids = run.frame_buffer(4);
      f.stats.build_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - run.start)
              .count();
      return std::shared_ptr<const Frame>(new Frame(std::move(run.frame)));
    }
    if (config.structure == Structure::kBvh && bvh.can_refit(config)) {
      run.bvh_refit();
    } else {
      run.bounds_and_keys();
      run.sort_keys();
      run.runs_and_triangles();
      run.radix_tree();
      if (config.structure == Structure::kKd) {
        run.kd_references();
      } else {
        run.bvh_boxes_and_wide_nodes();
      }
    }
    run.finish_stats();
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "building a frame of " + std::to_string(n) + " triangles");
  }
  return std::shared_ptr<const Frame>(new Frame(std::move(run.frame)));
}

}  // namespace pathkd

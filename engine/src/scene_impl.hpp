// Private state of a Scene: its meshes on the device, the scratch buffers the
// build pipeline reuses every frame, and the pipeline's kernels.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "buffer_pool.hpp"
#include "device_sort.hpp"
#include "engine_impl.hpp"

namespace pathkd {

struct Scene::Impl {
  Engine::Impl& engine;
  BuildConfig config;
  cl::CommandQueue queue;  // the engine's one queue (engine_impl.hpp)

  uint32_t mesh_count = 0;
  uint32_t tri_count = 0;
  uint32_t vertex_count = 0;
  std::vector<uint32_t> mesh_vertex_first;  // mesh_count + 1 entries
  std::vector<uint32_t> mesh_tri_first;     // mesh_count + 1 entries
  std::vector<float> transforms;            // 12 per mesh
  bool transforms_dirty = true;

  // Scene data on the device.
  cl::Buffer local_pos, tri_vertices, transform_buffer, mesh_tri_first_buffer;
  // Scratch, reused by every build.
  cl::Buffer partials, key_storage, keys_a, keys_b, histogram, block_sums, deposit, extract, header,
      leaf_count, tri_leaves, in_tree, leaf_used, split_bits;
  size_t key_storage_bytes = 0;   // both key halves
  uint64_t persistent_bytes = 0;  // everything above
  /// The frames' own buffers, recycled from build to build.
  detail::BufferPool frame_pool;

  struct Kernels {
    detail::SortKernels sort;  // the radix sort and the scans
    cl::Kernel triangle_bounds_partial, grid_setup, morton_tables, morton_keys, unique_count,
        unique_compact, link_bottom_up, compact_tree, compact_root, tree_regions, sort_lists,
        sort_node_lists, mark_node_lists, leaf_content_boxes, node_content_boxes, count_references,
        write_references, bvh_boxes, bvh_wide_flags, bvh_wide_nodes, bvh_wide_root,
        bvh_area_partial, sorted_corners, bvh_refit, sorted_ranks, scatter_triangles, sort_buckets,
        mark_long_runs, clear_subs, order_long_runs, bvh_triangle_splits, bvh_leaf_starts,
        bvh_leaf_compact, kd_leaf_starts, kd_leaf_compact;
  } k;

  /// The last full BVH build's topology, which refits keep (build_bvh.cpp).
  struct BvhState {
    bool valid = false;         // a BVH was built
    bool rebuild_next = false;  // the boxes grew too much: the next frame rebuilds
    uint32_t refits_since_rebuild = 0;
    double area_at_rebuild = 0;  // summed surface area of the wide nodes' child boxes
    cl::Buffer nodes, leaf_home, sorted_ids, visits;
    cl::Buffer corners;  // uint[3 * triangles]: vertex ids in the sorted order
    // The rebuild's wide nodes (their children, for refits) and each leaf's and
    // wide node's slot in them (node * 4 + child; none for the root).
    cl::Buffer wide_nodes, leaf_slot, wide_parent_slot;
    uint32_t node_total = 0, leaf_total = 0, wide_total = 0;
    uint32_t head[detail::kHeaderWords] = {};  // header words after the rebuild
    detail::DeviceGrid grid{};
    /// Whether the next build may refit instead of rebuilding.
    bool can_refit(const BuildConfig& config) const;
  } bvh;

  /// Keep the sorted Morton keys in each Frame (engine/inspect, for tests).
  bool keep_keys = false;
  /// A frame's codes had a run of equal top bits too long for sort_buckets: this
  /// scene's builds sort every code bit (BuildRun::sort_keys).
  bool sort_all_code_bits = false;

  Impl(Engine::Impl& engine, std::span<const MeshView> meshes, const BuildConfig& config);
  /// The build pipeline (build_pipeline.cpp).
  std::shared_ptr<const Frame> build();

  /// Exclusive scan of n uints from `in` to `out` (may alias); the total goes
  /// to total_buffer[total_index].
  void exclusive_scan(const cl::Buffer& in, const cl::Buffer& out, uint32_t n,
                      const cl::Buffer& total_buffer, uint32_t total_index);
  cl::Buffer buffer(size_t bytes, uint64_t* counter);
};

/// Blocks for the serial-per-block kernels: enough for both cores (or a GPU's
/// many) and chunks long enough to stream.
inline uint32_t block_count(uint32_t n) {
  uint32_t blocks = (n + 8191) / 8192;
  return blocks < 1 ? 1 : (blocks > 256 ? 256 : blocks);
}
inline uint32_t chunk_size(uint32_t n, uint32_t blocks) { return (n + blocks - 1) / blocks; }

}  // namespace pathkd

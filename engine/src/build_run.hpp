// One build of a scene's frame: the state its stages hand each other. The
// stages are in build_pipeline.cpp (bounds, keys, sort, runs, the radix tree
// by path compression), build_kd.cpp (regions, references) and build_bvh.cpp
// (boxes, 4-wide nodes, refit).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>

#include "scene_impl.hpp"

namespace pathkd::detail {

/// Code bits a sort of the top bits takes beyond the id's: about 2^12 cells of
/// the grid per triangle, so runs of equal top bits hold a few triangles.
inline constexpr uint32_t kSortSlackBits = 12;
/// The longest run of equal top bits sort_buckets orders alone (by insertion).
inline constexpr uint32_t kMaxSortedRun = 64;

struct BuildRun {
  Scene::Impl& scene;
  std::unique_ptr<Frame::Impl> frame;
  uint64_t frame_bytes = 0;  // device memory allocated for this build
  std::chrono::steady_clock::time_point start, stage_start;

  uint32_t n = 0;            // triangles
  uint32_t id_bits = 0;      // low key bits holding the triangle id
  uint32_t code_budget = 0;  // Morton code bits at most
  // The radix tree's leaves before collapsing (runs) are runs of equal
  // (code, sub code) for the kd-tree, single triangles for the BVH; both
  // first order a run of equal codes longer than a leaf by sub codes on its
  // cell (tree.cl).
  bool bvh = false;
  uint32_t blocks = 0, chunk = 0;
  uint32_t runs = 0;             // runs: distinct (code, sub code) (kd-tree), triangles (BVH)
  uint32_t node_total = 0;       // binary nodes in the tree
  uint32_t leaf_total = 0;       // leaves
  cl::Buffer* sorted = nullptr;  // sorted keys (then the binary tree's child words)
  cl::Buffer* codes = nullptr;   // the kd-tree's plane keys per run (scratch for the BVH)
  bool sorted_top_bits = false;  // the sort took the top code bits, then sort_buckets
  uint32_t head[kHeaderWords] = {};

  explicit BuildRun(Scene::Impl& s);

  /// A buffer of the frame (from the scene's pool), counted in this build's memory.
  cl::Buffer frame_buffer(size_t bytes) { return scene.frame_pool.acquire(bytes, &frame_bytes); }
  /// With PATHKD_PROFILE=1: waits for the queue and prints the stage's time.
  void stage(const char* name);
  /// Reads the build's header words back (blocking).
  void read_header();
  /// Zeroes the build's header words on the device (queued).
  void clear_header();

  // Shared stages (build_pipeline.cpp).
  void bounds_and_keys();
  void sort_keys();
  void sort_all_bits();
  void runs_and_triangles();
  void enqueue_runs_and_triangles();
  void radix_tree();
  void finish_stats();

  // kd-tree (build_kd.cpp): regions, foreign references, leaf content boxes.
  void kd_references();

  // BVH (build_bvh.cpp): boxes bottom up and 4-wide nodes; a refit of the
  // previous frame's topology.
  void bvh_boxes_and_wide_nodes();
  void bvh_refit();
};

}  // namespace pathkd::detail

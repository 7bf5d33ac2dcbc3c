// Reading a built frame back to the host: the tree as plain arrays, for the
// tests' structural checks. Not part of the engine's API (pathkd_engine_inspect).
#pragma once

#include <cstdint>
#include <vector>

#include "pathkd/engine.hpp"

namespace pathkd {

/// A child reference: (index << 1) | is_leaf.
inline bool child_is_leaf(uint32_t ref) { return ref & 1u; }
inline uint32_t child_index(uint32_t ref) { return ref >> 1; }

/// The Morton grid a frame was built on. A triangle's quantized position on
/// axis a is q_a = clamp(floor((c_a - origin[a]) / cell[a]), 0, 2^bits[a] - 1),
/// where c is the centre of the triangle's bounding box,
/// and bit b of its code holds bit level_of_bit[b] of q_{axis_of_bit[b]}.
struct GridView {
  float origin[3] = {0, 0, 0};
  float cell[3] = {0, 0, 0};
  uint32_t bits[3] = {0, 0, 0};
  uint32_t code_bits = 0;  ///< bits[0] + bits[1] + bits[2]
  uint32_t id_bits = 0;    ///< low key bits holding the triangle id
  uint8_t axis_of_bit[64] = {};
  uint8_t level_of_bit[64] = {};
};

/// A built tree as plain arrays. Triangle ids are global: mesh offsets added.
struct HostTree {
  struct Node {
    uint32_t axis;       ///< 0, 1, 2 for x, y, z
    float plane;         ///< split position; left child holds coordinates <= plane
    uint32_t left;       ///< child reference
    uint32_t right;      ///< child reference
    uint32_t clips = 0;  ///< 1: traversal clips a ray to the node's content box here
  };
  /// Split node slots, one per adjacent pair of runs (of distinct code and sub code). Slots inside
  /// a collapsed subtree are unused: walk from `root` to see the tree.
  std::vector<Node> nodes;
  /// Leaf k's references are refs[leaf_first[k] .. leaf_first[k+1]).
  std::vector<uint32_t> leaf_first;
  std::vector<uint32_t> refs;  ///< global triangle ids
  /// Leaf k's own triangles (its runs) are the sorted triangles leaf_home[k] .. leaf_home[k+1],
  /// the first of its references.
  std::vector<uint32_t> leaf_home;
  /// Node k's list (triangles too big for the leaves, tested by a ray entering the node):
  /// node_lists[node_list_first[k] .. node_list_first[k + 1]), global ids.
  std::vector<uint32_t> node_list_first;
  std::vector<uint32_t> node_lists;
  uint32_t root = 0;               ///< child reference of the root
  float bounds_lo[3] = {0, 0, 0};  ///< root region (triangle bounds)
  float bounds_hi[3] = {0, 0, 0};
  GridView grid;
  /// Sorted 64-bit keys (code << id_bits | global id); empty unless
  /// keep_sorted_keys was set on the scene before the build.
  std::vector<uint64_t> sorted_keys;
  /// The sub code of each sorted key (kernels/tree.cl): 0 except in runs of equal codes longer
  /// than max_leaf_size, which are ordered by (sub code, id); kept with sorted_keys.
  std::vector<uint32_t> sorted_subs;
  /// World-space positions of every triangle, by global id (9 floats each).
  std::vector<float> triangles;
  /// Box of each leaf's contents (6 floats: lo xyz, hi xyz), which traversal tests before the
  /// leaf's triangles.
  std::vector<float> leaf_boxes;
  /// Box of each node slot's contents (6 floats: lo xyz, hi xyz): its children's content boxes
  /// and its list's triangles clipped to its region; tested where the node clips.
  std::vector<float> node_boxes;
};

/// A built 4-wide BVH as plain arrays.
struct HostBvh {
  struct Node {
    float lo[3][4];  ///< child boxes: lo[axis][child]
    float hi[3][4];
    uint32_t child[4];  ///< leaf << 1 | 1, node << 1, or 0xFFFFFFFF (empty slot)
  };
  std::vector<Node> nodes;
  uint32_t root = 0;  ///< child reference of the root
  /// Leaf k holds the sorted triangles leaf_first[k] .. leaf_first[k + 1].
  std::vector<uint32_t> leaf_first;
  std::vector<uint32_t> sorted_ids;  ///< global id of each sorted triangle
  /// World-space positions of every triangle, by global id (9 floats each).
  std::vector<float> triangles;
  uint32_t id_bits = 0;  ///< low key bits holding the triangle id
  /// Sorted keys and sub codes as in HostTree; empty unless keep_sorted_keys was set on the
  /// scene before the build (a refitted frame has none).
  std::vector<uint64_t> sorted_keys;
  std::vector<uint32_t> sorted_subs;
};

/// Copies frame's tree, grid and triangles back to the host (kd-tree frames).
HostTree download_tree(const Frame& frame);

/// Copies a BVH frame back to the host.
HostBvh download_bvh(const Frame& frame);

/// Makes later builds of `scene` keep their sorted Morton keys, so that
/// download_tree returns them.
void keep_sorted_keys(Scene& scene, bool keep);

/// The device buffers a frame reads (their OpenCL handles), to check which
/// buffers frames share: builds recycle the buffers of released frames.
struct FrameBuffers {
  std::vector<uintptr_t> topology;  // nodes, leaf tables, sorted ids (a BVH refit keeps these)
  std::vector<uintptr_t> contents;  // triangles, boxes, references: written by every build
};
FrameBuffers frame_buffers(const Frame& frame);

/// Bytes of the scene's recycled buffers no frame holds now.
uint64_t pooled_free_bytes(Scene& scene);

}  // namespace pathkd

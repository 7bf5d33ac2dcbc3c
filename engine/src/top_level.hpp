// The top level of a two-level scene: a small binary BVH over the world boxes
// of every instance of every bottom-level structure, built on the host every
// frame (a thousand instances: a fraction of a millisecond), and the instances'
// world-to-object transforms and bottom levels, in the layout trace_instances.cl reads.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "pathkd/types.hpp"

namespace pathkd::detail {

/// An axis-aligned box in float.
struct HostBox {
  std::array<float, 3> lo{INFINITY, INFINITY, INFINITY};
  std::array<float, 3> hi{-INFINITY, -INFINITY, -INFINITY};
  bool empty() const { return lo[0] > hi[0]; }
  void grow(const HostBox& b);
};

/// The box of `count` xyz positions.
HostBox box_of_positions(const float* xyz, size_t count);
/// A box that holds `box` carried by `transform` (its eight corners, rounded outward).
HostBox transformed_box(const HostBox& box, const Transform& transform);
/// What a transform does to a mesh's space, for a mesh traced in its own space.
enum class TransformKind {
  kInvertible,  ///< rays can be carried into the mesh's space
  kCollapsed,   ///< onto a line or a point: every triangle degenerate, nothing is ever hit
  kFlattening,  ///< onto a plane: triangles with area that no ray can be carried to
};
TransformKind classify_transform(const Transform& transform);
/// World-to-object rows of an object-to-world transform, inverted in double; false unless the
/// transform is invertible.
bool invert_transform(const Transform& transform, Transform* inverse);

/// Where a bottom-level BVH lies in the pool of all of a frame's bottom levels
/// (TwoLevelFrame::Pool): the first of its nodes, leaf-table entries and triangles, and the
/// reference of its root.
struct BottomPlace {
  uint32_t node_base = 0, leaf_base = 0, tri_base = 0, root = 0;
};

/// One placed instance as the top level sees it.
struct TopInstance {
  uint32_t mesh;       ///< the scene's index of the instance (what hits name)
  Transform to_world;  ///< object to world
  HostBox world_box;
  BottomPlace bottom;  ///< its geometry's bottom level
};

/// Node of the top level, as trace_instances.cl's TopNode.
struct TopNode {
  float lo[3];
  uint32_t first;  ///< internal: left child (right = first + 1); leaf: first instance
  float hi[3];
  uint32_t count;  ///< instances in a leaf, 0 for an internal node
};
static_assert(sizeof(TopNode) == 32);

/// Words per instance record: world-to-object rows, the mesh index, the bottom level's
/// node, leaf and triangle bases and root, then padding (trace_instances.cl).
inline constexpr uint32_t kInstanceWords = 20;

/// A built top level: nodes (root first) and instance records in leaf order.
struct TopLevel {
  std::vector<TopNode> nodes;
  std::vector<uint32_t> instance_words;  ///< kInstanceWords per instance
  uint32_t depth = 0;                    ///< nodes on the longest root-to-leaf path
  uint32_t instance_count() const { return uint32_t(instance_words.size() / kInstanceWords); }
};

/// Builds the top level over `instances` (collapsed transforms and empty boxes left out):
/// median splits on the longest axis of the centroids' box, leaves of at most 2 instances.
TopLevel build_top_level(std::vector<TopInstance> instances);

}  // namespace pathkd::detail

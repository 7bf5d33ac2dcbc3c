// Host-side checks of a downloaded tree (HostTree) against the build's
// documented invariants and host recomputations: the Morton grid and keys, the
// sort, the tree's shape, its planes, the radix tree over the sorted codes, and
// the leaves' triangle references.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "oracle.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/inspect/tree_view.hpp"

namespace pathkd::test {

/// Knobs of the tree checks.
struct TreeCheckOptions {
  /// Test every (leaf, triangle) pair for exact overlap (small scenes only: leaves * triangles).
  bool exhaustive_refs = true;
  /// Leaf regions shrink by this times (scene diagonal + largest coordinate) before the overlap
  /// test, so that a triangle merely touching a region's boundary is not required there.
  double shrink_rel = 1e-9;
  /// The build's BuildConfig (bounds on code bits and on references per triangle).
  BuildConfig config;
  /// Every triangle on a node list touches more than config.max_leaves_per_triangle leaves
  /// (counted with leaf regions grown by the shrink amount): the rule for storing a triangle at
  /// nodes. Only where no descent can pass the build's node budget (512 nodes), which also sends
  /// a triangle to the nodes; needs exhaustive_refs. Also no reference without a touch: every
  /// triangle of a leaf's references or a node's list touches the leaf's or node's region
  /// (grown by 1e-5 of the scene's size, far more than the build's tolerances).
  bool check_oversized_rule = false;
  /// The scene kept its sorted keys (keep_sorted_keys): check them, and the radix tree.
  bool keys_kept = true;
  /// Errors kept verbatim; the rest are only counted.
  size_t max_reports = 12;
};

/// Findings of the checks.
struct TreeReport {
  std::vector<std::string> errors;  ///< the first errors
  uint64_t error_count = 0;
  uint64_t tolerated_code_mismatches = 0;  ///< codes off by float rounding at a cell boundary
  uint64_t exact_overlap_pairs = 0;        ///< (leaf, triangle) pairs that overlap exactly
  uint64_t leaves_checked = 0;
  uint64_t clipping_nodes = 0;  ///< reachable nodes where traversal clips to the content box
  bool ok() const { return error_count == 0; }
  void error(const std::string& message);
  /// All errors kept, one per line, and the count.
  std::string text() const;
};

/// World-space triangles of the download against the oracle's (transforms applied in double).
void check_triangles(const HostTree& tree, const OracleScene& scene, TreeReport& report);
/// GridView fields, and (with keys_kept) the sorted keys: strictly sorted by (code, sub code,
/// id), ids a permutation, each code equal to the host's quantization of the triangle's
/// centroid, sub codes 0 except in runs of equal codes longer than a leaf, where each is the
/// host's quantization on its cell's sub grid.
void check_grid_and_keys(const HostTree& tree, const TreeStats& stats,
                         const TreeCheckOptions& options, TreeReport& report);
/// Shape (from the root, a proper binary tree reaching no slot twice, with stats.nodes nodes and
/// stats.leaves leaves; unreached leaf slots empty; depth <= 64 and equal to stats.max_depth),
/// planes inside their node's closed region, counts, reference bounds.
void check_structure(const HostTree& tree, const TreeStats& stats, const TreeCheckOptions& options,
                     TreeReport& report);
/// With keys_kept: the tree is the binary radix tree over the runs of distinct sorted (code,
/// sub code) with some subtrees collapsed into leaves: in-order, each leaf covers consecutive
/// runs (several hold at most max_leaf_size triangles) and references all their triangles, and
/// the node between two leaves splits the adjacent runs at their highest differing bit, at that
/// cell boundary (of the code's grid, or of the sub grid in the code's cell). (Only triangles whose
/// surface overlaps the leaf's shrunk region are required: a bounding-box centre need not lie on
/// its triangle.)
void check_radix_tree(const HostTree& tree, const TreeStats& stats, const TreeCheckOptions& options,
                      TreeReport& report);
/// Content boxes: each reachable leaf's holds its triangles' boxes clipped to its region, each
/// node's its children's and its list's clipped boxes, and a node that clips (HostTree::Node::
/// clips) has a box under half its region on some axis; counts those in clipping_nodes.
void check_content_boxes(const HostTree& tree, TreeReport& report);
/// Every triangle not oversized is referenced by a leaf containing its centroid (a point on its
/// surface); cheap, for scenes too big for check_references.
void check_centroid_leaves(const HostTree& tree, TreeReport& report);
/// Nodes and leaves reachable from the root.
void count_reachable(const HostTree& tree, uint32_t* nodes, uint32_t* leaves);
/// Every triangle whose surface overlaps a leaf's (shrunk) region is referenced by that leaf or
/// is on the oversized list; exact triangle-box overlap in double.
void check_references(const HostTree& tree, const TreeCheckOptions& options, TreeReport& report);
/// All of the above (check_references only when options.exhaustive_refs).
TreeReport check_tree(const HostTree& tree, const TreeStats& stats, const OracleScene& scene,
                      const TreeCheckOptions& options);

/// Exact (double) overlap of a triangle and a closed box (Akenine-Moller's separating axes).
bool triangle_box_overlap(const Tri& tri, const Box& box);

/// The (axis, plane) of every internal node, for rays and quads on planes.
std::vector<std::pair<uint32_t, float>> tree_planes(const HostTree& tree);

}  // namespace pathkd::test

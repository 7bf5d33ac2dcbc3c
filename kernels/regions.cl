// Stage 6: each node's and leaf's region, the box cut out of the root by the
// planes on its path, computed top-down once so that the reference pass can
// settle most triangles with one box test instead of a descent from the root.
//
// A region side that no plane bounds is the root's: it is stored as an
// infinity, so that "strictly inside" tests treat the scene bounds as open
// (nothing lies beyond them) and every finite side as a plane that another
// leaf shares.
//
// Node regions are stored; a leaf's is its parent's with one side set to the
// parent's plane (leaf_region_of), which saves 24 bytes a leaf.
//
// One work-item per block of kRegionBlock consecutive leaves walks the tree
// from the root, depth first, entering only the subtrees that hold leaves of
// its block: a node's left subtree holds the leaves numbered below its split
// leaf, the right one the rest. The path down to the block is shared with the
// neighbouring blocks; the nodes below it are the block's own, so the work is
// about one visit per node plus one root path per block.

typedef struct {
  uint ref;
  uint parent;  // node index; for a leaf, node index << 1 | (1 on the right side)
  uint depth;
  Box region;
} RegionEntry;

__kernel void tree_regions(__global const KdNode* nodes, __global const uint* split_leaf,
                           __global const uint* leaf_home, __global uint* header,
                           __global Box* node_region, __global uint* node_parent,
                           __global uint* leaf_parent, __global uint* tri_leaf) {
  uint g = get_global_id(0);
  uint leaf_count = header[kHeaderLeafCount];
  uint b0 = g * kRegionBlock;
  if (b0 >= leaf_count) return;
  uint b1 = min(leaf_count, b0 + kRegionBlock);
  RegionEntry stack[kStackSize + 1];
  uint top = 1;
  stack[0].ref = header[kHeaderRoot];
  stack[0].parent = kNoParent;
  stack[0].depth = 0;
  for (uint a = 0; a < 3; ++a) {
    stack[0].region.lo[a] = -INFINITY;
    stack[0].region.hi[a] = INFINITY;
  }
  uint max_depth = 0;
  while (top > 0) {
    RegionEntry e = stack[--top];
    uint index = ref_index(e.ref);
    if (ref_is_leaf(e.ref)) {
      // Only the block's own leaves are pushed.
      leaf_parent[index] = e.parent;
      max_depth = max(max_depth, e.depth);
      uint end = leaf_home[index + 1];
      for (uint t = leaf_home[index]; t < end; ++t) tri_leaf[t] = index;
      continue;
    }
    KdNode node = nodes[index];
    uint s = split_leaf[index];
    // A node belongs to the block holding its split leaf: written once.
    if (s >= b0 && s < b1) {
      node_region[index] = e.region;
      node_parent[index] = e.parent;
    }
    uint axis = node_axis(node);
    RegionEntry child;
    child.depth = e.depth + 1;
    if (b1 > s) {
      // A leaf's parent word carries the side: leaf regions are derived from
      // their parent's (leaf_region_of), not stored.
      child.parent = ref_is_leaf(node_right(node)) ? ((index << 1) | 1u) : index;
      child.ref = node_right(node);
      child.region = e.region;
      child.region.lo[axis] = node.plane;
      stack[top++] = child;
    }
    if (b0 < s) {
      child.parent = ref_is_leaf(node_left(node)) ? (index << 1) : index;
      child.ref = node_left(node);
      child.region = e.region;
      child.region.hi[axis] = node.plane;
      stack[top++] = child;
    }
  }
  atomic_max(&header[kHeaderMaxDepth], max_depth);
}

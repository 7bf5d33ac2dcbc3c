// The kd-tree's own stages: every node's region (regions.cl), then the
// foreign references of straddling triangles and the always-tested list
// (references.cl), and each leaf's content box.
#include "build_run.hpp"

namespace pathkd::detail {

void BuildRun::kd_references() {
  Scene::Impl& s = scene;
  Frame::Impl& f = *frame;
  const uint32_t zero = 0;
  // Regions of every node and leaf, top down; each triangle's home leaf.
  const uint32_t region_items = (leaf_total + kRegionBlock - 1) / kRegionBlock;
  cl::Buffer& split_leaf = s.leaf_count;  // written by compact_tree, read here
  cl::Buffer& tri_leaf = s.leaf_used;     // the leaf ids are dead after compact_tree
  cl::Buffer node_region = frame_buffer(size_t(node_total) * 24);
  cl::Buffer node_parent = frame_buffer(size_t(node_total) * 4);
  cl::Buffer leaf_parent = frame_buffer(size_t(leaf_total) * 4);
  set_args(s.k.tree_regions, f.nodes, split_leaf, f.leaf_home, s.header, node_region, node_parent,
           leaf_parent, tri_leaf);
  enqueue(s.queue, s.k.tree_regions, region_items);
  stage("regions");

  // Foreign references: count, scan, write, sort per list; node lists for the
  // triangles too big for the leaves; each leaf's content box.
  cl::Buffer& inline_leaves = s.key_storage;  // 4 uints per triangle; keys and codes are dead
  cl::Buffer& tri_foreign = s.tri_leaves;     // the run starts are dead after compact_tree
  cl::Buffer& node_count = s.in_tree;         // the node ids are dead after compact_tree
  s.queue.enqueueFillBuffer(s.leaf_count, zero, 0, size_t(leaf_total) * 4);
  if (node_total > 0) s.queue.enqueueFillBuffer(node_count, zero, 0, size_t(node_total) * 4);
  set_args(s.k.count_references, f.sorted_tris, n, f.nodes, f.grid_buffer, tri_leaf, leaf_parent,
           node_region, node_parent, s.config.max_leaves_per_triangle, s.leaf_count, tri_foreign,
           inline_leaves, node_count, s.header);
  enqueue(s.queue, s.k.count_references, n);
  f.leaf_first = frame_buffer((size_t(leaf_total) + 1) * 4);
  f.node_first = frame_buffer((size_t(node_total) + 1) * 4);
  s.exclusive_scan(s.leaf_count, f.leaf_first, leaf_total, f.leaf_first, leaf_total);
  s.exclusive_scan(node_count, f.node_first, node_total, f.node_first, node_total);
  uint32_t totals[2] = {0, 0};  // foreign leaf references, node-list references
  s.queue.enqueueReadBuffer(f.leaf_first, CL_FALSE, size_t(leaf_total) * 4, 4, &totals[0]);
  s.queue.enqueueReadBuffer(f.node_first, CL_TRUE, size_t(node_total) * 4, 4, &totals[1]);
  const uint32_t foreign_refs = totals[0], node_refs = totals[1];
  stage("count refs");
  f.refs = frame_buffer(size_t(foreign_refs) * 4);
  f.node_refs = frame_buffer(size_t(node_refs) * 4);
  // The frontier's piece count, as count_references used it: leaf pieces plus
  // the home reference stay within max_leaves_per_triangle.
  const uint32_t pieces = s.config.max_leaves_per_triangle - 1;
  set_args(s.k.write_references, f.sorted_tris, n, f.nodes, f.grid_buffer, tri_leaf, leaf_parent,
           node_region, node_parent, tri_foreign, inline_leaves, s.leaf_count, f.leaf_first, f.refs,
           pieces, node_count, f.node_first, f.node_refs, s.header);
  enqueue(s.queue, s.k.write_references, n);
  set_args(s.k.sort_lists, f.leaf_first, leaf_total, f.refs);
  enqueue(s.queue, s.k.sort_lists, leaf_total);
  if (node_refs > 0) {
    cl::Kernel& sort_nodes = s.k.sort_node_lists;  // its own kernel object: other arguments
    set_args(sort_nodes, f.node_first, node_total, f.node_refs);
    enqueue(s.queue, sort_nodes, node_total);
    set_args(s.k.mark_node_lists, f.node_first, node_total, f.nodes);
    enqueue(s.queue, s.k.mark_node_lists, node_total);
  }
  f.leaf_lo = frame_buffer(size_t(leaf_total) * 12);
  f.leaf_hi = frame_buffer(size_t(leaf_total) * 12);
  set_args(s.k.leaf_content_boxes, f.sorted_tris, f.grid_buffer, f.leaf_home, f.leaf_first, f.refs,
           f.nodes, leaf_parent, node_region, leaf_total, f.leaf_lo, f.leaf_hi);
  enqueue(s.queue, s.k.leaf_content_boxes, leaf_total);
  f.node_lo = frame_buffer(std::max<size_t>(node_total, 1) * 12);
  f.node_hi = frame_buffer(std::max<size_t>(node_total, 1) * 12);
  if (node_total > 0) {
    s.queue.enqueueFillBuffer(node_count, zero, 0, size_t(node_total) * 4);  // the visits
    set_args(s.k.node_content_boxes, f.sorted_tris, f.grid_buffer, f.nodes, leaf_parent,
             node_parent, node_region, f.node_first, f.node_refs, f.leaf_lo, f.leaf_hi, leaf_total,
             node_count, f.node_lo, f.node_hi);
    enqueue(s.queue, s.k.node_content_boxes, leaf_total);
  }
  stage("write refs");

  TreeStats& stats = f.stats;
  stats.nodes = node_total;
  stats.leaves = leaf_total;
  stats.references = uint64_t(n) + foreign_refs;  // home references are implicit
  stats.oversized = node_refs;
  // Nodes, the node and leaf tables, leaf and node content boxes, foreign and node-list
  // references.
  stats.tree_bytes = uint64_t(node_total) * sizeof(DeviceNode) + (uint64_t(node_total) + 1) * 4 +
                     (uint64_t(leaf_total) + 1) * 8 + (uint64_t(leaf_total) + node_total) * 24 +
                     uint64_t(foreign_refs) * 4 + uint64_t(node_refs) * 4;
}

}  // namespace pathkd::detail

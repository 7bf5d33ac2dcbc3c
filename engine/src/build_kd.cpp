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

  // Foreign references: count, scan, write, sort per leaf; the always-tested
  // list by a scan; each leaf's content box.
  cl::Buffer& inline_leaves = s.key_storage;  // 4 uints per triangle; keys and codes are dead
  cl::Buffer& tri_foreign = s.tri_leaves;     // the run starts are dead after compact_tree
  cl::Buffer& oversized_flag = s.in_tree;     // the node ids are dead after compact_tree
  s.queue.enqueueFillBuffer(s.leaf_count, zero, 0, size_t(leaf_total) * 4);
  set_args(s.k.count_references, f.sorted_tris, n, f.nodes, f.grid_buffer, tri_leaf, leaf_parent,
           node_region, node_parent, s.config.max_leaves_per_triangle, s.leaf_count, tri_foreign,
           inline_leaves, oversized_flag, s.header);
  enqueue(s.queue, s.k.count_references, n);
  f.leaf_first = frame_buffer((size_t(leaf_total) + 1) * 4);
  s.exclusive_scan(s.leaf_count, f.leaf_first, leaf_total, f.leaf_first, leaf_total);
  s.exclusive_scan(oversized_flag, oversized_flag, n, s.header, kHeaderOversized);
  uint32_t foreign_refs = 0;
  s.queue.enqueueReadBuffer(f.leaf_first, CL_FALSE, size_t(leaf_total) * 4, 4, &foreign_refs);
  read_header();
  const uint32_t oversized = head[kHeaderOversized];
  stage("count refs");
  f.refs = frame_buffer(size_t(foreign_refs) * 4);
  f.oversized = frame_buffer(size_t(oversized) * 4);
  set_args(s.k.write_references, f.sorted_tris, n, f.nodes, f.grid_buffer, tri_leaf, leaf_parent,
           node_region, node_parent, tri_foreign, inline_leaves, s.leaf_count, f.leaf_first, f.refs,
           oversized_flag, f.oversized, s.header);
  enqueue(s.queue, s.k.write_references, n);
  set_args(s.k.sort_leaf_references, f.leaf_first, leaf_total, f.refs);
  enqueue(s.queue, s.k.sort_leaf_references, leaf_total);
  f.leaf_lo = frame_buffer(size_t(leaf_total) * 12);
  f.leaf_hi = frame_buffer(size_t(leaf_total) * 12);
  set_args(s.k.leaf_content_boxes, f.sorted_tris, f.grid_buffer, f.leaf_home, f.leaf_first, f.refs,
           f.nodes, leaf_parent, node_region, leaf_total, f.leaf_lo, f.leaf_hi);
  enqueue(s.queue, s.k.leaf_content_boxes, leaf_total);
  stage("write refs");

  TreeStats& stats = f.stats;
  stats.nodes = node_total;
  stats.leaves = leaf_total;
  stats.references = uint64_t(n) + foreign_refs;  // home references are implicit
  stats.oversized = oversized;
  // Nodes, the two leaf tables, content boxes, foreign references and the
  // always-tested list.
  stats.tree_bytes = uint64_t(node_total) * sizeof(DeviceNode) + (uint64_t(leaf_total) + 1) * 8 +
                     uint64_t(leaf_total) * 24 + uint64_t(foreign_refs) * 4 +
                     uint64_t(oversized) * 4;
}

}  // namespace pathkd::detail

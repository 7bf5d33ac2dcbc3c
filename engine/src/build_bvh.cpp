// The BVH's own stages (bvh.cl): depth parity top down and the 4-wide
// nodes' topology, then their boxes bottom up over the wide tree; and the
// refit, which keeps the last rebuild's topology (the sorted order, the wide
// nodes' children and each one's slot in its parent) and climbs the same way
// from the frame's positions.
#include <cstdio>
#include <vector>

#include "build_run.hpp"

namespace pathkd {

bool Scene::Impl::BvhState::can_refit(const BuildConfig& config) const {
  return config.refit && valid && !rebuild_next && refits_since_rebuild < config.refit_max_frames;
}

namespace detail {

namespace {

/// Summed surface area of the wide nodes' child boxes, from each node's sum
/// (areas, written by the climb): a block kernel's partial sums added on the
/// host in block order (deterministic).
double summed_area(Scene::Impl& s, const cl::Buffer& areas, uint32_t nodes) {
  if (nodes == 0) return 0.0;
  const uint32_t blocks = block_count(nodes), chunk = chunk_size(nodes, blocks);
  set_args(s.k.bvh_area_partial, areas, nodes, chunk, blocks, s.partials);
  enqueue(s.queue, s.k.bvh_area_partial, blocks, 1);
  std::vector<float> partial(blocks);
  s.queue.enqueueReadBuffer(s.partials, CL_TRUE, 0, blocks * 4, partial.data());
  double sum = 0.0;
  for (float p : partial) sum += p;
  return sum;
}

}  // namespace

void BuildRun::bvh_boxes_and_wide_nodes() {
  Scene::Impl& s = scene;
  Frame::Impl& f = *frame;
  cl::Buffer& split_leaf = s.leaf_count;  // written by compact_tree
  Scene::Impl::BvhState& t = s.bvh;
  // The wide tree's topology first: depth parity, wide ids (this build's
  // only), each wide node's children and each child's slot in it.
  cl::Buffer wide_id = frame_buffer(size_t(node_total) * 4);
  const uint32_t depth_items = (leaf_total + kRegionBlock - 1) / kRegionBlock;
  set_args(s.k.bvh_wide_flags, f.nodes, split_leaf, s.header, wide_id);
  enqueue(s.queue, s.k.bvh_wide_flags, depth_items);
  if (node_total > 0) s.exclusive_scan(wide_id, wide_id, node_total, s.header, kHeaderWideNodes);
  read_header();
  const uint32_t wide_total = head[kHeaderWideNodes];
  f.wide_nodes = frame_buffer(std::max<size_t>(wide_total, 1) * sizeof(DeviceBvh4Node));
  f.wide_count = wide_total;
  t.leaf_slot = frame_buffer(size_t(leaf_total) * 4);
  t.wide_parent_slot = frame_buffer(std::max<size_t>(wide_total, 1) * 4);
  set_args(s.k.bvh_wide_nodes, f.nodes, wide_id, f.wide_nodes, s.header, t.leaf_slot,
           t.wide_parent_slot);
  enqueue(s.queue, s.k.bvh_wide_nodes, node_total);
  set_args(s.k.bvh_wide_root, wide_id, s.header, t.leaf_slot, t.wide_parent_slot);
  enqueue(s.queue, s.k.bvh_wide_root, 1, 1);
  stage("wide nodes");
  // Then the boxes, bottom up over the wide tree.
  t.visits = s.in_tree;  // the node ids are dead after compact_tree
  const uint32_t zero = 0;
  if (wide_total > 0) s.queue.enqueueFillBuffer(t.visits, zero, 0, size_t(wide_total) * 4);
  cl::Buffer areas = frame_buffer(std::max<size_t>(wide_total, 1) * 4);
  set_args(s.k.bvh_boxes, f.sorted_tris, f.leaf_home, s.header, t.leaf_slot, t.wide_parent_slot,
           f.wide_nodes, t.visits, f.wide_nodes, areas);
  enqueue(s.queue, s.k.bvh_boxes, (leaf_total + kBoxChunk - 1) / kBoxChunk);
  stage("boxes");

  // The topology for refits.
  read_header();
  t.valid = true;
  t.rebuild_next = false;
  t.refits_since_rebuild = 0;
  t.nodes = f.nodes;
  t.leaf_home = f.leaf_home;
  t.sorted_ids = f.sorted_ids;
  t.node_total = node_total;
  t.leaf_total = leaf_total;
  t.wide_total = wide_total;
  t.wide_nodes = f.wide_nodes;
  std::copy(std::begin(head), std::end(head), std::begin(t.head));
  t.area_at_rebuild = s.config.refit ? summed_area(s, areas, wide_total) : 0.0;
  // Refits read the triangles' vertex ids in this build's order.
  if (s.config.refit) {
    t.corners = frame_buffer(size_t(n) * 12);
    set_args(s.k.sorted_corners, f.sorted_ids, n, s.tri_vertices, t.corners);
    enqueue(s.queue, s.k.sorted_corners, n);
  }
  s.queue.enqueueReadBuffer(f.grid_buffer, CL_TRUE, 0, sizeof(DeviceGrid), &t.grid);

  TreeStats& stats = f.stats;
  stats.nodes = wide_total;
  stats.leaves = leaf_total;
  stats.references = n;  // each triangle in exactly one leaf
  stats.oversized = 0;
  // The 4-wide nodes and the leaf table traversal reads; the binary nodes,
  // the slot map and the sorted vertex ids are kept for refits (counted in
  // the build's peak, not here).
  stats.tree_bytes = uint64_t(wide_total) * sizeof(DeviceBvh4Node) + (uint64_t(leaf_total) + 1) * 4;
}

void BuildRun::bvh_refit() {
  Scene::Impl& s = scene;
  Frame::Impl& f = *frame;
  Scene::Impl::BvhState& t = s.bvh;
  if (s.transforms_dirty) {
    s.queue.enqueueWriteBuffer(s.transform_buffer, CL_FALSE, 0, s.transforms.size() * 4,
                               s.transforms.data());
    s.transforms_dirty = false;
  }
  // The last rebuild's order and tree; new triangle positions and boxes.
  f.nodes = t.nodes;
  f.leaf_home = t.leaf_home;
  f.sorted_ids = t.sorted_ids;
  f.node_slots = t.node_total;
  f.sorted_tris = frame_buffer(size_t(n) * 36);
  s.queue.enqueueWriteBuffer(s.header, CL_FALSE, 0, sizeof(t.head), t.head);
  s.queue.enqueueWriteBuffer(f.grid_buffer, CL_FALSE, 0, sizeof(DeviceGrid), &t.grid);
  // The rebuild's wide nodes give the children; the boxes are climbed anew.
  const uint32_t zero = 0;
  if (t.wide_total > 0) s.queue.enqueueFillBuffer(t.visits, zero, 0, size_t(t.wide_total) * 4);
  f.wide_nodes = frame_buffer(std::max<size_t>(t.wide_total, 1) * sizeof(DeviceBvh4Node));
  f.wide_count = t.wide_total;
  cl::Buffer areas = frame_buffer(std::max<size_t>(t.wide_total, 1) * 4);
  set_args(s.k.bvh_refit, f.sorted_ids, t.corners, s.local_pos, s.transform_buffer,
           s.mesh_tri_first_buffer, s.mesh_count, f.leaf_home, s.header, t.leaf_slot,
           t.wide_parent_slot, t.wide_nodes, t.visits, f.sorted_tris, f.wide_nodes, areas);
  enqueue(s.queue, s.k.bvh_refit, (t.leaf_total + kBoxChunk - 1) / kBoxChunk);
  stage("refit");
  // The policy: rebuild after refit_max_frames refits, or on the frame after
  // the boxes' summed surface area has grown past refit_max_area_growth
  // times the last rebuild's (a rebuilt tree would be tighter).
  t.refits_since_rebuild += 1;
  const double area = summed_area(s, areas, t.wide_total);
  if (area > double(s.config.refit_max_area_growth) * t.area_at_rebuild) t.rebuild_next = true;

  TreeStats& stats = f.stats;
  stats.refitted = true;
  stats.nodes = t.wide_total;
  stats.leaves = t.leaf_total;
  stats.references = n;
  stats.tree_bytes =
      uint64_t(t.wide_total) * sizeof(DeviceBvh4Node) + (uint64_t(t.leaf_total) + 1) * 4;
}

}  // namespace detail
}  // namespace pathkd

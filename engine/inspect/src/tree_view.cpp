// download_tree and keep_sorted_keys: read access to a frame's device buffers.
#include "pathkd/inspect/tree_view.hpp"

#include <cstring>

#include "engine_impl.hpp"
#include "scene_impl.hpp"

namespace pathkd {

namespace detail {

struct Inspect {
  // A two-level scene has no single tree to read: its parts are inspected as scenes of their own.
  static const Frame::Impl& frame(const Frame& f) {
    if (f.impl_->two_level) {
      throw Error(ErrorCode::kInvalidArgument, "inspect: the frame is of a two-level scene");
    }
    return *f.impl_;
  }
  static Scene::Impl& scene(Scene& s) {
    if (!s.impl_) {
      throw Error(ErrorCode::kInvalidArgument, "inspect: the scene is a two-level scene");
    }
    return *s.impl_;
  }
};

}  // namespace detail

void keep_sorted_keys(Scene& scene, bool keep) { detail::Inspect::scene(scene).keep_keys = keep; }

FrameBuffers frame_buffers(const Frame& frame) {
  const Frame::Impl& f = detail::Inspect::frame(frame);
  FrameBuffers b;
  auto add = [](std::vector<uintptr_t>& to, const cl::Buffer& buffer) {
    if (buffer()) to.push_back(reinterpret_cast<uintptr_t>(buffer()));
  };
  for (const cl::Buffer* x : {&f.nodes, &f.leaf_home, &f.leaf_first, &f.node_first, &f.sorted_ids})
    add(b.topology, *x);
  for (const cl::Buffer* x :
       {&f.grid_buffer, &f.leaf_lo, &f.leaf_hi, &f.refs, &f.node_refs, &f.sorted_tris,
        &f.sorted_keys, &f.sorted_subs, &f.wide_nodes, &f.node_lo, &f.node_hi})
    add(b.contents, *x);
  return b;
}

uint64_t pooled_free_bytes(Scene& scene) {
  return detail::Inspect::scene(scene).frame_pool.free_bytes();
}

HostTree download_tree(const Frame& frame) {
  const Frame::Impl& f = detail::Inspect::frame(frame);
  if (f.structure != Structure::kKd) {
    throw Error(ErrorCode::kInvalidArgument, "download_tree: the frame is a BVH");
  }
  cl::CommandQueue& queue = f.engine->queue;
  HostTree tree;
  const uint32_t n = f.stats.triangles;
  try {
    const detail::DeviceGrid& g = f.grid;
    for (int a = 0; a < 3; ++a) {
      tree.bounds_lo[a] = g.bounds_lo[a];
      tree.bounds_hi[a] = g.bounds_hi[a];
      tree.grid.origin[a] = g.origin[a];
      tree.grid.cell[a] = g.cell[a];
      tree.grid.bits[a] = g.bits[a];
    }
    tree.grid.code_bits = g.code_bits;
    tree.grid.id_bits = g.id_bits;
    std::memcpy(tree.grid.axis_of_bit, g.axis_of_bit, 64);
    std::memcpy(tree.grid.level_of_bit, g.level_of_bit, 64);
    tree.root = f.root;
    if (n == 0) return tree;

    std::vector<detail::DeviceNode> nodes(f.node_slots);
    if (!nodes.empty())
      queue.enqueueReadBuffer(f.nodes, CL_TRUE, 0, nodes.size() * sizeof(nodes[0]), nodes.data());
    tree.nodes.reserve(nodes.size());
    for (const auto& d : nodes) {
      tree.nodes.push_back({d.axis_left >> 30, d.plane, d.axis_left & 0x3FFFFFFFu,
                            d.right & 0x3FFFFFFFu, (d.right >> 30) & 1u});
    }
    if (!nodes.empty() && f.node_lo()) {
      std::vector<float> nlo(nodes.size() * 3), nhi(nodes.size() * 3);
      queue.enqueueReadBuffer(f.node_lo, CL_TRUE, 0, nlo.size() * 4, nlo.data());
      queue.enqueueReadBuffer(f.node_hi, CL_TRUE, 0, nhi.size() * 4, nhi.data());
      tree.node_boxes.resize(nodes.size() * 6);
      for (size_t k = 0; k < nodes.size(); ++k) {
        std::memcpy(&tree.node_boxes[6 * k], &nlo[3 * k], 12);
        std::memcpy(&tree.node_boxes[6 * k + 3], &nhi[3 * k], 12);
      }
    }
    // A leaf's references: its home triangles (a range of the sorted ones),
    // then its foreign ones; callers see global ids.
    const size_t leaves = f.stats.leaves;
    std::vector<uint32_t> home(leaves + 1), first(leaves + 1);
    queue.enqueueReadBuffer(f.leaf_home, CL_TRUE, 0, home.size() * 4, home.data());
    queue.enqueueReadBuffer(f.leaf_first, CL_TRUE, 0, first.size() * 4, first.data());
    std::vector<uint32_t> ids(n);
    queue.enqueueReadBuffer(f.sorted_ids, CL_TRUE, 0, size_t(n) * 4, ids.data());
    std::vector<uint32_t> foreign(first.back());
    if (!foreign.empty())
      queue.enqueueReadBuffer(f.refs, CL_TRUE, 0, foreign.size() * 4, foreign.data());
    tree.leaf_first.assign(1, 0);
    tree.refs.reserve(n + foreign.size());
    for (size_t k = 0; k < leaves; ++k) {
      for (uint32_t r = home[k]; r < home[k + 1]; ++r) tree.refs.push_back(ids[r]);
      for (uint32_t i = first[k]; i < first[k + 1]; ++i) tree.refs.push_back(ids[foreign[i]]);
      tree.leaf_first.push_back(uint32_t(tree.refs.size()));
    }
    tree.leaf_home = home;
    std::vector<float> lo(leaves * 3), hi(leaves * 3);
    queue.enqueueReadBuffer(f.leaf_lo, CL_TRUE, 0, lo.size() * 4, lo.data());
    queue.enqueueReadBuffer(f.leaf_hi, CL_TRUE, 0, hi.size() * 4, hi.data());
    tree.leaf_boxes.resize(leaves * 6);
    for (size_t k = 0; k < leaves; ++k) {
      std::memcpy(&tree.leaf_boxes[6 * k], &lo[3 * k], 12);
      std::memcpy(&tree.leaf_boxes[6 * k + 3], &hi[3 * k], 12);
    }
    tree.node_list_first.resize(size_t(f.node_slots) + 1);
    queue.enqueueReadBuffer(f.node_first, CL_TRUE, 0, tree.node_list_first.size() * 4,
                            tree.node_list_first.data());
    tree.node_lists.resize(f.stats.oversized);
    if (!tree.node_lists.empty()) {
      queue.enqueueReadBuffer(f.node_refs, CL_TRUE, 0, tree.node_lists.size() * 4,
                              tree.node_lists.data());
    }
    for (uint32_t& r : tree.node_lists) r = ids[r];
    std::vector<float> sorted(size_t(n) * 9);
    queue.enqueueReadBuffer(f.sorted_tris, CL_TRUE, 0, sorted.size() * 4, sorted.data());
    tree.triangles.resize(sorted.size());
    for (uint32_t r = 0; r < n; ++r) {
      std::memcpy(&tree.triangles[size_t(ids[r]) * 9], &sorted[size_t(r) * 9], 36);
    }
    if (f.sorted_keys()) {
      tree.sorted_keys.resize(n);
      queue.enqueueReadBuffer(f.sorted_keys, CL_TRUE, 0, size_t(n) * 8, tree.sorted_keys.data());
      tree.sorted_subs.resize(n);
      queue.enqueueReadBuffer(f.sorted_subs, CL_TRUE, 0, size_t(n) * 4, tree.sorted_subs.data());
    }
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "downloading a frame");
  }
  return tree;
}

HostBvh download_bvh(const Frame& frame) {
  const Frame::Impl& f = detail::Inspect::frame(frame);
  if (f.structure != Structure::kBvh) {
    throw Error(ErrorCode::kInvalidArgument, "download_bvh: the frame is a kd-tree");
  }
  cl::CommandQueue& queue = f.engine->queue;
  HostBvh bvh;
  bvh.root = f.root;
  const uint32_t n = f.stats.triangles;
  if (n == 0) return bvh;
  try {
    static_assert(sizeof(HostBvh::Node) == sizeof(detail::DeviceBvh4Node));
    bvh.nodes.resize(f.wide_count);
    if (!bvh.nodes.empty()) {
      queue.enqueueReadBuffer(f.wide_nodes, CL_TRUE, 0, bvh.nodes.size() * sizeof(HostBvh::Node),
                              bvh.nodes.data());
    }
    bvh.leaf_first.resize(size_t(f.stats.leaves) + 1);
    queue.enqueueReadBuffer(f.leaf_home, CL_TRUE, 0, bvh.leaf_first.size() * 4,
                            bvh.leaf_first.data());
    bvh.sorted_ids.resize(n);
    queue.enqueueReadBuffer(f.sorted_ids, CL_TRUE, 0, size_t(n) * 4, bvh.sorted_ids.data());
    std::vector<float> sorted(size_t(n) * 9);
    queue.enqueueReadBuffer(f.sorted_tris, CL_TRUE, 0, sorted.size() * 4, sorted.data());
    bvh.triangles.resize(sorted.size());
    for (uint32_t r = 0; r < n; ++r) {
      const uint32_t id = bvh.sorted_ids[r];
      if (id < n) std::memcpy(&bvh.triangles[size_t(id) * 9], &sorted[size_t(r) * 9], 36);
    }
    bvh.id_bits = f.grid.id_bits;
    if (f.sorted_keys() && !f.stats.refitted) {
      bvh.sorted_keys.resize(n);
      queue.enqueueReadBuffer(f.sorted_keys, CL_TRUE, 0, size_t(n) * 8, bvh.sorted_keys.data());
      bvh.sorted_subs.resize(n);
      queue.enqueueReadBuffer(f.sorted_subs, CL_TRUE, 0, size_t(n) * 4, bvh.sorted_subs.data());
    }
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "downloading a BVH frame");
  }
  return bvh;
}

}  // namespace pathkd

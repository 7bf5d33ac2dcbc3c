// Frame: tracing a built tree, and copying it back for tests and tools.
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "engine_impl.hpp"
#include "pathkd/tree_view.hpp"

namespace pathkd {

Frame::Frame(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Frame::~Frame() = default;

const TreeStats& Frame::stats() const { return impl_->stats; }

void Frame::trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) const {
  if (hits.size() != rays.size()) {
    throw Error(ErrorCode::kInvalidArgument, "trace: " + std::to_string(rays.size()) +
                                                 " rays but room for " +
                                                 std::to_string(hits.size()) + " hits");
  }
  if (rays.empty()) return;
  if (rays.size() > 0xFFFFFFFFull / detail::kHitWords) {
    throw Error(ErrorCode::kLimitExceeded, "trace: too many rays in one call");
  }
  const Impl& f = *impl_;
  Engine::Impl& engine = *f.engine;
  try {
    // A kernel object per call: setting arguments is not thread-safe on a
    // shared one, and creating one from a built program is cheap.
    cl::Kernel kernel(engine.trace_program, "trace_rays");
    const uint32_t count = uint32_t(rays.size());
    cl::Buffer ray_buffer(engine.context, CL_MEM_READ_ONLY, rays.size_bytes());
    cl::Buffer hit_buffer(engine.context, CL_MEM_WRITE_ONLY, size_t(count) * detail::kHitWords * 4);
    cl::CommandQueue& queue = engine.trace_queue;
    queue.enqueueWriteBuffer(ray_buffer, CL_FALSE, 0, rays.size_bytes(), rays.data());
    const uint32_t any = mode == TraceMode::kAny ? 1u : 0u;
    detail::set_args(kernel, ray_buffer, count, f.nodes, f.leaf_first, f.leaf_lo, f.leaf_hi, f.refs,
                     f.sorted_tris, f.sorted_ids, f.oversized, f.stats.oversized, f.root,
                     f.grid_buffer, f.mesh_tri_first, f.mesh_count, f.stats.triangles, any,
                     hit_buffer);
    detail::enqueue(queue, kernel, count);
    static_assert(sizeof(Hit) == detail::kHitWords * 4);
    queue.enqueueReadBuffer(hit_buffer, CL_TRUE, 0, size_t(count) * sizeof(Hit), hits.data());
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "tracing " + std::to_string(rays.size()) + " rays");
  }
}

std::vector<Hit> Frame::trace(std::span<const Ray> rays, TraceMode mode) const {
  std::vector<Hit> hits(rays.size());
  trace(rays, mode, hits);
  return hits;
}

HostTree Frame::download() const {
  const Impl& f = *impl_;
  cl::CommandQueue& queue = f.engine->trace_queue;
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
      tree.nodes.push_back({d.axis_left >> 30, d.plane, d.axis_left & 0x3FFFFFFFu, d.right});
    }
    tree.leaf_first.resize(size_t(f.stats.leaves) + 1);
    queue.enqueueReadBuffer(f.leaf_first, CL_TRUE, 0, tree.leaf_first.size() * 4,
                            tree.leaf_first.data());
    std::vector<uint32_t> ids(n);
    queue.enqueueReadBuffer(f.sorted_ids, CL_TRUE, 0, size_t(n) * 4, ids.data());
    // References hold Morton-order positions; callers see global ids.
    tree.refs.resize(f.stats.references);
    if (!tree.refs.empty())
      queue.enqueueReadBuffer(f.refs, CL_TRUE, 0, tree.refs.size() * 4, tree.refs.data());
    for (uint32_t& r : tree.refs) r = ids[r];
    tree.oversized.resize(f.stats.oversized);
    if (!tree.oversized.empty()) {
      queue.enqueueReadBuffer(f.oversized, CL_TRUE, 0, tree.oversized.size() * 4,
                              tree.oversized.data());
    }
    for (uint32_t& r : tree.oversized) r = ids[r];
    std::vector<float> sorted(size_t(n) * 9);
    queue.enqueueReadBuffer(f.sorted_tris, CL_TRUE, 0, sorted.size() * 4, sorted.data());
    tree.triangles.resize(sorted.size());
    for (uint32_t r = 0; r < n; ++r) {
      std::memcpy(&tree.triangles[size_t(ids[r]) * 9], &sorted[size_t(r) * 9], 36);
    }
    if (f.sorted_keys()) {
      tree.sorted_keys.resize(n);
      queue.enqueueReadBuffer(f.sorted_keys, CL_TRUE, 0, size_t(n) * 8, tree.sorted_keys.data());
    }
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "downloading a frame");
  }
  return tree;
}

}  // namespace pathkd

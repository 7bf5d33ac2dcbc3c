// Scene: validation at the edge, then the meshes' topology and positions on
// the device. The build pipeline itself is in build_pipeline.cpp.
#include <algorithm>
#include <string>

#include "pathkd/engine.hpp"
#include "scene_impl.hpp"
#include "two_level_scene.hpp"
#include "validate.hpp"

namespace pathkd {

namespace {

void check_config(const BuildConfig& config) {
  if (config.max_code_bits < 1 || config.max_code_bits > 63) {
    throw Error(ErrorCode::kInvalidArgument,
                "BuildConfig.max_code_bits must be within 1..63, not " +
                    std::to_string(config.max_code_bits));
  }
  if (config.radix_bits < 1 || config.radix_bits > 12) {
    throw Error(ErrorCode::kInvalidArgument, "BuildConfig.radix_bits must be within 1..12, not " +
                                                 std::to_string(config.radix_bits));
  }
  if (config.rays_per_work_item != 1 && config.rays_per_work_item != 8 &&
      config.rays_per_work_item != 16) {
    throw Error(ErrorCode::kInvalidArgument,
                "BuildConfig.rays_per_work_item must be 1, 8 or 16, not " +
                    std::to_string(config.rays_per_work_item));
  }
  if (static_cast<uint32_t>(config.ray_order) > static_cast<uint32_t>(RayOrder::kSorted)) {
    throw Error(ErrorCode::kInvalidArgument,
                "BuildConfig.ray_order must be kAuto, kAsGiven or kSorted, not " +
                    std::to_string(static_cast<uint32_t>(config.ray_order)));
  }
  if (config.structure != Structure::kKd && config.structure != Structure::kBvh) {
    throw Error(ErrorCode::kInvalidArgument,
                "BuildConfig.structure " + std::to_string(int(config.structure)) + " is unknown");
  }
  if (config.refit && config.structure != Structure::kBvh) {
    throw Error(ErrorCode::kInvalidArgument,
                "BuildConfig.refit applies to the BVH only (structure is kd)");
  }
  if (config.refit_max_frames < 1) {
    throw Error(ErrorCode::kInvalidArgument, "BuildConfig.refit_max_frames must be >= 1");
  }
  if (!(config.refit_max_area_growth >= 1.0f)) {
    throw Error(ErrorCode::kInvalidArgument, "BuildConfig.refit_max_area_growth must be >= 1");
  }
  if (config.max_leaves_per_triangle < 1) {
    throw Error(ErrorCode::kInvalidArgument, "BuildConfig.max_leaves_per_triangle must be >= 1");
  }
}

}  // namespace

cl::Buffer Scene::Impl::buffer(size_t bytes, uint64_t* counter) {
  bytes = bytes ? bytes : 4;
  *counter += bytes;
  return cl::Buffer(engine.context, CL_MEM_READ_WRITE, bytes);
}

Scene::Impl::Impl(Engine::Impl& eng, std::span<const MeshView> meshes, const BuildConfig& cfg)
    : engine(eng), config(cfg), frame_pool(eng.context) {
  check_config(config);
  // Validate everything before touching the device.
  if (meshes.size() > 65536) {
    throw Error(ErrorCode::kLimitExceeded,
                "scene: " + std::to_string(meshes.size()) + " meshes exceed the limit of 65536");
  }
  uint64_t tris = 0, verts = 0;
  for (uint32_t m = 0; m < meshes.size(); ++m) {
    validate_mesh(meshes[m], m);
    tris += meshes[m].indices.size() / 3;
    verts += meshes[m].positions.size() / 3;
    if (tris > kMaxTriangles) {
      throw Error(ErrorCode::kLimitExceeded,
                  "scene: " + std::to_string(tris) + " triangles (through mesh " +
                      std::to_string(m) + ") exceed the limit of " + std::to_string(kMaxTriangles),
                  m);
    }
  }
  if (verts > 0xFFFFFFF0ull) {
    throw Error(ErrorCode::kLimitExceeded, "scene: too many vertices in total");
  }
  mesh_count = uint32_t(meshes.size());
  tri_count = uint32_t(tris);
  vertex_count = uint32_t(verts);
  mesh_vertex_first.push_back(0);
  mesh_tri_first.push_back(0);
  for (const MeshView& mesh : meshes) {
    transforms.insert(transforms.end(), mesh.transform.begin(), mesh.transform.end());
    mesh_vertex_first.push_back(mesh_vertex_first.back() + uint32_t(mesh.positions.size() / 3));
    mesh_tri_first.push_back(mesh_tri_first.back() + uint32_t(mesh.indices.size() / 3));
  }

  try {
    queue = engine.queue;
    const uint32_t n = tri_count;
    local_pos = buffer(size_t(vertex_count) * 12, &persistent_bytes);
    tri_vertices = buffer(size_t(tri_count) * 12, &persistent_bytes);
    transform_buffer = buffer(transforms.size() * 4, &persistent_bytes);
    mesh_tri_first_buffer = buffer(mesh_tri_first.size() * 4, &persistent_bytes);
    // One copy from the caller's memory into the device's: each mesh's
    // positions as they are, its indices offset to global vertex ids.
    if (vertex_count > 0) {
      auto* out = static_cast<float*>(queue.enqueueMapBuffer(
          local_pos, CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0, size_t(vertex_count) * 12));
      for (uint32_t m = 0; m < mesh_count; ++m) {
        std::copy(meshes[m].positions.begin(), meshes[m].positions.end(),
                  out + size_t(mesh_vertex_first[m]) * 3);
      }
      queue.enqueueUnmapMemObject(local_pos, out);
    }
    if (tri_count > 0) {
      auto* out = static_cast<uint32_t*>(queue.enqueueMapBuffer(
          tri_vertices, CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0, size_t(tri_count) * 12));
      for (uint32_t m = 0; m < mesh_count; ++m) {
        const uint32_t base = mesh_vertex_first[m];
        uint32_t* dst = out + size_t(mesh_tri_first[m]) * 3;
        for (uint32_t i : meshes[m].indices) *dst++ = base + i;  // global vertex ids
      }
      queue.enqueueUnmapMemObject(tri_vertices, out);
    }
    queue.enqueueWriteBuffer(mesh_tri_first_buffer, CL_TRUE, 0, mesh_tri_first.size() * 4,
                             mesh_tri_first.data());

    const uint32_t blocks = block_count(n);
    const uint32_t radix = 1u << config.radix_bits;
    partials = buffer(size_t(blocks) * 12 * 4, &persistent_bytes);
    // Both key arrays live in one allocation: once the tree is linked the keys
    // are dead and the whole of it holds 4 leaf ids per triangle for the
    // reference passes. The second half starts on an aligned offset, as
    // sub-buffers require.
    const size_t key_bytes = std::max<size_t>(size_t(n) * 8, 4);
    const size_t half = detail::round_up(key_bytes, 4096);
    key_storage_bytes = 2 * half;
    key_storage = buffer(key_storage_bytes, &persistent_bytes);
    cl_buffer_region first{0, key_bytes}, second{half, key_bytes};
    keys_a = key_storage.createSubBuffer(CL_MEM_READ_WRITE, CL_BUFFER_CREATE_TYPE_REGION, &first);
    keys_b = key_storage.createSubBuffer(CL_MEM_READ_WRITE, CL_BUFFER_CREATE_TYPE_REGION, &second);
    histogram = buffer(size_t(radix) * blocks * 4, &persistent_bytes);
    block_sums = buffer(256 * 4, &persistent_bytes);
    deposit = buffer(3 * 3 * 256 * 8, &persistent_bytes);
    extract = buffer(3 * 8 * 256 * 4, &persistent_bytes);
    header = buffer(detail::kHeaderWords * 4, &persistent_bytes);
    leaf_count = buffer(size_t(n) * 4, &persistent_bytes);
    tri_leaves = buffer(size_t(n) * 4, &persistent_bytes);
    in_tree = buffer(size_t(n) * 4, &persistent_bytes);
    leaf_used = buffer(size_t(n) * 4, &persistent_bytes);
    split_bits = buffer(size_t(n), &persistent_bytes);

    detail::ProgramCache& programs = *engine.programs;
    cl::Program bounds = programs.get("bounds.cl"), morton = programs.get("morton.cl"),
                scan = programs.get("scan.cl"), tree = programs.get("tree.cl"),
                refs = programs.get("references.cl"), regions = programs.get("regions.cl"),
                sort = programs.get("radix_sort.cl",
                                    "-DRADIX_BITS=" + std::to_string(config.radix_bits));
    k.triangle_bounds_partial = cl::Kernel(bounds, "triangle_bounds_partial");
    k.grid_setup = cl::Kernel(morton, "grid_setup");
    k.morton_tables = cl::Kernel(morton, "morton_tables");
    k.morton_keys = cl::Kernel(morton, "morton_keys");
    k.sort = detail::SortKernels(scan, sort);
    k.unique_count = cl::Kernel(tree, "unique_count");
    k.unique_compact = cl::Kernel(tree, "unique_compact");
    k.sort_buckets = cl::Kernel(sort, "sort_buckets");
    k.link_bottom_up = cl::Kernel(tree, "link_bottom_up");
    k.compact_tree = cl::Kernel(tree, "compact_tree");
    k.compact_root = cl::Kernel(tree, "compact_root");
    k.tree_regions = cl::Kernel(regions, "tree_regions");
    k.sort_lists = cl::Kernel(refs, "sort_lists");
    k.sort_node_lists = cl::Kernel(refs, "sort_lists");
    k.mark_node_lists = cl::Kernel(refs, "mark_node_lists");
    k.leaf_content_boxes = cl::Kernel(refs, "leaf_content_boxes");
    k.node_content_boxes = cl::Kernel(refs, "node_content_boxes");
    k.count_references = cl::Kernel(refs, "count_references");
    cl::Program bvh_program = programs.get("bvh.cl");
    k.bvh_boxes = cl::Kernel(bvh_program, "bvh_boxes");
    k.bvh_refit = cl::Kernel(bvh_program, "bvh_refit");
    k.bvh_wide_flags = cl::Kernel(bvh_program, "bvh_wide_flags");
    k.bvh_wide_nodes = cl::Kernel(bvh_program, "bvh_wide_nodes");
    k.bvh_wide_root = cl::Kernel(bvh_program, "bvh_wide_root");
    k.bvh_area_partial = cl::Kernel(bvh_program, "bvh_area_partial");
    k.sorted_corners = cl::Kernel(tree, "sorted_corners");
    k.sorted_ranks = cl::Kernel(tree, "sorted_ranks");
    k.mark_long_runs = cl::Kernel(tree, "mark_long_runs");
    k.clear_subs = cl::Kernel(tree, "clear_subs");
    k.order_long_runs = cl::Kernel(tree, "order_long_runs");
    k.bvh_triangle_splits = cl::Kernel(tree, "bvh_triangle_splits");
    k.bvh_leaf_starts = cl::Kernel(tree, "bvh_leaf_starts");
    k.bvh_leaf_compact = cl::Kernel(tree, "bvh_leaf_compact");
    k.kd_leaf_starts = cl::Kernel(tree, "kd_leaf_starts");
    k.kd_leaf_compact = cl::Kernel(tree, "kd_leaf_compact");
    k.scatter_triangles = cl::Kernel(tree, "scatter_triangles");
    k.write_references = cl::Kernel(refs, "write_references");
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "creating a scene of " + std::to_string(tri_count) + " triangles");
  }
}

Scene::Scene(Engine& engine, std::span<const MeshView> meshes, const BuildConfig& config) {
  if (!detail::needs_two_levels(meshes)) {
    impl_ = std::make_unique<Impl>(*engine.impl_, meshes, config);
    return;
  }
  check_config(config);
  if (meshes.size() > 65536) {
    throw Error(ErrorCode::kLimitExceeded,
                "scene: " + std::to_string(meshes.size()) + " meshes exceed the limit of 65536");
  }
  layered_ = std::make_unique<detail::TwoLevelScene>(engine, *engine.impl_, meshes, config);
}

namespace {
std::vector<MeshView> views_of(const std::vector<MeshData>& meshes) {
  return std::vector<MeshView>(meshes.begin(), meshes.end());
}
}  // namespace

Scene::Scene(Engine& engine, const std::vector<MeshData>& meshes, const BuildConfig& config)
    : Scene(engine, views_of(meshes), config) {}
Scene::~Scene() = default;

uint32_t Scene::mesh_count() const { return layered_ ? layered_->mesh_count() : impl_->mesh_count; }
uint32_t Scene::triangle_count() const {
  return layered_ ? layered_->triangle_count() : impl_->tri_count;
}
uint32_t Scene::instance_count() const { return layered_ ? layered_->instance_count() : 0; }

Motion Scene::motion(uint32_t mesh) const {
  if (layered_) return layered_->motion(mesh);
  vertex_count(mesh);  // checks the mesh exists
  return Motion::kDeforming;
}

int32_t Scene::instance_of(uint32_t mesh) const {
  if (layered_) return layered_->instance_of(mesh);
  vertex_count(mesh);  // checks the mesh exists
  return kNotInstance;
}

uint32_t Scene::vertex_count(uint32_t mesh) const {
  if (layered_) return layered_->vertex_count(mesh);
  if (mesh >= impl_->mesh_count) {
    throw Error(ErrorCode::kInvalidArgument,
                "mesh " + std::to_string(mesh) + " does not exist (the scene has " +
                    std::to_string(impl_->mesh_count) + ")",
                mesh);
  }
  return impl_->mesh_vertex_first[mesh + 1] - impl_->mesh_vertex_first[mesh];
}

void Scene::set_positions(uint32_t mesh, std::span<const float> positions) {
  if (layered_) return layered_->set_positions(mesh, positions);
  const uint32_t count = vertex_count(mesh);
  validate_positions(positions, mesh);
  if (positions.size() != size_t(count) * 3) {
    throw Error(ErrorCode::kInvalidArgument,
                "mesh " + std::to_string(mesh) + ": " + std::to_string(positions.size()) +
                    " position floats given, the mesh has " + std::to_string(count) +
                    " vertices (" + std::to_string(size_t(count) * 3) + " floats)");
  }
  if (positions.empty()) return;
  try {
    impl_->queue.enqueueWriteBuffer(impl_->local_pos, CL_TRUE,
                                    size_t(impl_->mesh_vertex_first[mesh]) * 12,
                                    positions.size() * 4, positions.data());
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "uploading positions of mesh " + std::to_string(mesh));
  }
}

void Scene::set_transform(uint32_t mesh, const Transform& transform) {
  if (layered_) return layered_->set_transform(mesh, transform);
  vertex_count(mesh);  // checks the mesh exists
  validate_transform(transform, mesh);
  std::copy(transform.begin(), transform.end(), impl_->transforms.begin() + size_t(mesh) * 12);
  impl_->transforms_dirty = true;
}

std::shared_ptr<const Frame> Scene::build() {
  return layered_ ? layered_->build() : impl_->build();
}

}  // namespace pathkd

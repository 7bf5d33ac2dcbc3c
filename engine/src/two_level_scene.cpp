// Two-level scenes: which part traces each mesh, and a frame that rebuilds only
// the parts that changed (two_level_scene.hpp).
#include "two_level_scene.hpp"

#include <algorithm>
#include <chrono>
#include <string>

#include "validate.hpp"

namespace pathkd::detail {

namespace {

std::string mesh_name(uint32_t mesh) { return "mesh " + std::to_string(mesh); }

// Merges the figures of a part's frame into the scene frame's.
void add_part_stats(const TreeStats& part, TreeStats& total) {
  total.nodes += part.nodes;
  total.leaves += part.leaves;
  total.max_depth = std::max(total.max_depth, part.max_depth);
  total.references += part.references;
  total.oversized += part.oversized;
  total.tree_bytes += part.tree_bytes;
  total.triangle_bytes += part.triangle_bytes;
  total.peak_build_bytes = std::max(total.peak_build_bytes, part.peak_build_bytes);
}

// A mesh traced in its own space needs rays carried there: its transform must be invertible,
// or collapse it to a line or point (it is then never hit, as in a flat scene).
void check_placeable(const Transform& transform, uint32_t mesh) {
  if (transform_flattens(transform)) {
    throw Error(ErrorCode::kInvalidArgument,
                mesh_name(mesh) +
                    ": its transform is singular (it flattens the mesh onto a plane); a rigid "
                    "or instanced mesh is traced in its own space, which needs an invertible "
                    "transform (or one that collapses the mesh to a point or line)",
                mesh);
  }
}

}  // namespace

}  // namespace pathkd::detail

bool pathkd::transform_flattens(const Transform& transform) {
  return detail::classify_transform(transform) == detail::TransformKind::kFlattening;
}

namespace pathkd::detail {

bool needs_two_levels(std::span<const MeshView> meshes) {
  return std::any_of(meshes.begin(), meshes.end(), [](const MeshView& m) {
    return m.motion != Motion::kDeforming || m.instance_of != kNotInstance;
  });
}

TwoLevelScene::TwoLevelScene(Engine& engine, Engine::Impl& impl, std::span<const MeshView> meshes,
                             const BuildConfig& config)
    : engine_(impl), config_(config) {
  // Validation first, naming the scene's mesh indices (the parts would name their own).
  std::vector<int32_t> source(meshes.size(), kNotInstance);  // instances resolved to geometry
  std::vector<bool> instanced(meshes.size(), false);
  uint64_t stored = 0;
  for (uint32_t m = 0; m < meshes.size(); ++m) {
    const MeshView& mesh = meshes[m];
    validate_motion(mesh.motion, m);
    if (mesh.instance_of == kNotInstance) {
      validate_mesh(mesh, m);
      stored += mesh.indices.size() / 3;
      if (stored > kMaxTriangles) {
        throw Error(ErrorCode::kLimitExceeded,
                    "scene: " + std::to_string(stored) + " triangles (through mesh " +
                        std::to_string(m) + ") exceed the limit of " +
                        std::to_string(kMaxTriangles),
                    m);
      }
      continue;
    }
    if (mesh.instance_of < 0 || uint32_t(mesh.instance_of) >= m) {
      throw Error(ErrorCode::kInvalidArgument,
                  mesh_name(m) + ": instance_of " + std::to_string(mesh.instance_of) +
                      " does not name an earlier mesh of the scene",
                  m);
    }
    if (!mesh.positions.empty() || !mesh.indices.empty()) {
      throw Error(ErrorCode::kInvalidArgument,
                  mesh_name(m) + " is an instance of mesh " + std::to_string(mesh.instance_of) +
                      " and must have no positions or indices of its own",
                  m);
    }
    validate_transform(mesh.transform, m);
    // An instance of an instance reuses the same geometry.
    const int32_t geometry =
        source[mesh.instance_of] != kNotInstance ? source[mesh.instance_of] : mesh.instance_of;
    source[m] = geometry;
    instanced[geometry] = true;
    if (++instance_count_ > kMaxInstances) {
      throw Error(ErrorCode::kLimitExceeded,
                  "scene: " + std::to_string(instance_count_) + " instances (through mesh " +
                      std::to_string(m) + ") exceed the limit of " + std::to_string(kMaxInstances),
                  m);
    }
  }
  stored_triangles_ = uint32_t(stored);

  // Which part traces each mesh.
  std::vector<MeshView> deforming_views, static_views;
  meshes_.resize(meshes.size());
  for (uint32_t m = 0; m < meshes.size(); ++m) {
    const MeshView& mesh = meshes[m];
    MeshEntry& e = meshes_[m];
    e.motion = mesh.motion;
    e.instance_of = mesh.instance_of;
    e.transform = mesh.transform;
    e.vertices = uint32_t(mesh.positions.size() / 3);
    e.triangles = uint32_t(mesh.indices.size() / 3);
    if (source[m] != kNotInstance) {
      check_placeable(mesh.transform, m);
      e.part = Part::kPlaced;
      e.index = meshes_[source[m]].index;  // its geometry's bottom level (made below, earlier)
      e.triangles = meshes_[source[m]].triangles;
      continue;
    }
    if (mesh.motion == Motion::kRigid || instanced[m]) {
      check_placeable(mesh.transform, m);
      e.part = Part::kPlaced;
      e.index = uint32_t(bottoms_.size());
      Bottom& b = bottoms_.emplace_back();
      b.source = m;
      b.triangles = e.triangles;
      b.box = box_of_positions(mesh.positions.data(), e.vertices);
      BuildConfig bottom_config = config_;
      // Bottom levels are BVHs: one traversal (trace_instances.cl) serves every instance.
      bottom_config.structure = Structure::kBvh;
      bottom_config.refit = config_.refit && mesh.motion == Motion::kDeforming;
      const MeshView own_space(mesh.positions, mesh.indices);
      b.scene =
          std::make_unique<Scene>(engine, std::span<const MeshView>(&own_space, 1), bottom_config);
      continue;
    }
    Group& g = mesh.motion == Motion::kStatic ? static_ : deforming_;
    e.part = mesh.motion == Motion::kStatic ? Part::kStatic : Part::kDeforming;
    e.index = uint32_t(g.mesh_ids.size());
    g.mesh_ids.push_back(m);
    g.triangles += e.triangles;
    MeshView world(mesh.positions, mesh.indices, mesh.transform);
    (mesh.motion == Motion::kStatic ? static_views : deforming_views).push_back(world);
  }
  BuildConfig flat_config = config_;
  if (!deforming_views.empty()) {
    deforming_.scene = std::make_unique<Scene>(engine, deforming_views, flat_config);
  }
  // Built once: a refit would never happen.
  flat_config.refit = false;
  if (!static_views.empty()) {
    static_.scene = std::make_unique<Scene>(engine, static_views, flat_config);
  }
}

TwoLevelScene::~TwoLevelScene() = default;

const TwoLevelScene::MeshEntry& TwoLevelScene::entry(uint32_t mesh) const {
  if (mesh >= meshes_.size()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        mesh_name(mesh) + " does not exist (the scene has " + std::to_string(meshes_.size()) + ")",
        mesh);
  }
  return meshes_[mesh];
}

uint32_t TwoLevelScene::vertex_count(uint32_t mesh) const {
  const MeshEntry& e = entry(mesh);
  return e.instance_of == kNotInstance ? e.vertices : 0;
}

Motion TwoLevelScene::motion(uint32_t mesh) const { return entry(mesh).motion; }

int32_t TwoLevelScene::instance_of(uint32_t mesh) const { return entry(mesh).instance_of; }

void TwoLevelScene::set_positions(uint32_t mesh, std::span<const float> positions) {
  const MeshEntry& e = entry(mesh);
  if (e.instance_of != kNotInstance) {
    throw Error(ErrorCode::kInvalidArgument,
                mesh_name(mesh) + " is an instance of mesh " + std::to_string(e.instance_of) +
                    ": it has no positions of its own to update",
                mesh);
  }
  if (e.motion != Motion::kDeforming) {
    throw Error(
        ErrorCode::kInvalidArgument,
        mesh_name(mesh) + " is " + motion_name(e.motion) + ": its positions are fixed at creation",
        mesh);
  }
  validate_positions(positions, mesh);
  if (positions.size() != size_t(e.vertices) * 3) {
    throw Error(ErrorCode::kInvalidArgument,
                mesh_name(mesh) + ": " + std::to_string(positions.size()) +
                    " position floats given, the mesh has " + std::to_string(e.vertices) +
                    " vertices (" + std::to_string(size_t(e.vertices) * 3) + " floats)",
                mesh);
  }
  if (e.part == Part::kPlaced) {  // a deforming mesh with instances
    Bottom& b = bottoms_[e.index];
    b.scene->set_positions(0, positions);
    b.box = box_of_positions(positions.data(), e.vertices);
    b.dirty = true;
    return;
  }
  deforming_.scene->set_positions(e.index, positions);
  deforming_.dirty = true;
}

void TwoLevelScene::set_transform(uint32_t mesh, const Transform& transform) {
  const MeshEntry& e = entry(mesh);
  if (e.motion == Motion::kStatic) {
    throw Error(ErrorCode::kInvalidArgument,
                mesh_name(mesh) + " is static: its transform is fixed at creation", mesh);
  }
  validate_transform(transform, mesh);
  if (e.part == Part::kPlaced) check_placeable(transform, mesh);
  if (e.part == Part::kDeforming) {
    deforming_.scene->set_transform(e.index, transform);
    deforming_.dirty = true;
  }
  meshes_[mesh].transform = transform;  // placed meshes: read by the next top level
}

std::shared_ptr<const Frame> TwoLevelScene::build() {
  const auto start = std::chrono::steady_clock::now();
  auto frame = std::make_unique<Frame::Impl>();
  auto parts = std::make_shared<TwoLevelFrame>();
  frame->engine = &engine_;
  frame->mesh_count = mesh_count();
  TreeStats& stats = frame->stats;
  stats.structure = config_.structure;
  stats.triangles = stored_triangles_;
  stats.instances = 0;
  bool code_bits_set = false;
  auto take_code_bits = [&](const TreeStats& s) {
    if (code_bits_set) return;
    std::copy(std::begin(s.code_bits), std::end(s.code_bits), stats.code_bits);
    code_bits_set = true;
  };
  const auto profile_prefix = [&](const char* part, const Frame& f) {
    for (const auto& [stage, ms] : f.stage_ms()) {
      frame->stage_ms.emplace_back(std::string(part) + ":" + stage, ms);
    }
  };

  for (Group* g : {&deforming_, &static_}) {
    if (!g->scene && !g->frame) continue;  // no mesh of this kind
    if (g->scene && (g->dirty || !g->frame)) {
      g->frame = g->scene->build();
      stats.rebuilt_triangles += g->triangles;
      if (g == &deforming_) stats.refitted = g->frame->stats().refitted;
      profile_prefix(g == &deforming_ ? "deforming" : "static", *g->frame);
      g->dirty = false;
      // The static tree is never rebuilt: its build scratch goes back to the device.
      if (g == &static_) g->scene.reset();
    }
    add_part_stats(g->frame->stats(), stats);
    take_code_bits(g->frame->stats());
    parts->flats.push_back({g->frame, g->mesh_ids});
  }

  // Bottom levels that changed, the pool of all of them, then one top level over every
  // instance.
  try {
    bool any_rebuilt = !pool_;
    for (Bottom& bottom : bottoms_) {
      if (bottom.scene && (bottom.dirty || !bottom.built)) {
        bottom.frame = bottom.scene->build();
        bottom.stats = bottom.frame->stats();
        bottom.built = true;
        stats.rebuilt_triangles += bottom.triangles;
        profile_prefix("bottom", *bottom.frame);
        bottom.dirty = false;
        any_rebuilt = true;
        // Only a deforming mesh's bottom level is ever rebuilt: the others free their scratch.
        if (meshes_[bottom.source].motion != Motion::kDeforming) bottom.scene.reset();
      }
      add_part_stats(bottom.stats, stats);
      take_code_bits(bottom.stats);
    }
    if (any_rebuilt && !bottoms_.empty()) pool_bottoms();
    std::vector<TopInstance> placed;
    for (uint32_t m = 0; m < meshes_.size(); ++m) {
      const MeshEntry& e = meshes_[m];
      if (e.part != Part::kPlaced) continue;
      const Bottom& bottom = bottoms_[e.index];
      placed.push_back({m, e.transform, transformed_box(bottom.box, e.transform), bottom.place});
    }
    uint32_t deepest_bottom = 0;
    for (const Bottom& bottom : bottoms_) {
      deepest_bottom = std::max(deepest_bottom, bottom.stats.max_depth);
    }
    const TopLevel top = build_top_level(std::move(placed));
    stats.instances = top.instance_count();
    if (!top.nodes.empty()) {
      stats.max_depth = std::max(stats.max_depth, top.depth + deepest_bottom);
      stats.nodes += uint32_t(top.nodes.size());
      const size_t node_bytes = top.nodes.size() * sizeof(TopNode);
      const size_t instance_bytes = top.instance_words.size() * 4;
      stats.tree_bytes += node_bytes + instance_bytes;
      parts->pool = pool_;
      parts->top_node_count = uint32_t(top.nodes.size());
      parts->top_nodes = cl::Buffer(engine_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                    node_bytes, const_cast<TopNode*>(top.nodes.data()));
      parts->instances =
          cl::Buffer(engine_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, instance_bytes,
                     const_cast<uint32_t*>(top.instance_words.data()));
    }
  } catch (const cl::Error& e) {
    rethrow_cl_error(e, "building the top level of a two-level scene");
  }
  frame->two_level = std::move(parts);
  stats.build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return FrameAccess::make(std::move(frame));
}

void TwoLevelScene::pool_bottoms() {
  // Each bottom level's nodes, leaf table and triangles go one after another. One just
  // rebuilt is copied from its frame; the others from the previous pool.
  std::vector<BottomPlace> before(bottoms_.size());
  size_t nodes = 0, leaves = 0, tris = 0;
  for (size_t i = 0; i < bottoms_.size(); ++i) {
    Bottom& b = bottoms_[i];
    before[i] = b.place;
    b.place = {uint32_t(nodes), uint32_t(leaves), uint32_t(tris), b.place.root};
    if (b.triangles == 0) continue;  // its instances have empty boxes and are left out
    if (b.frame) {
      const Frame::Impl& f = FrameAccess::impl(*b.frame);
      b.place.root = f.root;
      b.node_count = f.wide_count;
    }
    nodes += b.node_count;
    leaves += size_t(b.stats.leaves) + 1;
    tris += b.triangles;
  }
  auto pool = std::make_shared<TwoLevelFrame::Pool>();
  constexpr size_t kNode = sizeof(DeviceBvh4Node);
  const size_t node_bytes = std::max<size_t>(nodes, 1) * kNode;
  pool->nodes = cl::Buffer(engine_.context, CL_MEM_READ_ONLY, node_bytes);
  pool->leaf_home = cl::Buffer(engine_.context, CL_MEM_READ_ONLY, std::max<size_t>(leaves, 1) * 4);
  pool->tris = cl::Buffer(engine_.context, CL_MEM_READ_ONLY, std::max<size_t>(tris, 1) * 36);
  pool->ids = cl::Buffer(engine_.context, CL_MEM_READ_ONLY, std::max<size_t>(tris, 1) * 4);
  pool->bytes = node_bytes + leaves * 4 + tris * 40;
  cl::CommandQueue& queue = engine_.queue;
  for (size_t i = 0; i < bottoms_.size(); ++i) {
    const Bottom& b = bottoms_[i];
    if (b.triangles == 0) continue;
    const BottomPlace& to = b.place;
    BottomPlace from{};
    const cl::Buffer *src_nodes, *src_leaves, *src_tris, *src_ids;
    if (b.frame) {
      const Frame::Impl& f = FrameAccess::impl(*b.frame);
      src_nodes = &f.wide_nodes;
      src_leaves = &f.leaf_home;
      src_tris = &f.sorted_tris;
      src_ids = &f.sorted_ids;
    } else {
      from = before[i];
      src_nodes = &pool_->nodes;
      src_leaves = &pool_->leaf_home;
      src_tris = &pool_->tris;
      src_ids = &pool_->ids;
    }
    // A bottom level of one leaf has no nodes (its root is the leaf): nothing to copy there.
    if (b.node_count > 0) {
      queue.enqueueCopyBuffer(*src_nodes, pool->nodes, size_t(from.node_base) * kNode,
                              size_t(to.node_base) * kNode, size_t(b.node_count) * kNode);
    }
    queue.enqueueCopyBuffer(*src_leaves, pool->leaf_home, size_t(from.leaf_base) * 4,
                            size_t(to.leaf_base) * 4, (size_t(b.stats.leaves) + 1) * 4);
    queue.enqueueCopyBuffer(*src_tris, pool->tris, size_t(from.tri_base) * 36,
                            size_t(to.tri_base) * 36, size_t(b.triangles) * 36);
    queue.enqueueCopyBuffer(*src_ids, pool->ids, size_t(from.tri_base) * 4, size_t(to.tri_base) * 4,
                            size_t(b.triangles) * 4);
  }
  // The copies are queued before any later trace (one in-order queue), and a buffer released
  // while a copy still reads it lives until the copy is done: the bottom levels' own frames
  // and the previous pool (if no frame still holds it) can go.
  for (Bottom& b : bottoms_) b.frame.reset();
  pool_ = std::move(pool);
}

}  // namespace pathkd::detail

// A two-level scene (README, "Two-level scenes"): the meshes a scene declares
// rigid, static or instanced are not rebuilt with the deforming ones every
// frame. Deforming meshes share one tree over all of them (today's pipeline),
// rebuilt only in a frame that changed one; static meshes share one tree built
// once in world space; each mesh that is rigid or instanced has a BVH of its own
// in its own space, built once (or, for a deforming mesh with instances, when
// its positions change), placed in the world by the transforms of its
// instances through a top level rebuilt on the host every frame.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "engine_impl.hpp"
#include "pathkd/engine.hpp"
#include "top_level.hpp"

namespace pathkd::detail {

/// What a two-level frame traces, part by part (Frame::Impl::two_level).
struct TwoLevelFrame {
  /// A tree over several meshes in world space: the deforming group or the static one.
  struct Flat {
    std::shared_ptr<const Frame> frame;
    std::vector<uint32_t> mesh_ids;  ///< the group's mesh index -> the scene's
  };
  /// Every bottom-level BVH, one after another in four buffers (each instance record says
  /// where its own starts), so one top level and one kernel launch serve them all.
  struct Pool {
    cl::Buffer nodes, leaf_home, tris, ids;
    uint64_t bytes = 0;
  };
  std::vector<Flat> flats;
  std::shared_ptr<const Pool> pool;  ///< shared by frames until a bottom level changes
  cl::Buffer top_nodes, instances;
  uint32_t top_node_count = 0;  ///< 0: nothing placed
};

/// Traces a two-level frame: the flat parts, then every bottom level's instances, each part
/// looking only closer than the best hit so far; ties go to the smaller (mesh, prim), as in a
/// flat scene. `hits` holds one Hit per ray.
void trace_two_level(const Frame::Impl& frame, std::span<const Ray> rays, TraceMode mode,
                     Hit* hits);

/// True when a scene of these meshes needs two levels: any mesh not deforming, or an instance.
bool needs_two_levels(std::span<const MeshView> meshes);

class TwoLevelScene {
 public:
  /// Validates every mesh (errors name the scene's mesh indices) and creates the parts.
  TwoLevelScene(Engine& engine, Engine::Impl& impl, std::span<const MeshView> meshes,
                const BuildConfig& config);
  ~TwoLevelScene();

  uint32_t mesh_count() const { return uint32_t(meshes_.size()); }
  uint32_t triangle_count() const { return stored_triangles_; }
  uint32_t instance_count() const { return instance_count_; }
  uint32_t vertex_count(uint32_t mesh) const;
  Motion motion(uint32_t mesh) const;
  int32_t instance_of(uint32_t mesh) const;
  void set_positions(uint32_t mesh, std::span<const float> positions);
  void set_transform(uint32_t mesh, const Transform& transform);
  std::shared_ptr<const Frame> build();

 private:
  enum class Part : uint8_t { kDeforming, kStatic, kPlaced };
  struct MeshEntry {
    Motion motion = Motion::kDeforming;
    int32_t instance_of = kNotInstance;  // as declared
    uint32_t vertices = 0, triangles = 0;
    Part part = Part::kDeforming;
    uint32_t index = 0;  // the mesh's index in its flat group, or its bottom level
    Transform transform = kIdentityTransform;
  };
  struct Group {
    std::unique_ptr<Scene> scene;
    std::vector<uint32_t> mesh_ids;
    uint32_t triangles = 0;
    bool dirty = true;
    std::shared_ptr<const Frame> frame;
  };
  struct Bottom {
    std::unique_ptr<Scene> scene;  // one mesh, in its own space, as a BVH
    uint32_t source = 0;           // the scene's mesh that holds the geometry
    uint32_t triangles = 0;
    HostBox box;  // of its positions, in its own space
    bool dirty = true;
    bool built = false;
    std::shared_ptr<const Frame> frame;  // from its build until copied into the pool
    TreeStats stats;                     // of its latest build
    BottomPlace place;                   // in the pool
    uint32_t node_count = 0;             // its 4-wide nodes
  };
  /// Copies every bottom level into a new pool (after any of them was rebuilt).
  void pool_bottoms();

  const MeshEntry& entry(uint32_t mesh) const;
  Group& group_of(const MeshEntry& e) { return e.part == Part::kStatic ? static_ : deforming_; }

  Engine::Impl& engine_;
  BuildConfig config_;
  std::vector<MeshEntry> meshes_;
  Group deforming_, static_;
  std::vector<Bottom> bottoms_;
  std::shared_ptr<const TwoLevelFrame::Pool> pool_;
  uint32_t stored_triangles_ = 0, instance_count_ = 0;
};

}  // namespace pathkd::detail

// One scene of one connection: the engine Scene (touched by builds only, one
// at a time) and the double buffer of built frames. The current Frame is an
// immutable shared_ptr: a query takes its own reference, so a build that
// publishes the next frame never disturbs queries running on the previous
// one, and a query never sees a half-built tree.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include "memory_budget.hpp"
#include "mesh_rules.hpp"
#include "pathkd/engine.hpp"
#include "worker_pool.hpp"

namespace pathkd::server {

/// A connection's scene: engine Scene, current frame, queries waiting for frames.
class SceneState : public std::enable_shared_from_this<SceneState> {
 public:
  /// Receives the frame a query is to trace, or nullptr when the frame it
  /// asked for will never be built.
  using FrameHandler = std::function<void(std::shared_ptr<const Frame> frame, uint64_t number)>;
  enum class Acquire { kNow, kWaiting, kUnavailable };

  /// The first frame `first_frame` counts as claimed: the creating build makes it.
  /// `triangles`: the triangles the scene stores (instances add none).
  SceneState(uint64_t id, uint64_t first_frame, std::vector<MeshRules> meshes, uint32_t triangles,
             WorkerPool& builds);
  /// A scene of deforming meshes of `vertex_counts`, none an instance.
  SceneState(uint64_t id, uint64_t first_frame, const std::vector<uint32_t>& vertex_counts,
             uint32_t triangles, WorkerPool& builds);

  uint64_t id() const { return id_; }
  uint32_t mesh_count() const { return uint32_t(meshes_.size()); }
  uint32_t vertex_count(uint32_t mesh) const { return meshes_[mesh].vertices; }
  /// What an UpdateFrame may change of each mesh.
  const std::vector<MeshRules>& mesh_rules() const { return meshes_; }
  uint32_t triangle_count() const { return triangles_; }
  /// Meshes that are instances of another.
  uint32_t instance_count() const;
  /// Vertices of all meshes (an instance has none of its own).
  uint64_t vertex_total() const;
  /// The scene's charge on the memory budget: set before the first build, then from
  /// each build's figures (only on the connection's strand before the first build
  /// task is posted, then only inside build tasks).
  MemoryBudget::Lease& footprint() { return footprint_; }

  /// Runs a build task after every build task posted before it.
  void post_build(WorkerPool::Task task);
  /// The engine scene; only inside post_build tasks (null until created or
  /// after a failed creation).
  std::unique_ptr<Scene>& scene() { return scene_; }

  /// Claims frame number `frame` for an update, in request order. False when
  /// it does not exceed every frame claimed before; `last` gets that frame.
  bool claim_frame(uint64_t frame, uint64_t& last);
  /// A build finished: `built` becomes the current frame.
  void publish(uint64_t frame, std::shared_ptr<const Frame> built);
  /// A build failed: queries waiting for frames no pending build can reach
  /// are told so. `creation`: the scene itself could not be made.
  void abandon(uint64_t frame, bool creation);
  /// Whether the creating build failed.
  bool creation_failed() const;

  /// Hands `handler` a frame numbered at least min_frame (and at least the
  /// frame of every earlier query, so a connection's Hits never go back in
  /// time): now if the current frame qualifies, or when a pending build
  /// publishes one. kUnavailable: no built or pending frame can qualify;
  /// handler is not called. `latest` gets the highest built or pending frame.
  Acquire acquire(uint64_t min_frame, FrameHandler handler, uint64_t& latest);

 private:
  struct Waiter {
    uint64_t min_frame;
    FrameHandler handler;
  };

  // Highest frame built or still pending.
  uint64_t reachable_locked() const;

  const uint64_t id_;
  const std::vector<MeshRules> meshes_;
  const uint32_t triangles_;
  SerialQueue build_queue_;
  // Declared before scene_: released after the engine scene (and its memory) is gone.
  MemoryBudget::Lease footprint_;
  std::unique_ptr<Scene> scene_;

  mutable std::mutex mutex_;  // the fields below
  std::shared_ptr<const Frame> current_;
  uint64_t current_number_ = 0;
  uint64_t last_claimed_;
  std::multiset<uint64_t> pending_;  // claimed frames not yet built or failed
  uint64_t floor_ = 0;               // lowest frame the next query may trace
  bool creation_failed_ = false;
  std::vector<Waiter> waiters_;
};

}  // namespace pathkd::server

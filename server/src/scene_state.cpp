#include "scene_state.hpp"

#include <algorithm>

namespace pathkd::server {

namespace {

std::vector<MeshRules> deforming(const std::vector<uint32_t>& vertex_counts) {
  std::vector<MeshRules> meshes(vertex_counts.size());
  for (size_t i = 0; i < meshes.size(); ++i) meshes[i].vertices = vertex_counts[i];
  return meshes;
}

}  // namespace

SceneState::SceneState(uint64_t id, uint64_t first_frame, std::vector<MeshRules> meshes,
                       uint32_t triangles, WorkerPool& builds)
    : id_(id),
      meshes_(std::move(meshes)),
      triangles_(triangles),
      build_queue_(builds),
      last_claimed_(first_frame),
      floor_(first_frame) {
  pending_.insert(first_frame);
}

SceneState::SceneState(uint64_t id, uint64_t first_frame,
                       const std::vector<uint32_t>& vertex_counts, uint32_t triangles,
                       WorkerPool& builds)
    : SceneState(id, first_frame, deforming(vertex_counts), triangles, builds) {}

uint32_t SceneState::instance_count() const {
  uint32_t n = 0;
  for (const MeshRules& m : meshes_) n += m.instance_of != kNotInstance;
  return n;
}

uint64_t SceneState::vertex_total() const {
  uint64_t total = 0;
  for (const MeshRules& m : meshes_) total += m.vertices;
  return total;
}

void SceneState::post_build(WorkerPool::Task task) {
  build_queue_.post(shared_from_this(), std::move(task));
}

bool SceneState::claim_frame(uint64_t frame, uint64_t& last) {
  std::lock_guard lock(mutex_);
  last = last_claimed_;
  if (creation_failed_ || frame <= last_claimed_) return false;
  last_claimed_ = frame;
  pending_.insert(frame);
  return true;
}

void SceneState::publish(uint64_t frame, std::shared_ptr<const Frame> built) {
  std::vector<Waiter> ready;
  {
    std::lock_guard lock(mutex_);
    if (auto it = pending_.find(frame); it != pending_.end()) pending_.erase(it);
    current_ = built;
    current_number_ = frame;
    auto keep = std::stable_partition(waiters_.begin(), waiters_.end(),
                                      [&](const Waiter& w) { return w.min_frame > frame; });
    ready.assign(std::make_move_iterator(keep), std::make_move_iterator(waiters_.end()));
    waiters_.erase(keep, waiters_.end());
  }
  // Outside the lock: handlers post trace work and may re-enter acquire().
  for (auto& w : ready) w.handler(built, frame);
}

void SceneState::abandon(uint64_t frame, bool creation) {
  std::vector<Waiter> dead;
  {
    std::lock_guard lock(mutex_);
    if (auto it = pending_.find(frame); it != pending_.end()) pending_.erase(it);
    if (creation) creation_failed_ = true;
    const uint64_t reachable = reachable_locked();
    const bool none = creation_failed_ || (!current_ && pending_.empty());
    auto keep = std::stable_partition(waiters_.begin(), waiters_.end(), [&](const Waiter& w) {
      return !none && w.min_frame <= reachable;
    });
    dead.assign(std::make_move_iterator(keep), std::make_move_iterator(waiters_.end()));
    waiters_.erase(keep, waiters_.end());
    // Queries after a failed build may trace what remains reachable.
    floor_ = std::min(floor_, reachable);
  }
  for (auto& w : dead) w.handler(nullptr, frame);
}

uint64_t SceneState::reachable_locked() const {
  uint64_t reachable = current_ ? current_number_ : 0;
  if (!pending_.empty()) reachable = std::max(reachable, *pending_.rbegin());
  return reachable;
}

bool SceneState::creation_failed() const {
  std::lock_guard lock(mutex_);
  return creation_failed_;
}

SceneState::Acquire SceneState::acquire(uint64_t min_frame, FrameHandler handler,
                                        uint64_t& latest) {
  std::shared_ptr<const Frame> frame;
  uint64_t number = 0;
  {
    std::lock_guard lock(mutex_);
    latest = reachable_locked();
    const uint64_t wanted = std::max(min_frame, floor_);
    if (creation_failed_ || (!current_ && pending_.empty()) || wanted > latest) {
      return Acquire::kUnavailable;
    }
    floor_ = wanted;
    if (!current_ || current_number_ < wanted) {
      waiters_.push_back({wanted, std::move(handler)});
      return Acquire::kWaiting;
    }
    frame = current_;
    number = current_number_;
    floor_ = number;
  }
  handler(std::move(frame), number);
  return Acquire::kNow;
}

}  // namespace pathkd::server

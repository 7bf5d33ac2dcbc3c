// Keeps a full run inside its time limit (at most 15 minutes on this machine) on
// a machine whose speed and load are unknown: each scene gets a share of the
// time left in proportion to its weight (1 + millions of triangles), each ray
// batch a share of its scene's, each row's rebuilds a tenth of it, and pathkd's
// sweep points are dropped (and reported) once a scene has used its share.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pathkd::bench {

/// Time shares of a run; a limit of 0 means no limit.
class Schedule {
 public:
  /// `weights`: the weight of every scene to come, in order.
  Schedule(double limit_s, std::vector<double> weights, double batch_cap_s);
  /// Starts the next scene, which will run `batches` ray batches at most.
  void start_scene(size_t batches);
  /// How many timed rebuilds a row whose cold build took `cold_ms` gets:
  /// `wanted`, or fewer (at least kMinRebuilds) when they would exceed the
  /// row's allowance.
  uint32_t rebuilds(uint32_t wanted, double cold_ms) const;
  static constexpr uint32_t kMinRebuilds = 3;
  /// A batch of the current scene finished.
  void batch_done();
  /// Seconds the next ray batch may take (warm-up and timed traces); 0: no limit.
  double batch_budget_s() const;
  /// Whether the current scene has used its share (optional work is dropped).
  bool scene_over_share() const;
  /// Seconds given to the current scene; 0 without a limit.
  double scene_share_s() const { return limit_s_ > 0 ? scene_share_s_ : 0.0; }
  double elapsed_s() const;

 private:
  double now_s() const;
  double limit_s_;
  double batch_cap_s_;
  std::vector<double> weights_;
  size_t next_scene_ = 0;
  size_t batches_left_ = 0;
  double scene_start_s_ = 0;
  double scene_share_s_ = 0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace pathkd::bench

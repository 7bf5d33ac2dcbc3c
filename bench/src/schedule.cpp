#include "schedule.hpp"

#include <algorithm>
#include <utility>

namespace pathkd::bench {
namespace {

/// Share of a scene's time given to tracing; builds, the oracle and loading
/// take the rest.
constexpr double kTraceShare = 0.6;
/// No batch gets less than this, however late the run.
constexpr double kMinBatchS = 0.3;
/// Share of a scene's time one row's timed rebuilds may take.
constexpr double kRebuildShare = 0.1;

}  // namespace

Schedule::Schedule(double limit_s, std::vector<double> weights, double batch_cap_s)
    : limit_s_(limit_s),
      batch_cap_s_(batch_cap_s),
      weights_(std::move(weights)),
      start_(std::chrono::steady_clock::now()) {}

double Schedule::now_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

double Schedule::elapsed_s() const { return now_s(); }

void Schedule::start_scene(size_t batches) {
  batches_left_ = batches;
  scene_start_s_ = now_s();
  if (limit_s_ > 0) {
    double remaining = std::max(0.0, limit_s_ - scene_start_s_);
    double total = 0;
    for (size_t k = next_scene_; k < weights_.size(); ++k) total += weights_[k];
    double mine = next_scene_ < weights_.size() ? weights_[next_scene_] : 1.0;
    scene_share_s_ = total > 0 ? remaining * mine / total : remaining;
  }
  ++next_scene_;
}

void Schedule::batch_done() {
  if (batches_left_ > 0) --batches_left_;
}

double Schedule::batch_budget_s() const {
  if (limit_s_ <= 0) return batch_cap_s_;
  double left = scene_share_s_ - (now_s() - scene_start_s_);
  double budget = kTraceShare * left / double(std::max<size_t>(batches_left_, 1));
  budget = std::max(budget, kMinBatchS);
  return batch_cap_s_ > 0 ? std::min(budget, batch_cap_s_) : budget;
}

uint32_t Schedule::rebuilds(uint32_t wanted, double cold_ms) const {
  if (limit_s_ <= 0 || wanted <= kMinRebuilds || cold_ms <= 0) return wanted;
  double fits = kRebuildShare * scene_share_s_ * 1e3 / cold_ms;
  return static_cast<uint32_t>(std::clamp(fits, double(kMinRebuilds), double(wanted)));
}

bool Schedule::scene_over_share() const {
  return limit_s_ > 0 && now_s() - scene_start_s_ > scene_share_s_;
}

}  // namespace pathkd::bench

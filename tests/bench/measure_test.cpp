// The benchmark protocol's subsampling (bench/src/measure.cpp): over its time budget a batch
// is traced on a subsample, and the oracle's rays are judged whatever the subsample kept.
#include <chrono>
#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "measure.hpp"

namespace pathkd::bench {
namespace {

/// A system whose trace costs a fixed time per ray and answers each ray with its own index
/// (carried in the ray's origin), so a hit tells which ray it belongs to.
class SlowRunner : public Runner {
 public:
  std::string system() const override { return "slow"; }
  std::string config() const override { return "fake"; }
  nlohmann::json params() const override { return nlohmann::json::object(); }
  void build_cold() override {}
  void rebuild(std::span<const float>) override {}
  void trace(std::span<const Ray> rays, TraceMode, std::span<Hit> hits) override {
    const auto until =
        std::chrono::steady_clock::now() + rays.size() * std::chrono::microseconds(2);
    while (std::chrono::steady_clock::now() < until) {
    }
    for (size_t i = 0; i < rays.size(); ++i) {
      hits[i] = Hit{1.0f, uint32_t(rays[i].org[0]), 0, 0, 0};
    }
  }
  nlohmann::json tree_stats() const override { return nlohmann::json::object(); }
};

std::vector<Ray> numbered_rays(size_t count) {
  std::vector<Ray> rays(count);
  for (size_t i = 0; i < count; ++i) rays[i] = Ray{{float(i), 0, 0}, 0, {0, 0, 1}, INFINITY};
  return rays;
}

TEST(Measure, EveryOracleRayIsJudgedWhenTheSubsampleCannotHoldThem) {
  // 20,000 rays at 2 us each, 4 traces (warm-up and 3 timed) in a 0.01 s budget: about 1,200
  // rays fit, fewer than the 5,000 oracle rays, so the timed subsample holds every few of
  // them and the rest are traced once more, untimed.
  SlowRunner runner;
  const std::vector<Ray> rays = numbered_rays(20000);
  std::vector<uint32_t> keep;
  for (uint32_t k = 1; k < 20000; k += 4) keep.push_back(k);
  Protocol protocol;
  protocol.rebuilds = 0;
  protocol.batch_budget_s = [] { return 0.01; };
  TriangleMesh mesh;
  const Measurement m = measure(runner, mesh, rays, rays, keep, keep, protocol, [](auto&) {});
  for (const TraceTiming* t :
       {&m.primary_closest, &m.primary_any, &m.incoherent_closest, &m.incoherent_any}) {
    EXPECT_LT(t->traced, keep.size()) << "the budget did not cut the batch below the oracle's rays";
    EXPECT_GT(t->judged_untimed, 0u);
    EXPECT_EQ(t->traced + t->judged_untimed, keep.size());
  }
  for (const std::vector<Hit>* hits : {&m.hits.primary_closest, &m.hits.primary_any,
                                       &m.hits.incoherent_closest, &m.hits.incoherent_any}) {
    ASSERT_EQ(hits->size(), rays.size());
    const std::set<uint32_t> judged(keep.begin(), keep.end());
    size_t untraced = 0;
    for (uint32_t i = 0; i < rays.size(); ++i) {
      const Hit& h = (*hits)[i];
      if (judged.count(i)) {
        ASSERT_TRUE(is_traced(h)) << "oracle ray " << i << " was not traced";
        EXPECT_EQ(h.prim, i) << "oracle ray " << i << " got another ray's hit";
      } else {
        untraced += is_traced(h) ? 0 : 1;
      }
    }
    EXPECT_EQ(untraced, rays.size() - keep.size()) << "rays outside the oracle's were traced";
  }
}

TEST(Measure, AnUncutBatchTracesEveryRayOnce) {
  SlowRunner runner;
  const std::vector<Ray> rays = numbered_rays(3000);
  const std::vector<uint32_t> keep = {0, 10, 2999};
  Protocol protocol;
  protocol.rebuilds = 0;
  TriangleMesh mesh;
  const Measurement m = measure(runner, mesh, rays, rays, keep, keep, protocol, [](auto&) {});
  EXPECT_EQ(m.primary_closest.traced, rays.size());
  EXPECT_EQ(m.primary_closest.judged_untimed, 0u);
  for (uint32_t i = 0; i < rays.size(); ++i) EXPECT_EQ(m.hits.primary_closest[i].prim, i);
}

}  // namespace
}  // namespace pathkd::bench

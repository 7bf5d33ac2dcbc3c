// The benchmark's mismatch rules (bench/README.md, "Accuracy").
#include <limits>

#include <gtest/gtest.h>

#include "compare.hpp"

namespace pathkd::bench {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
const Hit kMiss{kInf, kInvalidId, 0, 0, kInvalidId};

TEST(Compare, SameTriangleNeverDiffers) {
  EXPECT_FALSE(closest_differs(Hit{1.0f, 5, 0, 0, 0}, Hit{1.5f, 5, 0, 0, 0}, 1e-3));
}

TEST(Compare, OtherTriangleDiffersOnlyBeyondTolerance) {
  EXPECT_FALSE(closest_differs(Hit{1.0f, 5, 0, 0, 0}, Hit{1.0005f, 6, 0, 0, 0}, 1e-3));
  EXPECT_TRUE(closest_differs(Hit{1.0f, 5, 0, 0, 0}, Hit{1.002f, 6, 0, 0, 0}, 1e-3));
}

TEST(Compare, HitAgainstMissDiffers) {
  EXPECT_TRUE(closest_differs(Hit{1.0f, 5, 0, 0, 0}, kMiss, 1e-3));
  EXPECT_FALSE(closest_differs(kMiss, kMiss, 1e-3));
  EXPECT_TRUE(closest_differs(kMiss, OracleHit{3, 2.0}, 1e-3));
  EXPECT_FALSE(closest_differs(Hit{2.0f, 3, 0, 0, 0}, OracleHit{3, 2.0}, 1e-3));
}

TEST(Compare, CountsEachRayOnceAndSkipsUntraced) {
  RayHits a, b;
  Hit untraced{kInf, kInvalidId, 0, 0, kNotTraced};
  a.primary_closest = {Hit{1, 1, 0, 0, 0}, kMiss, untraced};
  a.primary_any = {kMiss, kMiss, untraced};
  b.primary_closest = {Hit{1, 1, 0, 0, 0}, Hit{1, 2, 0, 0, 0}, Hit{1, 2, 0, 0, 0}};
  b.primary_any = {Hit{0, 0, 0, 0, 0}, Hit{0, 0, 0, 0, 0}, Hit{0, 0, 0, 0, 0}};
  MismatchCount m = compare_hits(a, b, 1e-3, {}, {});
  EXPECT_EQ(m.rays, 2u);
  EXPECT_EQ(m.closest_differing, 1u);
  EXPECT_EQ(m.any_differing, 2u);
  EXPECT_EQ(m.rays_differing, 2u);
  EXPECT_DOUBLE_EQ(m.rate(), 1.0);
}

TEST(Compare, OracleSubsampleUsesIndices) {
  RayHits a;
  a.primary_closest = {kMiss, Hit{4, 7, 0, 0, 0}};
  a.primary_any = {kMiss, Hit{0, 0, 0, 0, 0}};
  OracleHits o;
  o.primary_index = {1};
  o.primary = {OracleHit{7, 4.0}};
  MismatchCount m = compare_with_oracle(a, o, 1e-6, {}, {});
  EXPECT_EQ(m.rays, 1u);
  EXPECT_EQ(m.rays_differing, 0u);
}

TEST(Compare, HitAgainstMissAtTminIsSpared) {
  // The hit lies 1e-4 past tmin = 2 with a tolerance of 1e-3: not differing.
  std::vector<Ray> rays = {Ray{{0, 0, 0}, 2.0f, {0, 0, 1}, kInf},
                           Ray{{0, 0, 0}, 1.0f, {0, 0, 1}, kInf}};
  RayHits a, b;
  a.primary_closest = {Hit{2.0001f, 3, 0, 0, 0}, Hit{2.0001f, 3, 0, 0, 0}};
  a.primary_any = {Hit{0, 3, 0, 0, 0}, Hit{0, 3, 0, 0, 0}};
  b.primary_closest = {kMiss, kMiss};
  b.primary_any = {kMiss, kMiss};
  MismatchCount m = compare_hits(a, b, 1e-3, rays, {});
  EXPECT_EQ(m.rays, 2u);
  EXPECT_EQ(m.boundary, 1u);
  EXPECT_EQ(m.rays_differing, 1u);  // the second ray's tmin is far from its hit
}

}  // namespace
}  // namespace pathkd::bench

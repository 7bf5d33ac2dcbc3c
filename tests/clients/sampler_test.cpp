// glTF keyframe interpolation against values worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "pathkd/anim/sampler.hpp"

using namespace pathkd::anim;

namespace {

double at(const Sampler& s, double t, ChannelPath path = ChannelPath::kWeights) {
  std::vector<double> out(s.components);
  sample(s, path, t, out);
  return out[0];
}

Sampler scalar(Interpolation mode, std::vector<float> input, std::vector<float> output) {
  Sampler s;
  s.interpolation = mode;
  s.components = 1;
  s.input = std::move(input);
  s.output = std::move(output);
  return s;
}

}  // namespace

TEST(Sampler, StepHoldsEachKeyUntilTheNext) {
  const Sampler s = scalar(Interpolation::kStep, {0, 1, 3}, {0, 10, 30});
  EXPECT_EQ(at(s, -1), 0);
  EXPECT_EQ(at(s, 0.5), 0);
  EXPECT_EQ(at(s, 1), 10);
  EXPECT_EQ(at(s, 2.999), 10);
  EXPECT_EQ(at(s, 3), 30);
  EXPECT_EQ(at(s, 7), 30);
}

TEST(Sampler, LinearInterpolatesAndClamps) {
  const Sampler s = scalar(Interpolation::kLinear, {1, 2, 4}, {0, 10, 30});
  EXPECT_DOUBLE_EQ(at(s, 0), 0);  // before the first key: the first value
  EXPECT_DOUBLE_EQ(at(s, 1.25), 2.5);
  EXPECT_DOUBLE_EQ(at(s, 3), 20);
  EXPECT_DOUBLE_EQ(at(s, 9), 30);
}

TEST(Sampler, CubicSplineScalesTangentsByTheKeyInterval) {
  // Keys at 0 and 2 s, values 0 and 1, out-tangent of key 0 = 1 per second,
  // in-tangent of key 1 = 0. At u = 0.5: 0.5*0 + 2*0.125*1 + 0.5*1 + 2*(-0.125)*0.
  const Sampler s = scalar(Interpolation::kCubicSpline, {0, 2},
                           {/*a0*/ 9, /*v0*/ 0, /*b0*/ 1,
                            /*a1*/ 0, /*v1*/ 1, /*b1*/ 9});
  EXPECT_NEAR(at(s, 1), 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(at(s, 0), 0);
  EXPECT_DOUBLE_EQ(at(s, 2), 1);
  // The curve leaves key 0 with slope b0 (per second), whatever the interval.
  EXPECT_NEAR((at(s, 1e-4) - at(s, 0)) / 1e-4, 1.0, 1e-3);
  // u = 0.25: h00 = 0.84375, h10 = 0.140625 * 2, h01 = 0.15625.
  EXPECT_NEAR(at(s, 0.5), 0.28125 + 0.15625, 1e-12);
}

TEST(Sampler, LinearRotationIsSphericalAlongTheShorterArc) {
  Sampler s;
  s.interpolation = Interpolation::kLinear;
  s.components = 4;
  s.input = {0, 1};
  const double h = std::numbers::pi / 4;  // half of 90 degrees
  // The second key is stored negated: the same rotation, the long way round.
  s.output = {0, 0, 0, 1, 0, 0, float(-std::sin(h)), float(-std::cos(h))};
  std::vector<double> q(4);
  sample(s, ChannelPath::kRotation, 0.5, q);
  const double e = std::numbers::pi / 8;  // 45 degrees, halved
  const double dot = q[2] * std::sin(e) + q[3] * std::cos(e);
  EXPECT_NEAR(std::abs(dot), 1.0, 1e-6) << q[0] << " " << q[1] << " " << q[2] << " " << q[3];
  // A third of the way: 30 degrees about z.
  sample(s, ChannelPath::kRotation, 1.0 / 3, q);
  EXPECT_NEAR(std::abs(q[2]), std::sin(std::numbers::pi / 12), 1e-6);
  EXPECT_NEAR(std::abs(q[3]), std::cos(std::numbers::pi / 12), 1e-6);
}

TEST(Sampler, CubicSplineRotationIsNormalized) {
  Sampler s;
  s.interpolation = Interpolation::kCubicSpline;
  s.components = 4;
  s.input = {0, 1};
  s.output = {0, 0, 0, 0, /*v0*/ 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, /*v1*/ 0, 0, 1, 0, 0, 0, 0, 0};
  std::vector<double> q(4);
  sample(s, ChannelPath::kRotation, 0.5, q);
  EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-12);
  EXPECT_NEAR(q[2], std::sqrt(0.5), 1e-12);  // (0, 0, .5, .5) normalized
}

TEST(Sampler, EqualKeyTimesDoNotDivideByZero) {
  const Sampler s = scalar(Interpolation::kLinear, {0, 1, 1, 2}, {0, 1, 5, 6});
  EXPECT_DOUBLE_EQ(at(s, 1.5), 5.5);
  EXPECT_TRUE(std::isfinite(at(s, 1)));
}

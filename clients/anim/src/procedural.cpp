#include "pathkd/anim/procedural.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace pathkd::anim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kLength = 4.0;  // ribbon extent in x, centered on 0
constexpr double kWidth = 2.0;   // ribbon extent in y

Quat axis_angle(const Vec3& axis, double degrees) {
  const double h = degrees * kPi / 360;
  return {axis.x * std::sin(h), axis.y * std::sin(h), axis.z * std::sin(h), std::cos(h)};
}

void push(std::vector<float>& out, const Quat& q) {
  out.insert(out.end(), {float(q.x), float(q.y), float(q.z), float(q.w)});
}

Mesh make_ribbon(const ProceduralConfig& c) {
  Mesh m;
  m.name = "ribbon";
  const uint32_t n = c.grid;
  const uint32_t j = c.joints;
  const double spacing = kLength / (j - 1);
  m.influences = 4;
  std::vector<float> wave;
  for (uint32_t iy = 0; iy <= n; ++iy) {
    for (uint32_t ix = 0; ix <= n; ++ix) {
      const double x = -kLength / 2 + kLength * ix / n;
      const double y = -kWidth / 2 + kWidth * iy / n;
      m.positions.insert(m.positions.end(), {float(x), float(y), 0.0f});
      wave.insert(
          wave.end(),
          {0.0f, 0.0f, float(0.25 * std::sin(2 * kPi * x / 1.3) * std::cos(kPi * y / kWidth))});
      // Linear blend between the two joints around x.
      const double f = std::clamp((x + kLength / 2) / spacing, 0.0, double(j - 1));
      const uint32_t j0 = std::min(static_cast<uint32_t>(f), j - 2);
      const float w1 = static_cast<float>(f - j0);
      m.joints.insert(m.joints.end(), {uint16_t(j0), uint16_t(j0 + 1), 0, 0});
      m.weights.insert(m.weights.end(), {1 - w1, w1, 0.0f, 0.0f});
    }
  }
  for (uint32_t iy = 0; iy < n; ++iy) {
    for (uint32_t ix = 0; ix < n; ++ix) {
      const uint32_t a = iy * (n + 1) + ix, b = a + 1, d = a + n + 1, e = d + 1;
      m.indices.insert(m.indices.end(), {a, b, e, a, e, d});
    }
  }
  m.targets.push_back(std::move(wave));
  m.default_weights = {0.0f};
  return m;
}

Mesh make_torus(const ProceduralConfig& c) {
  Mesh m;
  m.name = "torus";
  const double big = 0.45, small = 0.15;
  const uint32_t nr = c.torus_ring, nt = c.torus_tube;
  for (uint32_t i = 0; i < nr; ++i) {
    const double u = 2 * kPi * i / nr;
    for (uint32_t k = 0; k < nt; ++k) {
      const double v = 2 * kPi * k / nt;
      const double r = big + small * std::cos(v);
      m.positions.insert(m.positions.end(), {float(r * std::cos(u)), float(small * std::sin(v)),
                                             float(r * std::sin(u))});
    }
  }
  for (uint32_t i = 0; i < nr; ++i) {
    for (uint32_t k = 0; k < nt; ++k) {
      const uint32_t a = i * nt + k, b = i * nt + (k + 1) % nt;
      const uint32_t d = ((i + 1) % nr) * nt + k, e = ((i + 1) % nr) * nt + (k + 1) % nt;
      m.indices.insert(m.indices.end(), {a, b, e, a, e, d});
    }
  }
  return m;
}

}  // namespace

Model make_procedural_model(const ProceduralConfig& c) {
  if (c.grid < 1 || c.grid > 2048 || c.joints < 2 || c.joints > 64 || c.torus_ring < 3 ||
      c.torus_tube < 3 || !(c.duration > 0)) {
    throw pathkd::Error(pathkd::ErrorCode::kInvalidArgument,
                        "procedural scene: grid 1..2048, joints 2..64, torus segments >= 3, "
                        "duration > 0");
  }
  Model model;
  model.meshes.push_back(make_ribbon(c));
  model.meshes.push_back(make_torus(c));
  const uint32_t j = c.joints;
  const double spacing = kLength / (j - 1);
  // Nodes: 0 ribbon (mesh 0, skin 0), 1..j joint chain, then orbit pivot and torus.
  Node ribbon;
  ribbon.name = "ribbon";
  ribbon.mesh = 0;
  ribbon.skin = 0;
  model.nodes.push_back(ribbon);
  Skin skin;
  skin.name = "spine";
  for (uint32_t k = 0; k < j; ++k) {
    Node joint;
    joint.name = "joint" + std::to_string(k);
    joint.translation = k == 0 ? Vec3{-kLength / 2, 0, 0} : Vec3{spacing, 0, 0};
    if (k + 1 < j) joint.children.push_back(2 + k);
    model.nodes.push_back(joint);
    skin.joints.push_back(1 + k);
    Mat4 ibm;  // inverse of the joint's bind pose: a translation to -x
    ibm(0, 3) = kLength / 2 - spacing * k;
    skin.inverse_bind.push_back(ibm);
  }
  model.skins.push_back(skin);
  const uint32_t pivot = static_cast<uint32_t>(model.nodes.size());
  Node orbit;
  orbit.name = "orbit";
  orbit.children.push_back(pivot + 1);
  model.nodes.push_back(orbit);
  Node torus;
  torus.name = "torus";
  torus.mesh = 1;
  torus.translation = {2.8, 0.4, 0};
  model.nodes.push_back(torus);
  model.roots = {0, 1, pivot};

  Animation anim;
  anim.name = "twist";
  const double d = c.duration;
  // Twist: every joint but the root turns about x, out and back in.
  Sampler twist;
  twist.components = 4;
  twist.interpolation = Interpolation::kLinear;
  twist.input = {0.0f, float(d / 4), float(d / 2), float(3 * d / 4), float(d)};
  for (double deg : {0.0, c.twist_deg, 0.0, -c.twist_deg, 0.0})
    push(twist.output, axis_angle({1, 0, 0}, deg));
  anim.samplers.push_back(twist);
  for (uint32_t k = 1; k < j; ++k) anim.channels.push_back({0, 1 + k, ChannelPath::kRotation});
  // Wave weight: CUBICSPLINE with zero tangents at the ends, steep in the middle.
  Sampler wave;
  wave.components = 1;
  wave.interpolation = Interpolation::kCubicSpline;
  wave.input = {0.0f, float(d / 2), float(d)};
  wave.output = {0, 0, 0, /**/ -2.0f / float(d), 1, -2.0f / float(d), /**/ 0, 0, 0};
  anim.samplers.push_back(wave);
  anim.channels.push_back({1, 0, ChannelPath::kWeights});
  // LINEAR rotation keys about `axis`, a quarter turn per step over the clip
  // (slerp between them).
  const auto quarter_turns = [&](Vec3 axis, int steps) {
    Sampler s;
    s.components = 4;
    s.interpolation = Interpolation::kLinear;
    for (int k = 0; k <= steps; ++k) {
      s.input.push_back(float(d * k / steps));
      push(s.output, axis_angle(axis, 90.0 * k));
    }
    return s;
  };
  // Orbit: the pivot turns about y in four quarter steps.
  anim.samplers.push_back(quarter_turns({0, 1, 0}, 4));
  anim.channels.push_back({2, pivot, ChannelPath::kRotation});
  // Spin: the torus tumbles about its own x axis.
  anim.samplers.push_back(quarter_turns({1, 0, 0}, 8));
  anim.channels.push_back({3, pivot + 1, ChannelPath::kRotation});
  // Pulse: STEP scale, bigger for the second half.
  Sampler pulse;
  pulse.components = 3;
  pulse.interpolation = Interpolation::kStep;
  pulse.input = {0.0f, float(d / 2)};
  pulse.output = {1, 1, 1, 1.3f, 1.3f, 1.3f};
  anim.samplers.push_back(pulse);
  anim.channels.push_back({4, pivot + 1, ChannelPath::kScale});
  model.animations.push_back(std::move(anim));
  finalize_model(model);
  return model;
}

}  // namespace pathkd::anim

#include "pathkd/anim/procedural.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace pathkd::anim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kLength = 4.0;     // ribbon extent in x, centered on 0
constexpr double kWidth = 2.0;      // ribbon extent in y
constexpr double kGround = 7.2;     // ground extent in x and z, centered on 0: the torus's orbit
constexpr double kGroundY = -1.6;   // below the ribbon (|y| <= 1) and the torus (y >= -0.4)
constexpr double kProp = 0.5;       // box side
constexpr double kPropOrbit = 3.0;  // around the ribbon, under the torus (its y >= -0.38)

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

// A kGround x kGround square in the y = kGroundY plane, n x n quads, facing up.
Mesh make_ground(uint32_t n) {
  Mesh m;
  m.name = "ground";
  for (uint32_t iz = 0; iz <= n; ++iz) {
    for (uint32_t ix = 0; ix <= n; ++ix) {
      m.positions.insert(m.positions.end(),
                         {float(-kGround / 2 + kGround * ix / n), float(kGroundY),
                          float(-kGround / 2 + kGround * iz / n)});
    }
  }
  for (uint32_t iz = 0; iz < n; ++iz) {
    for (uint32_t ix = 0; ix < n; ++ix) {
      const uint32_t a = iz * (n + 1) + ix, b = a + 1, d = a + n + 1, e = d + 1;
      m.indices.insert(m.indices.end(), {a, d, e, a, e, b});
    }
  }
  return m;
}

// A box of side kProp centred on the origin, each face n x n quads.
Mesh make_box(uint32_t n) {
  Mesh m;
  m.name = "prop";
  const double h = kProp / 2;
  // Each face: a corner and two edge directions (outward by the right-hand rule).
  struct Face {
    Vec3 o, u, v;
  };
  const Face faces[] = {
      {{h, -h, h}, {0, 0, -1}, {0, 1, 0}}, {{-h, -h, -h}, {0, 0, 1}, {0, 1, 0}},
      {{-h, h, h}, {1, 0, 0}, {0, 0, -1}}, {{-h, -h, -h}, {1, 0, 0}, {0, 0, 1}},
      {{-h, -h, h}, {1, 0, 0}, {0, 1, 0}}, {{h, -h, -h}, {-1, 0, 0}, {0, 1, 0}},
  };
  for (const Face& f : faces) {
    const uint32_t first = m.vertex_count();
    for (uint32_t iv = 0; iv <= n; ++iv) {
      for (uint32_t iu = 0; iu <= n; ++iu) {
        const double a = kProp * iu / n, b = kProp * iv / n;
        m.positions.insert(m.positions.end(), {float(f.o.x + a * f.u.x + b * f.v.x),
                                               float(f.o.y + a * f.u.y + b * f.v.y),
                                               float(f.o.z + a * f.u.z + b * f.v.z)});
      }
    }
    for (uint32_t iv = 0; iv < n; ++iv) {
      for (uint32_t iu = 0; iu < n; ++iu) {
        const uint32_t a = first + iv * (n + 1) + iu, b = a + 1, d = a + n + 1, e = d + 1;
        m.indices.insert(m.indices.end(), {a, b, e, a, e, d});
      }
    }
  }
  return m;
}

}  // namespace

Model make_procedural_model(const ProceduralConfig& c) {
  if (c.grid < 1 || c.grid > 2048 || c.joints < 2 || c.joints > 64 || c.torus_ring < 3 ||
      c.torus_tube < 3 || c.ground_grid > 1024 || c.props > 64 ||
      (c.props > 0 && (c.prop_grid < 1 || c.prop_grid > 64)) || !(c.duration > 0)) {
    throw pathkd::Error(pathkd::ErrorCode::kInvalidArgument,
                        "procedural scene: grid 1..2048, joints 2..64, torus segments >= 3, "
                        "ground grid 0..1024, props 0..64 with prop grid 1..64, duration > 0");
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
  // The ground: a mesh node no channel moves (static); then the props, one box mesh drawn
  // by every prop node, each moved by its own channels (rigid).
  if (c.ground_grid > 0) {
    model.meshes.push_back(make_ground(c.ground_grid));
    Node ground;
    ground.name = "ground";
    ground.mesh = static_cast<int32_t>(model.meshes.size() - 1);
    model.roots.push_back(static_cast<uint32_t>(model.nodes.size()));
    model.nodes.push_back(ground);
  }
  const uint32_t first_prop = static_cast<uint32_t>(model.nodes.size());
  if (c.props > 0) {
    model.meshes.push_back(make_box(c.prop_grid));
    for (uint32_t k = 0; k < c.props; ++k) {
      Node prop;
      prop.name = "prop" + std::to_string(k);
      prop.mesh = static_cast<int32_t>(model.meshes.size() - 1);
      // The rest pose: where the clip starts it.
      const double a = 2 * kPi * k / c.props;
      prop.translation = {kPropOrbit * std::cos(a), kGroundY + kProp / 2, kPropOrbit * std::sin(a)};
      model.roots.push_back(static_cast<uint32_t>(model.nodes.size()));
      model.nodes.push_back(prop);
    }
  }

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
  // Props: each circles the scene once per clip against the torus's orbit, spread evenly,
  // hopping twice per turn (LINEAR translation keys), and turns about y as it goes.
  for (uint32_t k = 0; k < c.props; ++k) {
    constexpr int kKeys = 16;
    Sampler path;
    path.components = 3;
    path.interpolation = Interpolation::kLinear;
    Sampler turn;
    turn.components = 4;
    turn.interpolation = Interpolation::kLinear;
    for (int key = 0; key <= kKeys; ++key) {
      const double f = double(key) / kKeys;
      const double a = 2 * kPi * (double(k) / c.props - f);
      const double hop = 0.3 * std::fabs(std::sin(2 * kPi * f));
      path.input.push_back(float(d * f));
      path.output.insert(path.output.end(),
                         {float(kPropOrbit * std::cos(a)), float(kGroundY + kProp / 2 + hop),
                          float(kPropOrbit * std::sin(a))});
      turn.input.push_back(float(d * f));
      push(turn.output, axis_angle({0, 1, 0}, -360.0 * f));
    }
    anim.samplers.push_back(std::move(path));
    anim.channels.push_back({static_cast<uint32_t>(anim.samplers.size() - 1), first_prop + k,
                             ChannelPath::kTranslation});
    anim.samplers.push_back(std::move(turn));
    anim.channels.push_back(
        {static_cast<uint32_t>(anim.samplers.size() - 1), first_prop + k, ChannelPath::kRotation});
  }
  model.animations.push_back(std::move(anim));
  finalize_model(model);
  return model;
}

}  // namespace pathkd::anim

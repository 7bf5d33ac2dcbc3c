#include "pathkd/anim/animator.hpp"

#include <algorithm>

#include "pathkd/anim/sampler.hpp"

namespace pathkd::anim {

namespace {

// Whether a scale sampler's values reach zero on an axis or change sign between keys (for
// CUBICSPLINE, the values between the tangents).
bool scale_may_vanish(const Sampler& s) {
  const size_t stride = s.interpolation == Interpolation::kCubicSpline ? 9 : 3;
  const size_t first = s.interpolation == Interpolation::kCubicSpline ? 3 : 0;
  for (size_t k = first; k + 3 <= s.output.size(); k += stride) {
    for (size_t a = 0; a < 3; ++a) {
      const float v = s.output[k + a];
      if (v == 0) return true;
      if (k >= first + stride && (v < 0) != (s.output[k - stride + a] < 0)) return true;
    }
  }
  return false;
}

}  // namespace

void Bounds::add(const Vec3& p) {
  lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
}

Animator::Animator(const Model& model, std::optional<uint32_t> animation) : model_(model) {
  if (animation) {
    if (*animation >= model.animations.size()) {
      throw pathkd::Error(pathkd::ErrorCode::kInvalidArgument,
                          "animation " + std::to_string(*animation) + " does not exist");
    }
    animation_ = &model.animations[*animation];
  }
  const size_t n = model.nodes.size();
  // Parents before children: breadth first from every root of the forest.
  for (size_t i = 0; i < n; ++i) {
    if (model.nodes[i].parent < 0) order_.push_back(static_cast<uint32_t>(i));
  }
  for (size_t k = 0; k < order_.size(); ++k) {
    for (uint32_t c : model.nodes[order_[k]].children) order_.push_back(c);
  }
  translation_.resize(n);
  rotation_.resize(n);
  scale_.resize(n);
  node_weights_.resize(n);
  world_.resize(n);

  std::vector<bool> weights_animated(n, false);
  // Nodes whose world transform the clip changes: a TRS channel on them or an ancestor.
  std::vector<bool> moves(n, false);
  if (animation_) {
    for (const Channel& ch : animation_->channels) {
      if (ch.path == ChannelPath::kWeights) {
        weights_animated[ch.node] = true;
      } else {
        moves[ch.node] = true;
      }
    }
  }
  // Nodes whose world transform may flatten space onto a plane (a zero scale on an axis,
  // at rest or at a key, or crossing zero between keys; a singular matrix): a mesh under
  // one cannot be traced in its own space, so it is never rigid nor an instance.
  std::vector<bool> singular(n, false);
  for (size_t i = 0; i < n; ++i) {
    const Node& node = model.nodes[i];
    if (node.matrix) {
      const Mat4& m = *node.matrix;
      const double det = m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1)) -
                         m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0)) +
                         m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
      singular[i] = det == 0;
    } else {
      singular[i] = node.scale.x == 0 || node.scale.y == 0 || node.scale.z == 0;
    }
  }
  if (animation_) {
    for (const Channel& ch : animation_->channels) {
      if (ch.path == ChannelPath::kScale && scale_may_vanish(animation_->samplers[ch.sampler])) {
        singular[ch.node] = true;
      }
    }
  }
  for (uint32_t i : order_) {  // parents before children
    const int32_t parent = model.nodes[i].parent;
    if (parent >= 0 && moves[parent]) moves[i] = true;
    if (parent >= 0 && singular[parent]) singular[i] = true;
  }
  for (const Instance& inst : model.instances) {
    InstanceState s;
    s.node = inst.node;
    s.mesh = inst.mesh;
    const Node& node = model.nodes[inst.node];
    const Mesh& mesh = model.meshes[inst.mesh];
    s.skin = node.skin >= 0 && mesh.influences > 0 ? node.skin : -1;
    s.weights_animated = weights_animated[inst.node] && !mesh.targets.empty();
    s.rigid = s.skin < 0 && !s.weights_animated && !(moves[inst.node] && singular[inst.node]);
    s.motion = !s.rigid ? pathkd::Motion::kDeforming
                        : (moves[inst.node] ? pathkd::Motion::kRigid : pathkd::Motion::kStatic);
    s.placeable = !singular[inst.node];
    const std::vector<float>& w = node.weights.empty() ? mesh.default_weights : node.weights;
    s.weights.assign(w.begin(), w.end());
    s.positions = mesh.positions;
    if (s.rigid) {
      // Constant morph weights are baked into the rigid vertices once.
      for (size_t t = 0; t < mesh.targets.size(); ++t) {
        if (s.weights[t] == 0) continue;
        const float wt = static_cast<float>(s.weights[t]);
        for (size_t k = 0; k < s.positions.size(); ++k) s.positions[k] += wt * mesh.targets[t][k];
      }
    }
    instances_.push_back(std::move(s));
  }
  evaluate(0.0);
}

double Animator::duration() const { return animation_ ? animation_->duration : 0.0; }

std::span<const uint32_t> Animator::indices(size_t i) const {
  return model_.meshes[instances_[i].mesh].indices;
}

void Animator::evaluate(double time) {
  const size_t n = model_.nodes.size();
  for (size_t i = 0; i < n; ++i) {
    const Node& node = model_.nodes[i];
    translation_[i] = node.translation;
    rotation_[i] = node.rotation;
    scale_[i] = node.scale;
    node_weights_[i].clear();
  }
  if (animation_) {
    for (const Channel& ch : animation_->channels) {
      const Sampler& s = animation_->samplers[ch.sampler];
      scratch_.resize(s.components);
      sample(s, ch.path, time, scratch_);
      switch (ch.path) {
        case ChannelPath::kTranslation:
          translation_[ch.node] = {scratch_[0], scratch_[1], scratch_[2]};
          break;
        case ChannelPath::kRotation:
          rotation_[ch.node] = {scratch_[0], scratch_[1], scratch_[2], scratch_[3]};
          break;
        case ChannelPath::kScale:
          scale_[ch.node] = {scratch_[0], scratch_[1], scratch_[2]};
          break;
        case ChannelPath::kWeights:
          node_weights_[ch.node].assign(scratch_.begin(), scratch_.end());
          break;
      }
    }
  }
  for (uint32_t i : order_) {
    const Node& node = model_.nodes[i];
    const Mat4 local =
        node.matrix ? *node.matrix : compose_trs(translation_[i], rotation_[i], scale_[i]);
    world_[i] = node.parent >= 0 ? world_[node.parent] * local : local;
  }
  for (InstanceState& inst : instances_) {
    if (inst.rigid) {
      inst.transform = to_transform(world_[inst.node]);
    } else {
      if (inst.weights_animated && !node_weights_[inst.node].empty()) {
        inst.weights = node_weights_[inst.node];
      }
      deform(inst);
    }
  }
}

void Animator::deform(InstanceState& inst) {
  const Mesh& mesh = model_.meshes[inst.mesh];
  const size_t floats = mesh.positions.size();
  // Morph targets first (in the mesh's space), then the skin or the node transform.
  const std::vector<float>* source = &mesh.positions;
  bool any_weight = false;
  for (double w : inst.weights) any_weight |= w != 0;
  if (any_weight) {
    morphed_ = mesh.positions;
    for (size_t t = 0; t < mesh.targets.size(); ++t) {
      if (inst.weights[t] == 0) continue;
      const float w = static_cast<float>(inst.weights[t]);
      const float* d = mesh.targets[t].data();
      for (size_t k = 0; k < floats; ++k) morphed_[k] += w * d[k];
    }
    source = &morphed_;
  }
  const float* src = source->data();
  float* dst = inst.positions.data();
  const size_t vertices = floats / 3;
  const Transform node_tf = to_transform(world_[inst.node]);
  if (inst.skin < 0) {
    const float* m = node_tf.data();
    for (size_t v = 0; v < vertices; ++v) {
      const float x = src[3 * v], y = src[3 * v + 1], z = src[3 * v + 2];
      dst[3 * v] = m[0] * x + m[1] * y + m[2] * z + m[3];
      dst[3 * v + 1] = m[4] * x + m[5] * y + m[6] * z + m[7];
      dst[3 * v + 2] = m[8] * x + m[9] * y + m[10] * z + m[11];
    }
    return;
  }
  // Joint matrix j = world(joint j) * inverseBind(j); the mesh node's own
  // transform is ignored for skinned meshes (glTF 2.0, 3.7.3.3).
  const Skin& skin = model_.skins[inst.skin];
  joint_matrices_.resize(12 * skin.joints.size());
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    const Transform t = to_transform(world_[skin.joints[j]] * skin.inverse_bind[j]);
    std::copy(t.begin(), t.end(), joint_matrices_.begin() + 12 * j);
  }
  const uint32_t inf = mesh.influences;
  const uint16_t* joints = mesh.joints.data();
  const float* weights = mesh.weights.data();
  for (size_t v = 0; v < vertices; ++v) {
    float m[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    float total = 0;
    for (uint32_t k = 0; k < inf; ++k) {
      const float w = weights[v * inf + k];
      if (w == 0) continue;
      total += w;
      const float* j = &joint_matrices_[12 * size_t{joints[v * inf + k]}];
      for (int e = 0; e < 12; ++e) m[e] += w * j[e];
    }
    // A vertex without influences (glTF leaves it undefined) follows its node.
    const float* use = total != 0 ? m : node_tf.data();
    const float x = src[3 * v], y = src[3 * v + 1], z = src[3 * v + 2];
    dst[3 * v] = use[0] * x + use[1] * y + use[2] * z + use[3];
    dst[3 * v + 1] = use[4] * x + use[5] * y + use[6] * z + use[7];
    dst[3 * v + 2] = use[8] * x + use[9] * y + use[10] * z + use[11];
  }
}

std::vector<pathkd::MeshData> Animator::mesh_data(bool instances) const {
  std::vector<pathkd::MeshData> out;
  out.reserve(instances_.size());
  for (size_t i = 0; i < instances_.size(); ++i) {
    pathkd::MeshData m;
    m.transform = instances_[i].transform;
    m.motion = instances_[i].motion;
    if (instances && instances_[i].rigid && instances_[i].placeable) {
      // The first earlier rigid drawing of the same geometry: same mesh, same baked weights.
      size_t j = 0;
      while (j < i && !(instances_[j].rigid && instances_[j].placeable &&
                        instances_[j].mesh == instances_[i].mesh &&
                        instances_[j].weights == instances_[i].weights)) {
        ++j;
      }
      if (j < i) {
        m.instance_of = static_cast<int32_t>(j);
        out.push_back(std::move(m));
        continue;
      }
    }
    m.positions = instances_[i].positions;
    const auto idx = indices(i);
    m.indices.assign(idx.begin(), idx.end());
    out.push_back(std::move(m));
  }
  return out;
}

Bounds Animator::bounds() const {
  Bounds b;
  for (const InstanceState& inst : instances_) {
    const float* m = inst.transform.data();
    for (size_t v = 0; v + 2 < inst.positions.size(); v += 3) {
      const double x = inst.positions[v], y = inst.positions[v + 1], z = inst.positions[v + 2];
      b.add({m[0] * x + m[1] * y + m[2] * z + m[3], m[4] * x + m[5] * y + m[6] * z + m[7],
             m[8] * x + m[9] * y + m[10] * z + m[11]});
    }
  }
  return b;
}

}  // namespace pathkd::anim

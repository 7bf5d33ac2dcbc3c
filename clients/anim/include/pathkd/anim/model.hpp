// An animated scene in memory, independent of its file format: the node
// hierarchy, triangle meshes with skinning and morph data, skins and animation
// clips, with the meaning the glTF 2.0 specification gives them. Loaded from
// glTF (gltf_loader.hpp) or made in code (procedural.hpp); evaluated by
// Animator (animator.hpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pathkd/anim/math.hpp"

namespace pathkd::anim {

/// How a sampler interpolates between keyframes (glTF animation.sampler.interpolation).
enum class Interpolation { kStep, kLinear, kCubicSpline };

/// The node property an animation channel drives.
enum class ChannelPath { kTranslation, kRotation, kScale, kWeights };

/// Keyframes: times and values. For kCubicSpline each keyframe holds three
/// values in order in-tangent, value, out-tangent, as glTF stores them.
struct Sampler {
  std::vector<float> input;   ///< keyframe times in seconds, non-decreasing
  std::vector<float> output;  ///< components per value, values per keyframe as above
  uint32_t components = 0;    ///< 3 (translation, scale), 4 (rotation), or morph target count
  Interpolation interpolation = Interpolation::kLinear;
};

/// Drives one property of one node with one sampler.
struct Channel {
  uint32_t sampler = 0;  ///< index into Animation::samplers
  uint32_t node = 0;     ///< index into Model::nodes
  ChannelPath path = ChannelPath::kTranslation;
};

/// One clip.
struct Animation {
  std::string name;
  std::vector<Sampler> samplers;
  std::vector<Channel> channels;
  double duration = 0;  ///< the latest keyframe time over all samplers
};

/// A node: local transform (TRS, or a fixed matrix), optional mesh and skin.
struct Node {
  std::string name;
  int32_t parent = -1;
  std::vector<uint32_t> children;
  Vec3 translation;
  Quat rotation;
  Vec3 scale{1, 1, 1};
  std::optional<Mat4> matrix;  ///< when set, replaces TRS (such nodes are never animated)
  int32_t mesh = -1;
  int32_t skin = -1;
  std::vector<float> weights;  ///< overrides the mesh's default morph weights when not empty
};

/// A skin: joint nodes and their inverse bind matrices.
struct Skin {
  std::string name;
  std::vector<uint32_t> joints;
  std::vector<Mat4> inverse_bind;  ///< one per joint (identity when the file has none)
};

/// A triangle mesh: every triangle primitive of a glTF mesh concatenated, strips
/// and fans converted to lists. Triangle i of the mesh is triangle i of `indices`.
struct Mesh {
  std::string name;
  std::vector<float> positions;   ///< xyz per vertex, the mesh's own space
  std::vector<uint32_t> indices;  ///< 3 per triangle
  /// Morph targets: xyz position displacements per vertex, one vector per target.
  std::vector<std::vector<float>> targets;
  std::vector<float> default_weights;  ///< mesh.weights, one per target (zeros when absent)
  /// Skin influences per vertex: 4 per JOINTS_n/WEIGHTS_n set (0 when unskinned);
  /// a primitive with fewer sets than the mesh's most has zero weights in the rest.
  uint32_t influences = 0;
  std::vector<uint16_t> joints;  ///< vertex * influences + k: index into the skin's joints
  std::vector<float> weights;    ///< vertex * influences + k
  uint32_t vertex_count() const { return static_cast<uint32_t>(positions.size() / 3); }
  uint32_t triangle_count() const { return static_cast<uint32_t>(indices.size() / 3); }
};

/// A node of the displayed scene that draws a mesh: one engine mesh per instance.
struct Instance {
  uint32_t node = 0;
  uint32_t mesh = 0;
};

/// Everything the animator needs.
struct Model {
  std::vector<Node> nodes;
  std::vector<Mesh> meshes;
  std::vector<Skin> skins;
  std::vector<Animation> animations;
  std::vector<uint32_t> roots;        ///< root nodes of the displayed scene
  std::vector<Instance> instances;    ///< mesh nodes reachable from roots, depth first
  std::vector<std::string> warnings;  ///< what was skipped while loading (points, lines...)
  uint64_t triangle_count() const;
};

/// Index of the animation named `name`, or of the animation whose decimal index
/// `name` is; throws pathkd::Error (kInvalidArgument) listing the clips otherwise.
uint32_t find_animation(const Model& model, const std::string& name);

/// Checks the model's cross references (nodes, meshes, skins, channels, sizes)
/// and fills Node::parent, Model::instances and each animation's duration.
/// Throws pathkd::Error naming the first bad element. The glTF loader and the
/// procedural builder both finish with it.
void finalize_model(Model& model);

}  // namespace pathkd::anim

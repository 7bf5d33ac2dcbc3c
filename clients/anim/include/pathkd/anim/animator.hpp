// Evaluates one animation clip of a Model at a time: node TRS channels, the
// node hierarchy, morph weights and skins (glTF 2.0 sections 3.7.3 "Skins",
// 3.7.2.2 "Morph Targets", 3.11 "Animations"), into one engine mesh per
// mesh instance.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "pathkd/anim/model.hpp"

namespace pathkd::anim {

/// Axis-aligned box.
struct Bounds {
  Vec3 lo{1e300, 1e300, 1e300};
  Vec3 hi{-1e300, -1e300, -1e300};
  bool empty() const { return lo.x > hi.x; }
  void add(const Vec3& p);
};

/// The state of a model at one time of one clip. An instance whose mesh has no
/// skin and whose morph weights the clip does not animate is rigid: its
/// vertices never change and only its transform moves. A rigid instance whose
/// node and ancestors the clip does not move either is static (Motion::kStatic):
/// nothing of it ever changes. A moving instance whose node transform may flatten
/// it onto a plane (a scale reaching zero on one axis) is deformed instead: the
/// server traces rigid meshes in their own space, which such a transform cannot
/// carry rays into. Every other instance is deformed: its positions are
/// recomputed in world space each evaluate().
class Animator {
 public:
  /// `animation` indexes model.animations; nullopt holds the rest pose. The
  /// model must outlive the animator.
  Animator(const Model& model, std::optional<uint32_t> animation);

  /// The clip's length in seconds (0 without a clip).
  double duration() const;
  /// Evaluates the clip at `time` seconds (keyframes clamp outside the clip; the
  /// caller loops if it wants to).
  void evaluate(double time);

  size_t instance_count() const { return instances_.size(); }
  /// True when instance `i` only ever moves rigidly (its motion is kRigid or kStatic).
  bool rigid(size_t i) const { return instances_[i].rigid; }
  /// How instance `i` changes over the clip: kDeforming (skinned, or morph weights
  /// animated: send its positions each frame), kRigid (send its transform each frame) or
  /// kStatic (never changes: send nothing; the server refuses updates of it).
  pathkd::Motion motion(size_t i) const { return instances_[i].motion; }
  /// Rigid: the mesh's own positions (constant). Deformed: world-space
  /// positions at the last evaluate().
  std::span<const float> positions(size_t i) const { return instances_[i].positions; }
  /// Rigid: the node's world transform at the last evaluate(). Deformed: identity.
  const pathkd::Transform& transform(size_t i) const { return instances_[i].transform; }
  /// Triangle indices of instance `i`.
  std::span<const uint32_t> indices(size_t i) const;
  /// Morph weights of instance `i` at the last evaluate().
  std::span<const double> morph_weights(size_t i) const { return instances_[i].weights; }
  /// World matrix of every node at the last evaluate().
  const std::vector<Mat4>& world_matrices() const { return world_; }
  /// The current state as engine meshes (positions, indices, transform, and motion(i) as
  /// each mesh's motion). With `instances`, a rigid or static instance that draws the same
  /// mesh with the same morph weights as an earlier rigid or static one becomes an instance
  /// of it (instance_of, no positions or indices of its own): for servers that take
  /// instances (Limits.max_instances_per_scene > 0). Either way mesh i is instance i.
  std::vector<pathkd::MeshData> mesh_data(bool instances = false) const;
  /// World-space bounds of every instance at the last evaluate().
  Bounds bounds() const;

 private:
  struct InstanceState {
    uint32_t node = 0;
    uint32_t mesh = 0;
    int32_t skin = -1;  ///< -1: not skinned
    bool rigid = true;
    pathkd::Motion motion = pathkd::Motion::kRigid;
    bool placeable = true;  ///< its world transform never flattens it onto a plane
    bool weights_animated = false;
    std::vector<double> weights;
    std::vector<float> positions;
    pathkd::Transform transform = pathkd::kIdentityTransform;
  };
  void deform(InstanceState& inst);

  const Model& model_;
  const Animation* animation_ = nullptr;
  std::vector<uint32_t> order_;  ///< nodes, parents before children
  std::vector<Vec3> translation_, scale_;
  std::vector<Quat> rotation_;
  std::vector<std::vector<double>> node_weights_;  ///< animated morph weights per node
  std::vector<Mat4> world_;
  std::vector<InstanceState> instances_;
  std::vector<double> scratch_;
  std::vector<float> joint_matrices_;  ///< 12 floats (row-major 3x4) per joint
  std::vector<float> morphed_;
};

}  // namespace pathkd::anim

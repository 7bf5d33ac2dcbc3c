// Test oracle: evaluates glTF animation straight from a tinygltf model, written
// apart from pathkd_anim (its own accessor reading, row-major matrices, node
// recursion, textbook slerp) so that the two can be compared.
#pragma once

#include <tiny_gltf.h>

#include <array>
#include <string>
#include <vector>

namespace pathkd::test {

/// Row-major 4x4.
using RefMat = std::array<double, 16>;

class ReferenceEvaluator {
 public:
  /// Loads the file with tinygltf; throws std::runtime_error on failure.
  explicit ReferenceEvaluator(const std::string& path);

  /// World matrix of `node` at time t of `animation` (-1: rest pose).
  RefMat world(int node, int animation, double t) const;
  /// The channel's sampled value at time t (components per element of the output).
  std::vector<double> channel_value(int animation, int channel, double t) const;
  /// Morph weights of `node` at time t.
  std::vector<double> weights(int node, int animation, double t) const;
  /// World positions of the triangle primitives of mesh node `node`, in
  /// primitive order: morphed, then skinned (or moved by the node's world matrix).
  std::vector<double> positions(int node, int animation, double t) const;
  /// The first node of the default scene, depth first, that has a mesh.
  int first_mesh_node() const;

  tinygltf::Model model;

 private:
  std::vector<double> read(int accessor) const;
  RefMat local(int node, int animation, double t) const;
  std::vector<int> parent_;
};

}  // namespace pathkd::test

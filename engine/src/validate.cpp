// Validation at the engine's edge: everything a kernel trusts is checked here,
// before any device work, and the first offending element is named.
#include <cmath>
#include <string>

#include "pathkd/engine.hpp"
#include "validate.hpp"

namespace pathkd {

namespace {
const char* const kAxisNames[3] = {"x", "y", "z"};
}

void validate_positions(std::span<const float> positions, uint32_t mesh_index) {
  if (positions.size() % 3 != 0) {
    throw Error(ErrorCode::kInvalidArgument,
                "mesh " + std::to_string(mesh_index) + ": position count " +
                    std::to_string(positions.size()) + " is not a multiple of 3");
  }
  if (positions.size() / 3 > kMaxVertices) {
    throw Error(ErrorCode::kLimitExceeded,
                "mesh " + std::to_string(mesh_index) + ": " + std::to_string(positions.size() / 3) +
                    " vertices exceed the limit of " + std::to_string(kMaxVertices));
  }
  // One branch-free pass finds whether anything is wrong (NaN, an infinity
  // or a coordinate out of range all fail |x| <= kMaxCoordinate), so the
  // compiler vectorizes it: positions arrive every frame. Only a bad array
  // is walked again, for the first bad coordinate's message.
  bool all_in_range = true;
  for (const float x : positions) all_in_range &= std::fabs(x) <= kMaxCoordinate;
  if (all_in_range) return;
  for (size_t i = 0; i < positions.size(); ++i) {
    if (!std::isfinite(positions[i])) {
      throw Error(ErrorCode::kInvalidArgument,
                  "mesh " + std::to_string(mesh_index) + ": vertex " + std::to_string(i / 3) +
                      " coordinate " + kAxisNames[i % 3] + " is " +
                      (std::isnan(positions[i]) ? "NaN" : "infinite"),
                  int64_t(i / 3));
    }
    if (std::fabs(positions[i]) > kMaxCoordinate) {
      throw Error(ErrorCode::kInvalidArgument,
                  "mesh " + std::to_string(mesh_index) + ": vertex " + std::to_string(i / 3) +
                      " coordinate " + kAxisNames[i % 3] + " is " + std::to_string(positions[i]) +
                      ", beyond the supported range of +-1e18",
                  int64_t(i / 3));
    }
  }
}

void validate_motion(Motion motion, uint32_t mesh_index) {
  if (motion != Motion::kDeforming && motion != Motion::kRigid && motion != Motion::kStatic) {
    throw Error(ErrorCode::kInvalidArgument,
                "mesh " + std::to_string(mesh_index) + ": motion " + std::to_string(int(motion)) +
                    " is unknown (0 deforming, 1 rigid, 2 static)",
                mesh_index);
  }
}

void validate_transform(const Transform& transform, uint32_t mesh_index) {
  for (size_t i = 0; i < transform.size(); ++i) {
    if (!std::isfinite(transform[i])) {
      throw Error(ErrorCode::kInvalidArgument,
                  "mesh " + std::to_string(mesh_index) + ": transform element " +
                      std::to_string(i) + " is not finite",
                  int64_t(i));
    }
  }
}

void validate_mesh(const MeshView& mesh, uint32_t mesh_index) {
  validate_positions(mesh.positions, mesh_index);
  validate_transform(mesh.transform, mesh_index);
  if (mesh.indices.size() % 3 != 0) {
    throw Error(ErrorCode::kInvalidArgument,
                "mesh " + std::to_string(mesh_index) + ": index count " +
                    std::to_string(mesh.indices.size()) + " is not a multiple of 3");
  }
  if (mesh.indices.size() / 3 > kMaxTriangles) {
    throw Error(ErrorCode::kLimitExceeded, "mesh " + std::to_string(mesh_index) + ": " +
                                               std::to_string(mesh.indices.size() / 3) +
                                               " triangles exceed the limit of " +
                                               std::to_string(kMaxTriangles));
  }
  const uint64_t vertex_count = mesh.positions.size() / 3;
  for (size_t i = 0; i < mesh.indices.size(); ++i) {
    if (mesh.indices[i] >= vertex_count) {
      throw Error(ErrorCode::kInvalidArgument,
                  "mesh " + std::to_string(mesh_index) + ": index " + std::to_string(i) +
                      " (triangle " + std::to_string(i / 3) + ") is " +
                      std::to_string(mesh.indices[i]) + ", but the mesh has " +
                      std::to_string(vertex_count) + " vertices",
                  int64_t(i));
    }
  }
}

}  // namespace pathkd

// What an UpdateFrame may change of each mesh of a scene, recorded at CreateScene
// from the wire (so that the connection checks an update without touching the
// engine scene, which only build tasks may).
#pragma once

#include <cstdint>

#include "pathkd/types.hpp"

namespace pathkd::server {

/// One mesh's vertex count, motion and instance source.
struct MeshRules {
  uint32_t vertices = 0;               ///< vertex count (0 for an instance)
  Motion motion = Motion::kDeforming;  ///< positions only for kDeforming; transforms not kStatic
  int32_t instance_of = kNotInstance;  ///< an instance never takes positions
  /// Traced in its own space (rigid, an instance, or the geometry of one): a transform that
  /// flattens it onto a plane is refused (the engine's rule, engine/README.md).
  bool placed = false;
};

}  // namespace pathkd::server

// An animated scene made in code (no files): pathkd-replay's default job.
#pragma once

#include <cstdint>

#include "pathkd/anim/model.hpp"

namespace pathkd::anim {

/// Shape of the procedural scene.
struct ProceduralConfig {
  /// Quads per side of the ribbon: 2 * grid^2 triangles (160: 51,200).
  uint32_t grid = 160;
  /// Joints along the ribbon's length; each twists further than its parent.
  uint32_t joints = 9;
  /// Largest twist of one joint relative to its parent, in degrees.
  double twist_deg = 25;
  /// Ring and tube segments of the rigid torus (2 * ring * tube triangles).
  uint32_t torus_ring = 48;
  uint32_t torus_tube = 24;
  /// Clip length in seconds.
  double duration = 4;
};

/// A 4 x 2 ribbon in the z = 0 plane, skinned to a chain of joints along x that
/// twist about x (LINEAR rotation keys), with one morph target, a travelling
/// wave in z, whose weight follows a CUBICSPLINE curve; and a torus that orbits
/// it rigidly (LINEAR rotations of two nodes, STEP scale). One clip, "twist".
/// Instance 0 is the ribbon (deformed), instance 1 the torus (rigid).
Model make_procedural_model(const ProceduralConfig& config = {});

}  // namespace pathkd::anim

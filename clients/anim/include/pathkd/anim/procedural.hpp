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
  /// Quads per side of the static ground under everything (2 * ground_grid^2 triangles;
  /// 0: no ground).
  uint32_t ground_grid = 32;
  /// Rigid props (boxes) circling on the ground, moved by their node transforms.
  uint32_t props = 3;
  /// Quads per side of each box face (12 * prop_grid^2 triangles per prop).
  uint32_t prop_grid = 4;
  /// Clip length in seconds.
  double duration = 4;
};

/// A 4 x 2 ribbon in the z = 0 plane, skinned to a chain of joints along x that
/// twist about x (LINEAR rotation keys), with one morph target, a travelling
/// wave in z, whose weight follows a CUBICSPLINE curve; a torus that orbits
/// it rigidly (LINEAR rotations of two nodes, STEP scale); a 7.2 x 7.2 ground in
/// the y = -1.6 plane that nothing moves; and boxes that circle on the ground
/// around the ribbon (LINEAR translation and rotation keys), one mesh drawn by
/// every prop node. One clip, "twist". Instance 0 is the ribbon (deforming),
/// instance 1 the torus (rigid), then the ground (static) and the props (rigid):
/// a scene of all three motions.
Model make_procedural_model(const ProceduralConfig& config = {});

}  // namespace pathkd::anim

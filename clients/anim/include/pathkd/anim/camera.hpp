// Ray batches for a frame: a pinhole camera's primary rays and random rays
// through a scene's bounds. Used by pathkd-replay and pathkd-render.
#pragma once

#include <cstdint>
#include <vector>

#include "pathkd/anim/animator.hpp"

namespace pathkd::anim {

/// A pinhole camera.
struct Camera {
  Vec3 eye;
  Vec3 target;
  Vec3 up{0, 1, 0};
  double vertical_fov_deg = 40;  ///< full vertical opening angle
};

/// A camera looking at the center of `bounds` from `direction` (need not be
/// unit), far enough that the whole box fits the view.
Camera frame_bounds(const Bounds& bounds, const Vec3& direction = {0.4, 0.3, 1.0},
                    double vertical_fov_deg = 40);

/// One ray per pixel center, row 0 at the top, row-major; unit directions,
/// tmin 0, tmax +inf.
std::vector<pathkd::Ray> primary_rays(const Camera& camera, uint32_t width, uint32_t height);

/// `count` rays with origins uniform in `bounds` (grown by 10%) and directions
/// uniform on the sphere, from a fixed seed (same seed, same rays).
std::vector<pathkd::Ray> random_rays(const Bounds& bounds, uint32_t count, uint64_t seed);

}  // namespace pathkd::anim

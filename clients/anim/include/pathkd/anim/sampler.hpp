// Keyframe interpolation exactly as the glTF 2.0 specification defines it
// (section 3.11 "Animations" and appendix C "Interpolation").
#pragma once

#include <span>

#include "pathkd/anim/model.hpp"

namespace pathkd::anim {

/// Writes the sampler's value at time `t` into `out` (sampler.components values).
/// Before the first keyframe the first value holds, after the last the last one.
/// STEP holds a keyframe's value until the next; LINEAR interpolates linearly,
/// and spherically (slerp) when `path` is kRotation; CUBICSPLINE evaluates the
/// Hermite spline with tangents scaled by the keyframe interval. Rotations are
/// normalized after LINEAR and CUBICSPLINE.
void sample(const Sampler& sampler, ChannelPath path, double t, std::span<double> out);

}  // namespace pathkd::anim

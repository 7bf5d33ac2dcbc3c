// Checks shared by Scene's constructor and setters (validate_mesh is public).
#pragma once

#include <cstdint>
#include <span>

#include "pathkd/engine.hpp"

namespace pathkd {

/// Throws unless positions are finite and a whole number of vertices.
void validate_positions(std::span<const float> positions, uint32_t mesh_index);
/// Throws unless `motion` is one of Motion's values.
void validate_motion(Motion motion, uint32_t mesh_index);
/// Throws unless every element is finite.
void validate_transform(const Transform& transform, uint32_t mesh_index);

}  // namespace pathkd

// Hits -> RGB pixels: by surface normal or by depth.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "pathkd/types.hpp"

namespace pathkd::render {

/// How a pixel's color follows from its hit.
enum class Shade { kNormal, kDepth };

/// The triangles hit rays refer to: per mesh, world-space positions (the
/// mesh's transform applied) and indices.
struct ShadingScene {
  std::vector<std::vector<float>> positions;
  std::vector<std::span<const uint32_t>> indices;
};

/// RGB8 pixels, one per ray (rays in row-major image order). kNormal: the
/// geometric normal turned toward the viewer, mapped to 0.5 + 0.5 n, dimmed by
/// the angle to the ray; kDepth: nearest hit white, farthest dark. Misses are
/// dark gray.
std::vector<uint8_t> shade(const ShadingScene& scene, std::span<const Ray> rays,
                           std::span<const Hit> hits, Shade mode);

}  // namespace pathkd::render

// Triangle list from a glTF primitive's vertex order (glTF 2.0 section 3.7.2.1,
// "Topology types").
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace pathkd::anim {

/// glTF primitive.mode values for triangles.
inline constexpr int kModeTriangles = 4;
inline constexpr int kModeTriangleStrip = 5;
inline constexpr int kModeTriangleFan = 6;

/// Appends the triangles of `order` (vertex indices in primitive order) to `out`,
/// each index plus `base`. Strips: triangle i is (i, i + 1 + i % 2, i + 2 - i % 2),
/// which keeps every triangle's winding; fans: (i + 1, i + 2, 0). Returns false if
/// a TRIANGLES primitive's count is not a multiple of 3 (nothing is appended).
bool append_triangles(int mode, std::span<const uint32_t> order, uint32_t base,
                      std::vector<uint32_t>& out);

}  // namespace pathkd::anim

// Host mirrors of the structs in kernels/common.h.cl. Layouts must match
// byte for byte; the static_asserts pin the sizes the kernels assume.
#pragma once

#include <cstdint>

namespace pathkd::detail {

struct DeviceGrid {
  float origin[4];
  float cell[4];
  float inv_cell[4];
  float bounds_lo[4];
  float bounds_hi[4];
  uint32_t bits[4];
  uint32_t code_bits;
  uint32_t id_bits;
  uint32_t pad0;
  uint32_t pad1;
  uint8_t axis_of_bit[64];
  uint8_t level_of_bit[64];
};
static_assert(sizeof(DeviceGrid) == 5 * 16 + 16 + 16 + 128);

struct DeviceNode {
  float plane;
  uint32_t axis_left;  // axis << 30 | left child reference
  uint32_t right;      // right child reference
};
static_assert(sizeof(DeviceNode) == 12);

// Keys per work-item of morton_keys (kernels/morton.cl).
inline constexpr uint32_t kMortonChunk = 8;

// Keys (or runs) per work-item of bvh_runs, compact_tree and sorted_ranks (kernels/tree.cl).
inline constexpr uint32_t kRunChunk = 8;

// Triangles per work-item of scatter_triangles (kernels/tree.cl).
inline constexpr uint32_t kScatterChunk = 8;

// Leaves per work-item of tree_regions (kernels/regions.cl).
inline constexpr uint32_t kRegionBlock = 32;

// A 4-wide BVH node (kernels/common.h.cl, Bvh4Node): the children's boxes as
// structure of arrays, then their references.
struct DeviceBvh4Node {
  float lo_x[4], lo_y[4], lo_z[4];
  float hi_x[4], hi_y[4], hi_z[4];
  uint32_t child[4];
};
static_assert(sizeof(DeviceBvh4Node) == 112);

// Header words (kernels/common.h.cl).
enum HeaderWord : uint32_t {
  kHeaderLeaves = 0,
  kHeaderRoot = 1,
  kHeaderWideNodes = 2,
  kHeaderOversized = 3,
  kHeaderMaxDepth = 4,
  kHeaderNodes = 5,
  kHeaderLeafCount = 6,
  kHeaderLongRun = 7,
  kHeaderSubCodes = 8,
  kHeaderMaybeLongRuns = 9,
  kHeaderWords = 11,
};

// Words per hit written by trace_rays: t, prim, u, v, mesh.
inline constexpr uint32_t kHitWords = 5;

}  // namespace pathkd::detail

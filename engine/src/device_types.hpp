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

// Work-items of morton_tables, one per lookup table (kernels/morton.cl): 3 * 8 extract
// tables, then 3 * 3 deposit tables.
inline constexpr uint32_t kMortonTables = 3 * 8 + 3 * 3;

// Keys per work-item of morton_keys (kernels/morton.cl).
inline constexpr uint32_t kMortonChunk = 8;

// Keys (or runs) per work-item of bvh_triangle_splits, compact_tree and sorted_ranks
// (kernels/tree.cl).
inline constexpr uint32_t kRunChunk = 8;

// The largest leaf whose leaves are found before the links (kernels/tree.cl, reach_left):
// a build with larger leaves climbs from every run, as the search would cost more.
inline constexpr uint32_t kLeafSearch = 32;

// Triangles per work-item of scatter_triangles (kernels/tree.cl).
inline constexpr uint32_t kScatterChunk = 8;

// Leaves per work-item of bvh_boxes and bvh_refit (kernels/bvh.cl).
inline constexpr uint32_t kBoxChunk = 32;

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

// Words of a build's header (a device buffer of uints). The kernels get
// these and the work shapes above as #defines from the same values
// (host_constants, cl_programs.cpp).
enum HeaderWord : uint32_t {
  kHeaderLeaves = 0,     // distinct Morton codes = leaves
  kHeaderRoot = 1,       // child reference of the root
  kHeaderWideNodes = 2,  // 4-wide BVH nodes
  kHeaderOversized = 3,  // triangles on the always-tested list
  kHeaderMaxDepth = 4,   // internal nodes on the deepest leaf path
  kHeaderNodes = 5,      // split nodes in use (the rest were collapsed)
  kHeaderLeafCount = 6,  // leaves in use
  kHeaderLongRun = 7,    // a run of equal sorted top bits too long to order alone (sort_buckets)
  kHeaderSubCodes = 8,   // some run of equal codes got sub codes (mark_long_runs, tree.cl)
  kHeaderMaybeLongRuns = 9,  // sort_buckets met a run longer than a leaf
  kHeaderWords = 11,
};

// Words per hit written by trace_rays: t, prim, u, v, mesh.
inline constexpr uint32_t kHitWords = 5;

}  // namespace pathkd::detail

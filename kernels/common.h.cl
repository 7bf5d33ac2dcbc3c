// Types and helpers shared by every pathkd program. The host prepends this file
// to each kernel file before building it (engine/src/cl_programs.cpp); the
// layouts here are mirrored in engine/src/device_types.hpp.

#define kNoChild 0xFFFFFFFFu
#define kOversized 0xFFFFFFFFu
// Traversal stack entries. A path from the root consumes one distinct Morton
// bit per internal node (the highest differing bits strictly decrease), so
// the depth is at most the 63 code bits and 64 entries can never overflow.
#define kStackSize 64

// Header words of a build (device buffer of uints).
#define kHeaderLeaves 0     // distinct Morton codes = leaves
#define kHeaderRoot 1       // child reference of the root
#define kHeaderOversized 3  // triangles on the always-tested list
#define kHeaderMaxDepth 4   // internal nodes on the deepest leaf path
#define kHeaderNodes 5      // split nodes in use (the rest were collapsed)
#define kHeaderLeafCount 6  // leaves in use
#define kHeaderWords 8

// The Morton grid (see engine/include/pathkd/tree_view.hpp, GridView).
typedef struct {
  float origin[4];
  float cell[4];
  float inv_cell[4];
  float bounds_lo[4];  // root region: bounds of all triangle vertices
  float bounds_hi[4];
  uint bits[4];
  uint code_bits;
  uint id_bits;
  uint pad0;
  uint pad1;
  uchar axis_of_bit[64];  // 3 marks an unused bit
  uchar level_of_bit[64];
} Grid;

// A split node: plane position, and two child references (index << 1 | leaf).
// The left word carries the node's own axis in its top two bits; each child
// writes its parent's word, so the child computes that axis (tree.cl).
typedef struct {
  float plane;
  uint axis_left;
  uint right;
} KdNode;

inline uint node_axis(KdNode n) { return n.axis_left >> 30; }
inline uint node_left(KdNode n) { return n.axis_left & 0x3FFFFFFFu; }
inline bool ref_is_leaf(uint ref) { return (ref & 1u) != 0; }
inline uint ref_index(uint ref) { return ref >> 1; }

inline float3 load_vertex(__global const float* v, uint i) { return vload3(i, v); }

// Sorted triangle r's vertices: 9 floats at tris[9 r].
inline void load_triangle(__global const float* tris, uint r, float3* a, float3* b, float3* c) {
  *a = vload3(3 * r + 0, tris);
  *b = vload3(3 * r + 1, tris);
  *c = vload3(3 * r + 2, tris);
}

inline float get_axis(float3 v, uint a) { return a == 0 ? v.x : (a == 1 ? v.y : v.z); }

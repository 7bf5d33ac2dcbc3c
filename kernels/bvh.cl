// The BVH from the same construction (the paper's closing remark): the
// binary radix tree of the kd build (Morton keys, sort, path compression,
// collapsed small subtrees), with each leaf holding exactly its own runs of
// triangles and each node the box of everything below it. No triangle
// straddles anything, so there are no references to place.
//
// Boxes go bottom up in one pass (Karras 2012, Apetrei 2014): a work-item per
// leaf climbs; at each node the first child to arrive stops, the second, which
// then knows both children are done, writes the node's box and climbs on.
// The binary tree is then collapsed into 4-wide nodes whose children's boxes
// sit side by side (structure of arrays), so a ray tests four at once.

#define kEmptyChild 0xFFFFFFFFu

// Parent of every node (node_parent) and leaf (leaf_parent), from the
// compact tree: one work-item per node writes its children's entries.
__kernel void bvh_parents(__global const KdNode* nodes, __global const uint* header,
                          __global uint* node_parent, __global uint* leaf_parent,
                          __global uint* visits) {
  uint k = get_global_id(0);
  uint node_count = header[kHeaderNodes];
  if (k == 0) {
    uint root = header[kHeaderRoot];
    if (ref_is_leaf(root)) {
      leaf_parent[ref_index(root)] = kNoParent;
    } else {
      node_parent[ref_index(root)] = kNoParent;
    }
  }
  if (k >= node_count) return;
  KdNode node = nodes[k];
  uint c[2] = {node_left(node), node_right(node)};
  for (uint i = 0; i < 2; ++i) {
    if (ref_is_leaf(c[i])) {
      leaf_parent[ref_index(c[i])] = k;
    } else {
      node_parent[ref_index(c[i])] = k;
    }
  }
  visits[k] = 0u;
}

inline void store_box(__global float* boxes, uint i, float3 lo, float3 hi) {
  vstore3(lo, 2 * i, boxes);
  vstore3(hi, 2 * i + 1, boxes);
}

// From a leaf whose box is stored, up the tree: at each node the first child
// to arrive stops, the second writes the node's box and climbs on.
inline void boxes_up(uint leaf, __global const KdNode* nodes, __global const uint* node_parent,
                     __global const uint* leaf_parent, __global uint* visits,
                     __global const float* leaf_boxes, __global float* node_boxes) {
  uint node = leaf_parent[leaf];
  while (node != kNoParent) {
    if (!second_arrival(visits, node)) return;
    BoxArray leaves = {leaf_boxes, leaf_boxes + 3, 6}, inner = {node_boxes, node_boxes + 3, 6};
    float3 lo, hi;
    children_box(nodes[node], leaves, inner, &lo, &hi);
    store_box(node_boxes, node, lo, hi);
    node = node_parent[node];
  }
}

// One work-item per leaf: the box of its triangles, then up the tree.
__kernel void bvh_boxes(__global const float* tris, __global const uint* leaf_home,
                        __global const KdNode* nodes, __global const uint* node_parent,
                        __global const uint* leaf_parent, __global uint* visits,
                        __global float* leaf_boxes, __global float* node_boxes,
                        __global const uint* header) {
  uint leaf = get_global_id(0);
  if (leaf >= header[kHeaderLeafCount]) return;
  float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
  uint end = leaf_home[leaf + 1];
  for (uint r = leaf_home[leaf]; r < end; ++r) {
    float3 a, b, c;
    load_triangle(tris, r, &a, &b, &c);
    grow_box(&lo, &hi, a);
    grow_box(&lo, &hi, b);
    grow_box(&lo, &hi, c);
  }
  store_box(leaf_boxes, leaf, lo, hi);
  boxes_up(leaf, nodes, node_parent, leaf_parent, visits, leaf_boxes, node_boxes);
}

// A refit climbs the 4-wide tree itself: each leaf and each wide node but
// the root is one child slot of one wide node (leaf_slot, wide_parent_slot:
// node * 4 + child, written by bvh_wide_nodes at the rebuild).
#define kWideFloats 28u  // a Bvh4Node as floats: six float4 box sides, then the children
#define kClimbAhead 4u

inline float min4(float4 v) { return fmin(fmin(v.x, v.y), fmin(v.z, v.w)); }
inline float max4(float4 v) { return fmax(fmax(v.x, v.y), fmax(v.z, v.w)); }

// Stores the box [lo, hi] into child slot `slot` of the wide nodes.
inline void store_slot(__global float* wide, uint slot, float3 lo, float3 hi) {
  __global float* w = wide + kWideFloats * (slot / 4u) + slot % 4u;
  w[0] = lo.x;
  w[4] = lo.y;
  w[8] = lo.z;
  w[12] = hi.x;
  w[16] = hi.y;
  w[20] = hi.z;
}

// From a leaf whose box is [lo, hi], up the wide tree: the box goes into its
// slot; the last of a node's children to arrive writes the node whole (its
// children's references from the rebuild, empty slots as bvh_wide_nodes
// writes them) and takes the union of its children's boxes to the node's own
// slot in its parent. The unions are the binary tree's (min and max are
// exact), so the boxes equal a rebuild's of the same topology.
inline void wide_boxes_up(uint slot, float3 lo, float3 hi, __global const Bvh4Node* rebuilt,
                          __global const uint* wide_parent_slot, __global uint* visits,
                          __global float* wide) {
  while (slot != kNoParent) {
    store_slot(wide, slot, lo, hi);
    uint w = slot / 4u;
    uint4 child = rebuilt[w].child;
    int4 used = child != (uint4)(kEmptyChild);
    uint children = (uint)(-(used.x + used.y + used.z + used.w));
    mem_fence(CLK_GLOBAL_MEM_FENCE);
    if (atomic_inc(&visits[w]) + 1u != children) return;
    mem_fence(CLK_GLOBAL_MEM_FENCE);
    __global float* node = wide + kWideFloats * w;
    float4 sides[6];
    for (uint k = 0; k < 6; ++k) sides[k] = select((float4)(INFINITY), vload4(k, node), used);
    for (uint k = 0; k < 6; ++k) vstore4(sides[k], k, node);
    vstore4(as_float4(child), 6, node);
    float4 m = (float4)(-INFINITY);
    float4 hx = select(m, sides[3], used), hy = select(m, sides[4], used),
           hz = select(m, sides[5], used);
    lo = (float3)(min4(sides[0]), min4(sides[1]), min4(sides[2]));
    hi = (float3)(max4(hx), max4(hy), max4(hz));
    slot = wide_parent_slot[w];
  }
}

// The refit's one pass: a work-item per leaf reads its triangles' vertex ids
// in Morton order (sorted_corners, from the rebuild), writes their new world
// positions into the frame's sorted copy, and takes its box up the wide tree
// (wide_boxes_up) into the frame's wide nodes. Gathering the triangles by id
// instead waited on a scattered load of each triangle's vertex ids (dragon,
// 2 cores: the gather alone took 17-19 ms; the whole refit 13-15 ms, and the
// prefetch below took a quarter off this kernel's samples). Climbing the
// binary tree and collapsing it again (bvh_wide_nodes) took 5.6 of the
// dragon's 13 ms.
__kernel void bvh_refit(__global const uint* sorted_ids, __global const uint* corners,
                        __global const float* local_pos, __global const float* transforms,
                        __global const uint* mesh_tri_first, uint mesh_count,
                        __global const uint* leaf_home, __global const uint* header,
                        __global const uint* leaf_slot, __global const uint* wide_parent_slot,
                        __global const Bvh4Node* rebuilt, __global uint* visits,
                        __global float* tris, __global float* wide) {
  uint leaf = get_global_id(0);
  if (leaf >= header[kHeaderLeafCount]) return;
  // The first node of a climb a few leaves ahead: its children and the
  // lines its boxes go to load while the triangles do (the climb's atomic
  // count otherwise waits for the boxes' stores to miss).
  uint slot = leaf_slot[leaf];
  uint ahead = leaf_slot[min(leaf + kClimbAhead, header[kHeaderLeafCount] - 1)];
  if (ahead != kNoParent) {
    prefetch_line(&rebuilt[ahead / 4u].child);
    __builtin_prefetch(wide + kWideFloats * (ahead / 4u), 1);
    __builtin_prefetch(wide + kWideFloats * (ahead / 4u) + 20, 1);
  }
  float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
  uint end = leaf_home[leaf + 1];
  SceneInput in = {local_pos, 0, transforms, mesh_tri_first, mesh_count};  // no tri_vertices
  // Past this leaf's end the triangles ahead are the next work-items'.
  uint last = leaf_home[header[kHeaderLeafCount]] - 1;
  for (uint r = leaf_home[leaf]; r < end; ++r) {
    prefetch_vertices(local_pos, vload3(min(r + kGatherAhead, last), corners));
    float3 a, b, c;
    load_world_corners(in, sorted_ids[r], vload3(r, corners), &a, &b, &c);
    vstore3(a, 3 * r + 0, tris);
    vstore3(b, 3 * r + 1, tris);
    vstore3(c, 3 * r + 2, tris);
    grow_box(&lo, &hi, a);
    grow_box(&lo, &hi, b);
    grow_box(&lo, &hi, c);
  }
  wide_boxes_up(slot, lo, hi, rebuilt, wide_parent_slot, visits, wide);
}

// Depth parity of every node, top down: a work-item per block of
// kRegionBlock leaves walks the part of the tree above its leaves (as in
// tree_regions) and flags the nodes it owns at even depth. Those become the
// 4-wide nodes; each takes its binary children or, where a child is a node,
// that child's two children.

typedef struct {
  uint ref;
  uint depth;
} DepthEntry;

__kernel void bvh_wide_flags(__global const KdNode* nodes, __global const uint* split_leaf,
                             __global uint* header, __global uint* wide_flag) {
  uint g = get_global_id(0);
  uint leaf_count = header[kHeaderLeafCount];
  uint b0 = g * kRegionBlock;
  if (b0 >= leaf_count) return;
  uint b1 = min(leaf_count, b0 + kRegionBlock);
  DepthEntry stack[kStackSize + 1];
  uint top = 1;
  stack[0].ref = header[kHeaderRoot];
  stack[0].depth = 0;
  uint max_depth = 0;
  while (top > 0) {
    DepthEntry e = stack[--top];
    if (ref_is_leaf(e.ref)) {
      max_depth = max(max_depth, e.depth);
      continue;
    }
    uint index = ref_index(e.ref);
    KdNode node = nodes[index];
    uint s = split_leaf[index];
    if (s >= b0 && s < b1) wide_flag[index] = (e.depth % 2u == 0u) ? 1u : 0u;
    DepthEntry child;
    child.depth = e.depth + 1;
    if (b1 > s) {
      child.ref = node_right(node);
      stack[top++] = child;
    }
    if (b0 < s) {
      child.ref = node_left(node);
      stack[top++] = child;
    }
  }
  // Binary depth; the wide tree is about half as deep.
  atomic_max(&header[kHeaderMaxDepth], max_depth);
}

inline uint wide_ref(uint ref, __global const uint* wide_id) {
  return ref_is_leaf(ref) ? ref : (wide_id[ref_index(ref)] << 1);
}

// One work-item per binary node: a flagged one writes its 4-wide node at
// wide_id (the exclusive scan of the flags, done in place; the flag is read
// back as the difference of consecutive ids).
// With slots != 0 it also writes each child's slot (node * 4 + child) for
// refits: leaf_slot per leaf, wide_parent_slot per wide node.
__kernel void bvh_wide_nodes(__global const KdNode* nodes, __global const uint* wide_id,
                             __global const float* node_boxes, __global const float* leaf_boxes,
                             __global Bvh4Node* wide, __global uint* header, uint slots,
                             __global uint* leaf_slot, __global uint* wide_parent_slot) {
  uint k = get_global_id(0);
  uint node_count = header[kHeaderNodes];
  if (k >= node_count) return;
  uint wide_total = header[kHeaderWideNodes];
  uint next = k + 1 < node_count ? wide_id[k + 1] : wide_total;
  if (next == wide_id[k]) return;
  KdNode n = nodes[k];
  uint refs[4];
  uint count = 0;
  uint c[2] = {node_left(n), node_right(n)};
  for (uint i = 0; i < 2; ++i) {
    if (ref_is_leaf(c[i])) {
      refs[count++] = c[i];
    } else {
      KdNode g = nodes[ref_index(c[i])];
      refs[count++] = node_left(g);
      refs[count++] = node_right(g);
    }
  }
  float lo[3][4], hi[3][4];
  uint child[4];
  for (uint i = 0; i < 4; ++i) {
    if (i < count) {
      __global const float* src = ref_is_leaf(refs[i]) ? leaf_boxes : node_boxes;
      uint j = ref_index(refs[i]);
      float3 l = vload3(2 * j, src), h = vload3(2 * j + 1, src);
      lo[0][i] = l.x;
      lo[1][i] = l.y;
      lo[2][i] = l.z;
      hi[0][i] = h.x;
      hi[1][i] = h.y;
      hi[2][i] = h.z;
      child[i] = wide_ref(refs[i], wide_id);
      if (slots) {
        uint slot = 4u * wide_id[k] + i;
        if (ref_is_leaf(refs[i])) {
          leaf_slot[j] = slot;
        } else {
          wide_parent_slot[wide_id[j]] = slot;
        }
      }
    } else {
      // An empty slot: a box no ray enters (+inf on every side).
      for (uint a = 0; a < 3; ++a) {
        lo[a][i] = INFINITY;
        hi[a][i] = INFINITY;
      }
      child[i] = kEmptyChild;
    }
  }
  Bvh4Node w;
  w.lo_x = (float4)(lo[0][0], lo[0][1], lo[0][2], lo[0][3]);
  w.lo_y = (float4)(lo[1][0], lo[1][1], lo[1][2], lo[1][3]);
  w.lo_z = (float4)(lo[2][0], lo[2][1], lo[2][2], lo[2][3]);
  w.hi_x = (float4)(hi[0][0], hi[0][1], hi[0][2], hi[0][3]);
  w.hi_y = (float4)(hi[1][0], hi[1][1], hi[1][2], hi[1][3]);
  w.hi_z = (float4)(hi[2][0], hi[2][1], hi[2][2], hi[2][3]);
  w.child = (uint4)(child[0], child[1], child[2], child[3]);
  wide[wide_id[k]] = w;
}

// The root's reference in the wide tree (one work-item, after bvh_wide_nodes):
// the binary root is at depth 0, so it is flagged. With slots != 0, the root
// (a wide node, or the one leaf of a tree of one leaf) is in no slot.
__kernel void bvh_wide_root(__global const uint* wide_id, __global uint* header, uint slots,
                            __global uint* leaf_slot, __global uint* wide_parent_slot) {
  uint root = header[kHeaderRoot];
  if (slots) {
    if (ref_is_leaf(root)) {
      leaf_slot[ref_index(root)] = kNoParent;
    } else {
      wide_parent_slot[wide_id[ref_index(root)]] = kNoParent;
    }
  }
  header[kHeaderRoot] = wide_ref(root, wide_id);
}

// Per block of wide nodes, the sum of the surface areas of their children's
// boxes (every leaf's and every wide node's but the root's; the refit policy
// compares it with the last rebuild's). partials[g].
__kernel void bvh_area_partial(__global const Bvh4Node* wide, uint count, uint chunk, uint blocks,
                               __global float* partials) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(count, begin + chunk);
  float4 sum = (float4)(0.0f);
  for (uint i = begin; i < end; ++i) {
    Bvh4Node w = wide[i];
    float4 ex = w.hi_x - w.lo_x, ey = w.hi_y - w.lo_y, ez = w.hi_z - w.lo_z;
    float4 area = 2.0f * (ex * ey + ey * ez + ez * ex);
    sum += select(area, (float4)(0.0f), w.child == (uint4)(kEmptyChild));
  }
  partials[g] = (sum.x + sum.y) + (sum.z + sum.w);
}

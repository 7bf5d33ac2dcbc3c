// The BVH from the same construction (the paper's closing remark): the
// binary radix tree of the kd build (Morton keys, sort, path compression,
// collapsed small subtrees), with each leaf holding exactly its own runs of
// triangles and each node the box of everything below it. No triangle
// straddles anything, so there are no references to place.
//
// The binary tree is collapsed into 4-wide nodes whose children's boxes sit
// side by side (structure of arrays), so a ray tests four at once: first
// their topology (bvh_wide_flags, bvh_wide_nodes), then the boxes, bottom up
// in one pass over the wide tree (Karras 2012, Apetrei 2014, on 4-wide
// nodes): each leaf's box climbs (a work-item per kBoxChunk leaves); at each
// node the last child to arrive, which then knows all its children are done,
// writes the node and climbs on.
// A refit runs the same climb on the rebuild's topology.

#define kEmptyChild 0xFFFFFFFFu

// The climb's map: each leaf and each wide node but the root is one child
// slot of one wide node (leaf_slot, wide_parent_slot: node * 4 + child,
// written by bvh_wide_nodes).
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

inline uint used_children(uint4 child) {
  int4 used = child != (uint4)(kEmptyChild);
  return (uint)(-(used.x + used.y + used.z + used.w));
}

// From wide node w, whose children's boxes are all in its slots, up the wide
// tree: the node is written whole (its children's references from `rebuilt`,
// empty slots as a box no ray enters), the union of its children's boxes goes
// to its slot in its parent, and the last of the parent's children to arrive
// goes on. min and max are exact, so a refit of unchanged positions gives the
// rebuild's boxes bit for bit. The node's children's summed surface area goes
// to areas[node] (the refit policy's measure, bvh_area_partial): computed
// here from the sides in registers, it spares the policy a second pass over
// the nodes.
inline void climb_from(uint w, __global const Bvh4Node* rebuilt,
                       __global const uint* wide_parent_slot, __global uint* visits,
                       __global float* wide, __global float* areas) {
  for (;;) {
    uint4 child = rebuilt[w].child;
    int4 used = child != (uint4)(kEmptyChild);
    __global float* node = wide + kWideFloats * w;
    float4 sides[6];
    for (uint k = 0; k < 6; ++k) sides[k] = select((float4)(INFINITY), vload4(k, node), used);
    for (uint k = 0; k < 6; ++k) vstore4(sides[k], k, node);
    vstore4(as_float4(child), 6, node);
    float4 m = (float4)(-INFINITY);
    float4 hx = select(m, sides[3], used), hy = select(m, sides[4], used),
           hz = select(m, sides[5], used);
    float3 lo = (float3)(min4(sides[0]), min4(sides[1]), min4(sides[2]));
    float3 hi = (float3)(max4(hx), max4(hy), max4(hz));
    float4 ex = sides[3] - sides[0], ey = sides[4] - sides[1], ez = sides[5] - sides[2];
    float4 area = select((float4)(0.0f), 2.0f * (ex * ey + ey * ez + ez * ex), used);
    areas[w] = (area.x + area.y) + (area.z + area.w);
    uint slot = wide_parent_slot[w];
    if (slot == kNoParent) return;
    store_slot(wide, slot, lo, hi);
    w = slot / 4u;
    if (!last_arrival(visits, w, used_children(rebuilt[w].child))) return;
  }
}

// The leaves of a work-item's chunk (consecutive in Morton order) arrive at
// their nodes in runs: consecutive leaves of one node put their boxes in its
// slots and then count their arrivals with one atomic add. Siblings are
// often neighbours, and each atomic waited for the stores before it (the
// leaf's box; in a refit, its triangles) to leave the store buffer: dragon
// refits took 5.0-5.3 ms with chunks of 32 leaves against 5.6-5.8 with a
// work-item and an atomic per leaf (chunks of 8 and 16: in between).
typedef struct {
  uint node;   // the run's node (kNoParent before the first leaf)
  uint count;  // leaves of the run so far
} ArrivalRun;

// Ends the run: its arrivals counted; the last of the node's children to
// arrive climbs on from it.
inline void end_run(ArrivalRun* run, __global const Bvh4Node* rebuilt,
                    __global const uint* wide_parent_slot, __global uint* visits,
                    __global float* wide, __global float* areas) {
  if (run->count > 0 &&
      last_arrivals(visits, run->node, run->count, used_children(rebuilt[run->node].child))) {
    climb_from(run->node, rebuilt, wide_parent_slot, visits, wide, areas);
  }
  run->count = 0;
}

// The leaf in `slot` (kNoParent: the root is this leaf) with box [lo, hi].
inline void arrive_leaf(ArrivalRun* run, uint slot, float3 lo, float3 hi,
                        __global const Bvh4Node* rebuilt, __global const uint* wide_parent_slot,
                        __global uint* visits, __global float* wide, __global float* areas) {
  if (slot == kNoParent) return;
  store_slot(wide, slot, lo, hi);
  uint w = slot / 4u;
  if (w != run->node) {
    end_run(run, rebuilt, wide_parent_slot, visits, wide, areas);
    run->node = w;
  }
  run->count += 1;
}

// The first node of the climb a few leaves ahead: its children and the lines
// its boxes go to load while the leaf's triangles do (the climb's atomic
// count otherwise waits for the boxes' stores to miss).
inline void prefetch_climb(uint leaf, __global const uint* leaf_slot, __global const uint* header,
                           __global const Bvh4Node* rebuilt, __global float* wide) {
  uint ahead = leaf_slot[min(leaf + kClimbAhead, header[kHeaderLeafCount] - 1)];
  if (ahead != kNoParent) {
    prefetch_line(&rebuilt[ahead / 4u].child);
    __builtin_prefetch(wide + kWideFloats * (ahead / 4u), 1);
    __builtin_prefetch(wide + kWideFloats * (ahead / 4u) + 20, 1);
  }
}

// One work-item per kBoxChunk leaves: the box of each leaf's triangles, then
// up the wide tree (rebuilt and wide are the same buffer: bvh_wide_nodes
// wrote the children).
__kernel void bvh_boxes(__global const float* tris, __global const uint* leaf_home,
                        __global const uint* header, __global const uint* leaf_slot,
                        __global const uint* wide_parent_slot, __global const Bvh4Node* rebuilt,
                        __global uint* visits, __global float* wide, __global float* areas) {
  uint leaf_count = header[kHeaderLeafCount];
  uint first = get_global_id(0) * kBoxChunk;
  if (first >= leaf_count) return;
  ArrivalRun run = {kNoParent, 0};
  for (uint leaf = first; leaf < min(first + kBoxChunk, leaf_count); ++leaf) {
    prefetch_climb(leaf, leaf_slot, header, rebuilt, wide);
    float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
    uint end = leaf_home[leaf + 1];
    for (uint r = leaf_home[leaf]; r < end; ++r) {
      float3 a, b, c;
      load_triangle(tris, r, &a, &b, &c);
      grow_box(&lo, &hi, a);
      grow_box(&lo, &hi, b);
      grow_box(&lo, &hi, c);
    }
    arrive_leaf(&run, leaf_slot[leaf], lo, hi, rebuilt, wide_parent_slot, visits, wide, areas);
  }
  end_run(&run, rebuilt, wide_parent_slot, visits, wide, areas);
}

// The refit's one pass: a work-item per kBoxChunk leaves reads their triangles' vertex ids
// in Morton order (sorted_corners, from the rebuild), writes their new world
// positions into the frame's sorted copy, and takes each leaf's box up the wide
// tree (arrive_leaf) into the frame's wide nodes. Gathering the triangles by id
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
                        __global float* tris, __global float* wide, __global float* areas) {
  uint leaf_count = header[kHeaderLeafCount];
  uint first = get_global_id(0) * kBoxChunk;
  if (first >= leaf_count) return;
  // Past a leaf's end the triangles ahead are the next leaves'.
  uint last = leaf_home[leaf_count] - 1;
  SceneInput in = {local_pos, 0, transforms, mesh_tri_first, mesh_count};  // no tri_vertices
  uint mesh = mesh_count;
  Transform m;
  ArrivalRun run = {kNoParent, 0};
  for (uint leaf = first; leaf < min(first + kBoxChunk, leaf_count); ++leaf) {
    prefetch_climb(leaf, leaf_slot, header, rebuilt, wide);
    float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
    uint end = leaf_home[leaf + 1];
    for (uint r = leaf_home[leaf]; r < end; ++r) {
      prefetch_vertices(local_pos, vload3(min(r + kGatherAhead, last), corners));
      transform_of(in, mesh_count > 1 ? sorted_ids[r] : 0u, &mesh, &m);
      float3 a, b, c;
      transform_corners(m, local_pos, vload3(r, corners), &a, &b, &c);
      vstore3(a, 3 * r + 0, tris);
      vstore3(b, 3 * r + 1, tris);
      vstore3(c, 3 * r + 2, tris);
      grow_box(&lo, &hi, a);
      grow_box(&lo, &hi, b);
      grow_box(&lo, &hi, c);
    }
    arrive_leaf(&run, leaf_slot[leaf], lo, hi, rebuilt, wide_parent_slot, visits, wide, areas);
  }
  end_run(&run, rebuilt, wide_parent_slot, visits, wide, areas);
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

// One work-item per binary node: a flagged one writes the children of its
// 4-wide node at wide_id (the exclusive scan of the flags, done in place; the
// flag is read back as the difference of consecutive ids), and each child's
// slot (node * 4 + child): leaf_slot per leaf, wide_parent_slot per wide
// node. The boxes follow (bvh_boxes).
__kernel void bvh_wide_nodes(__global const KdNode* nodes, __global const uint* wide_id,
                             __global Bvh4Node* wide, __global uint* header,
                             __global uint* leaf_slot, __global uint* wide_parent_slot) {
  uint k = get_global_id(0);
  uint node_count = header[kHeaderNodes];
  if (k >= node_count) return;
  uint wide_total = header[kHeaderWideNodes];
  uint next = k + 1 < node_count ? wide_id[k + 1] : wide_total;
  uint w = wide_id[k];
  if (next == w) return;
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
  uint child[4];
  for (uint i = 0; i < 4; ++i) {
    child[i] = kEmptyChild;
    if (i < count) {
      uint j = ref_index(refs[i]);
      child[i] = wide_ref(refs[i], wide_id);
      if (ref_is_leaf(refs[i])) {
        leaf_slot[j] = 4u * w + i;
      } else {
        wide_parent_slot[wide_id[j]] = 4u * w + i;
      }
    }
  }
  wide[w].child = (uint4)(child[0], child[1], child[2], child[3]);
}

// The root's reference in the wide tree (one work-item, after bvh_wide_nodes):
// the binary root is at depth 0, so it is flagged. The root (a wide node, or
// the one leaf of a tree of one leaf) is in no slot.
__kernel void bvh_wide_root(__global const uint* wide_id, __global uint* header,
                            __global uint* leaf_slot, __global uint* wide_parent_slot) {
  uint root = header[kHeaderRoot];
  if (ref_is_leaf(root)) {
    leaf_slot[ref_index(root)] = kNoParent;
  } else {
    wide_parent_slot[wide_id[ref_index(root)]] = kNoParent;
  }
  header[kHeaderRoot] = wide_ref(root, wide_id);
}

// Per block of wide nodes, the sum of the surface areas of their children's
// boxes (every leaf's and every wide node's but the root's; the refit policy
// compares it with the last rebuild's), from each node's sum in areas
// (climb_from). partials[g].
__kernel void bvh_area_partial(__global const float* areas, uint count, uint chunk, uint blocks,
                               __global float* partials) {
  uint g = get_global_id(0);
  if (g >= blocks) return;
  uint begin = g * chunk, end = min(count, begin + chunk);
  float sum = 0.0f;
  for (uint i = begin; i < end; ++i) sum += areas[i];
  partials[g] = sum;
}

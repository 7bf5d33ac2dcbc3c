// Stage 5: leaf references. The paper attaches each primitive to the leaf of
// its own code, which is only right for a BVH: a kd-tree leaf's region is the
// box cut out by the planes on its path, and a triangle must be referenced by
// every leaf whose closed region its surface touches, or rays miss it. Each
// triangle descends the finished tree once to count its leaves and once to
// write them, following its bounding box; at each leaf an exact triangle/box
// test (separating axes, Akenine-Moller 2001) drops the leaves its box
// reaches but its surface does not, so a long diagonal triangle is not
// copied into every leaf of its box.
//
// A triangle touching more than max_leaves leaves is kept on a separate list
// that every ray tests, which bounds the references by max_leaves per
// triangle whatever the scene (a huge triangle across a stadium).

typedef struct {
  float lo[3];
  float hi[3];
} Box;

// Does the triangle (a, b, c) touch the closed box? Conservative: computed
// relative to the box's low corner (exact subtraction for nearby floats) with
// a tolerance proportional to the magnitudes involved, so rounding can only
// add a reference, never lose one.
inline bool triangle_touches_box(float3 a, float3 b, float3 c, Box box) {
  float3 lo = (float3)(box.lo[0], box.lo[1], box.lo[2]);
  float3 hi = (float3)(box.hi[0], box.hi[1], box.hi[2]);
  // A vertex inside the closed box settles it (exact comparisons); most
  // triangles meet the leaves they touch with a vertex.
  if (all(a >= lo && a <= hi) || all(b >= lo && b <= hi) || all(c >= lo && c <= hi)) return true;
  float3 half_size = 0.5f * (hi - lo);
  float3 v0 = (a - lo) - half_size, v1 = (b - lo) - half_size, v2 = (c - lo) - half_size;
  const float rel = 0x1.0p-18f;
  // Box axes.
  float3 tmin = fmin(fmin(v0, v1), v2), tmax = fmax(fmax(v0, v1), v2);
  float3 slack = rel * (half_size + fmax(fabs(tmin), fabs(tmax)));
  if (any(tmin > half_size + slack) || any(tmax < -half_size - slack)) return false;
  // Triangle normal and the nine edge-cross-axis directions.
  float3 e[3] = {v1 - v0, v2 - v1, v0 - v2};
  float3 axes[10];
  axes[0] = cross(e[0], e[1]);
  for (uint i = 0; i < 3; ++i) {
    axes[1 + 3 * i] = (float3)(0.0f, -e[i].z, e[i].y);
    axes[2 + 3 * i] = (float3)(e[i].z, 0.0f, -e[i].x);
    axes[3 + 3 * i] = (float3)(-e[i].y, e[i].x, 0.0f);
  }
  for (uint i = 0; i < 10; ++i) {
    float3 n = axes[i];
    float p0 = dot(n, v0), p1 = dot(n, v1), p2 = dot(n, v2);
    float r = dot(fabs(n), half_size);
    float mag = dot(fabs(n), half_size + fmax(fmax(fabs(v0), fabs(v1)), fabs(v2)));
    float tol = rel * mag;
    if (fmin(fmin(p0, p1), p2) > r + tol || fmax(fmax(p0, p1), p2) < -r - tol) return false;
  }
  return true;
}

typedef struct {
  uint ref;
  uint depth;
  Box box;
} DescentEntry;

// Floats as uints that order the same way, for atomic_min/atomic_max.
inline uint float_order_key(float f) {
  uint u = as_uint(f);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}
inline float float_from_order_key(uint k) {
  return as_float((k & 0x80000000u) ? (k & 0x7FFFFFFFu) : ~k);
}

// Turns the leaf content boxes from order keys into floats, in place.
__kernel void finish_leaf_boxes(__global uint* leaf_lo, __global uint* leaf_hi, uint leaf_count) {
  uint i = get_global_id(0);
  if (i >= 3 * leaf_count) return;
  leaf_lo[i] = as_uint(float_from_order_key(leaf_lo[i]));
  leaf_hi[i] = as_uint(float_from_order_key(leaf_hi[i]));
}

#define kPruneAfter 4u
// Nodes one triangle's descent may visit before it is declared oversized:
// bounds the build's work for any scene, not only its references.
#define kNodeBudget 512u
#define kAborted 0xFFFFFFFFu
// Leaves remembered per triangle by the count pass, so that the write pass
// descends again only for triangles touching more.
#define kInlineLeaves 4u

inline Box root_box(__global const Grid* grid) {
  Box b;
  for (uint a = 0; a < 3; ++a) {
    b.lo[a] = grid->bounds_lo[a];
    b.hi[a] = grid->bounds_hi[a];
  }
  return b;
}

// Visits the leaves that triangle r touches, in a fixed order. Mode 0 counts
// (incrementing leaf_count, stopping at the limit-th leaf) and remembers the
// first kInlineLeaves leaves in `first_leaves`; mode 1 undoes the first
// `limit` increments of mode 0; mode 2 writes references. Returns the number
// of leaves visited, or kAborted when the limit or the node budget is hit;
// *done is then the number of leaves already counted.
inline uint descend(__global const float* tris, uint r, __global const KdNode* nodes, uint root,
                    __global const Grid* grid, uint mode, uint limit, __global uint* leaf_count,
                    __global const uint* leaf_first, __global uint* refs, uint* max_depth,
                    uint* done, uint* first_leaves, __global uint* leaf_lo,
                    __global uint* leaf_hi) {
  float3 a, b, c;
  load_triangle(tris, r, &a, &b, &c);
  float3 tlo = fmin(fmin(a, b), c), thi = fmax(fmax(a, b), c);
  DescentEntry stack[kStackSize];
  uint top = 0;
  uint ref = root, depth = 0;
  Box box = root_box(grid);
  uint visited = 0, straddles = 0, nodes_visited = 0;
  for (;;) {
    bool reached = true;
    while (!ref_is_leaf(ref)) {
      KdNode node = nodes[ref_index(ref)];
      uint axis = node_axis(node);
      float p = node.plane;
      bool go_left = get_axis(tlo, axis) <= p;
      bool go_right = get_axis(thi, axis) >= p;
      if (++nodes_visited > kNodeBudget) return kAborted;
      depth += 1;
      if (go_left && go_right) {
        // A large triangle's box can reach far more leaves than its surface:
        // after a few straddles, prune the sides by the exact test too.
        if (++straddles > kPruneAfter) {
          Box left_box = box, right_box = box;
          left_box.hi[axis] = p;
          right_box.lo[axis] = p;
          go_left = triangle_touches_box(a, b, c, left_box);
          go_right = triangle_touches_box(a, b, c, right_box);
        }
      }
      if (go_left && go_right) {
        stack[top].ref = node.right;
        stack[top].depth = depth;
        stack[top].box = box;
        stack[top].box.lo[axis] = p;
        ++top;
        ref = node_left(node);
        box.hi[axis] = p;
      } else if (go_left) {
        ref = node_left(node);
        box.hi[axis] = p;
      } else if (go_right) {
        ref = node.right;
        box.lo[axis] = p;
      } else {
        reached = false;  // the exact test found neither side (rounding at a degenerate box)
        break;
      }
    }
    // The exact test at every leaf: inner nodes are pruned by the box, which
    // is cheaper and gives the same references.
    if (reached && triangle_touches_box(a, b, c, box)) {
      uint leaf = ref_index(ref);
      *max_depth = max(*max_depth, depth);
      *done = visited;
      if (mode == 0) {
        if (visited == limit) return kAborted;  // over the cap: stop counting
        atomic_inc(&leaf_count[leaf]);
        if (visited < kInlineLeaves) first_leaves[visited] = leaf;
        // Grow the leaf's content box by the triangle's box clipped to the
        // leaf's region (an undone count leaves it larger: still correct).
        // A plain read first: most triangles do not grow the box, and an
        // atomic costs far more than a load.
        for (uint axis = 0; axis < 3; ++axis) {
          uint lo_key = float_order_key(fmax(get_axis(tlo, axis), box.lo[axis]));
          uint hi_key = float_order_key(fmin(get_axis(thi, axis), box.hi[axis]));
          if (lo_key < leaf_lo[3 * leaf + axis]) atomic_min(&leaf_lo[3 * leaf + axis], lo_key);
          if (hi_key > leaf_hi[3 * leaf + axis]) atomic_max(&leaf_hi[3 * leaf + axis], hi_key);
        }
      } else if (mode == 1) {
        if (visited == limit) return visited;
        atomic_dec(&leaf_count[leaf]);
      } else {
        // leaf_count counts down from the leaf's total: a free slot each time.
        uint slot = atomic_dec(&leaf_count[leaf]) - 1u;
        refs[leaf_first[leaf] + slot] = r;
      }
      visited += 1;
      *done = visited;
    }
    if (top == 0) return visited;
    --top;
    ref = stack[top].ref;
    depth = stack[top].depth;
    box = stack[top].box;
  }
}

// Counts each triangle's leaves into leaf_count; tri_leaves[r] = the count, or
// kOversized when the triangle goes on the always-tested list. The first
// kInlineLeaves leaves go to inline_leaves[kInlineLeaves r ...].
__kernel void count_references(__global const float* tris, uint n, __global const KdNode* nodes,
                               __global const Grid* grid, uint max_leaves,
                               __global uint* leaf_count, __global uint* tri_leaves,
                               __global uint* inline_leaves, __global uint* leaf_lo,
                               __global uint* leaf_hi, __global uint* header) {
  uint r = get_global_id(0);
  if (r >= n) return;
  uint root = header[kHeaderRoot];
  uint max_depth = 0, counted = 0;
  uint first[kInlineLeaves];
  // Arguments a mode does not use still get valid buffers: no null pointers
  // reach the device compiler.
  uint count = descend(tris, r, nodes, root, grid, 0, max_leaves, leaf_count, leaf_count,
                       leaf_count, &max_depth, &counted, first, leaf_lo, leaf_hi);
  if (count == kAborted) {
    uint ignored = 0, undone = 0;
    if (counted > 0) {
      descend(tris, r, nodes, root, grid, 1, counted, leaf_count, leaf_count, leaf_count, &ignored,
              &undone, first, leaf_lo, leaf_hi);
    }
    tri_leaves[r] = kOversized;
    atomic_inc(&header[kHeaderOversized]);
  } else {
    tri_leaves[r] = count;
    for (uint i = 0; i < min(count, kInlineLeaves); ++i)
      inline_leaves[kInlineLeaves * r + i] = first[i];
  }
  atomic_max(&header[kHeaderMaxDepth], max_depth);
}

// Writes references (sorted triangle positions) into each leaf's range, and
// the oversized triangles into their list.
__kernel void write_references(__global const float* tris, uint n, __global const KdNode* nodes,
                               __global const Grid* grid, __global const uint* tri_leaves,
                               __global const uint* inline_leaves, __global uint* leaf_count,
                               __global const uint* leaf_first, __global uint* refs,
                               __global uint* oversized, __global uint* oversized_cursor,
                               __global const uint* header) {
  uint r = get_global_id(0);
  if (r >= n) return;
  uint count = tri_leaves[r];
  if (count == kOversized) {
    oversized[atomic_inc(oversized_cursor)] = r;
  } else if (count <= kInlineLeaves) {
    for (uint i = 0; i < count; ++i) {
      uint leaf = inline_leaves[kInlineLeaves * r + i];
      refs[leaf_first[leaf] + atomic_dec(&leaf_count[leaf]) - 1u] = r;
    }
  } else {
    uint ignored = 0, written = 0;
    uint first[kInlineLeaves];
    descend(tris, r, nodes, header[kHeaderRoot], grid, 2, 0, leaf_count, leaf_first, refs, &ignored,
            &written, first, leaf_count, leaf_count);
  }
}

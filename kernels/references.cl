// Stage 7: leaf references. The paper attaches each primitive to the leaf of
// its own code (its "trunk"), which is only right for a BVH: a kd-tree leaf's
// region is the box cut out by the planes on its path, and a triangle must be
// referenced by every leaf whose closed region its surface touches, or rays
// miss it.
//
// Home references are implicit: leaf k's own runs of codes are the sorted
// triangles leaf_home[k] .. leaf_home[k + 1], traced straight from the sorted
// array. Only a triangle whose bounding box is not strictly inside its home
// leaf's region (regions.cl) can touch another leaf. It climbs from its home
// leaf to the lowest ancestor whose region holds its box, and at each
// ancestor whose plane its box reaches descends into the far child following
// the box (descend); at each leaf an exact triangle/box test
// (separating axes, Akenine-Moller 2001) drops the leaves the box reaches but
// the surface does not. Every leaf it touches besides its home gets a foreign
// reference.
//
// A triangle touching more than max_leaves leaves (a huge triangle across a
// stadium, a long sliver) is not copied into all of them: it is stored at
// internal nodes whose regions cover its surface, found breadth first from
// its descent's start node and stopping before the pieces exceed max_leaves
// (frontier). A ray tests a node's list when it enters the node, so it pays
// only for the lists on its path, and the copies per triangle stay bounded.
//
// The reference order is a function of the input alone: leaf and node
// references are placed with atomic counters, then each list is sorted by
// triangle position (sort_lists), so two builds of one scene give the same
// bytes.

// Do the three axes x*e, y*e, z*e separate the triangle from the box (centred
// at the origin, half extents h)? `on` is a vertex on edge e, `off` the
// third; vmax bounds the vertices' magnitudes for the tolerance.
inline bool edge_axes_separate(float3 e, float3 on, float3 off, float3 h, float3 vmax, float rel) {
  float3 p = cross(e, on), q = cross(e, off);
  float3 ae = fabs(e);
  // |x*e| . h, |y*e| . h, |z*e| . h, and the same with h + vmax.
  float3 r = (float3)(ae.z * h.y + ae.y * h.z, ae.z * h.x + ae.x * h.z, ae.y * h.x + ae.x * h.y);
  float3 g = h + vmax;
  float3 mag = (float3)(ae.z * g.y + ae.y * g.z, ae.z * g.x + ae.x * g.z, ae.y * g.x + ae.x * g.y);
  float3 limit = r + rel * mag;
  // Both ends past the same side (p and q are finite: no fmin/fmax needed).
  return any3((p > limit && q > limit) | (p < -limit && q < -limit));
}

// Does the segment [u, v] meet the box centred at the origin with half
// extents h? The slab clip (Liang and Barsky 1984) of the segment's
// parameter to [0, 1]; a component along which the segment does not move must
// lie within its slab. Used only to accept (touches_box): its rounding, far
// below touches_box's tolerance, can err towards yes, which adds a reference
// at most.
inline bool edge_meets_box(float3 u, float3 v, float3 h) {
  float3 d = v - u;
  int3 flat = d == 0.0f;
  if (any3(flat & (fabs(u) > h))) return false;
  float3 inv = 1.0f / d;
  float3 ta = (-h - u) * inv, tb = (h - u) * inv;
  float3 tn = select(ta < tb ? ta : tb, (float3)(-INFINITY), flat);
  float3 tf = select(ta < tb ? tb : ta, (float3)(INFINITY), flat);
  float t0 = fmax(0.0f, fmax(fmax(tn.x, tn.y), tn.z));
  float t1 = fmin(1.0f, fmin(fmin(tf.x, tf.y), tf.z));
  return t0 <= t1;
}

// Does the triangle (a, b, c) touch the closed box? Conservative: computed
// relative to the box's low corner (exact subtraction for nearby floats) with
// a tolerance proportional to the magnitudes involved, so rounding can only
// add a reference, never lose one. Every caller knows the triangle's bounding
// box meets the box (the descents and the frontier follow the triangle's
// box), so the box's own three axes cannot separate them and are not tested.
inline bool touches_box(float3 a, float3 b, float3 c, float3 lo, float3 hi) {
  // A vertex inside the closed box settles it (exact comparisons); most
  // triangles meet the leaves they touch with a vertex.
  if (all3(a >= lo && a <= hi) || all3(b >= lo && b <= hi) || all3(c >= lo && c <= hi)) return true;
  float3 half_size = 0.5f * (hi - lo);
  float3 v0 = (a - lo) - half_size, v1 = (b - lo) - half_size, v2 = (c - lo) - half_size;
  const float rel = 0x1.0p-18f;
  // The nine edge-cross-axis directions, three at a time: for edge e the
  // axes x*e, y*e, z*e project a point v to cross(e, v) and the box to
  // r = |axes| . half_size. Two of the three vertices project alike on an
  // edge's axes (the edge's own ends), so the edge's ends and the third
  // vertex decide; the tolerance covers their rounding apart.
  float3 vmax = max_finite(max_finite(fabs(v0), fabs(v1)), fabs(v2));
  float3 e0 = v1 - v0, e1 = v2 - v1, e2 = v0 - v2;
  // The triangle's normal first: a box the triangle's box meets but its
  // surface misses lies off its plane more often than past an edge.
  float3 n = cross(e0, e1);
  float p0 = dot(n, v0), p1 = dot(n, v1), p2 = dot(n, v2);
  // An edge through the box settles it: a long triangle (a sliver, a cable)
  // meets most boxes along it with an edge, and the edge axes cost more.
  if (edge_meets_box(v0, v1, half_size) || edge_meets_box(v1, v2, half_size) ||
      edge_meets_box(v2, v0, half_size)) {
    return true;
  }
  float r = dot(fabs(n), half_size);
  float tol = rel * dot(fabs(n), half_size + vmax);
  if (fmin(fmin(p0, p1), p2) > r + tol || fmax(fmax(p0, p1), p2) < -r - tol) return false;
  return !(edge_axes_separate(e0, v0, v2, half_size, vmax, rel) ||
           edge_axes_separate(e1, v1, v0, half_size, vmax, rel) ||
           edge_axes_separate(e2, v2, v1, half_size, vmax, rel));
}

// v with its `axis` component set to p: boxes stay in registers (an array
// indexed by the axis lives in memory, and every update waited on a store).
inline float3 with_axis(float3 v, uint axis, float p) {
  return select(v, (float3)(p), (int3)((int)axis) == (int3)(0, 1, 2));
}

// Regions are handled as two corner vectors: a Box's arrays indexed by the
// axis live in memory, and every access waited on a load or store there.
inline void load_region(__global const Box* regions, uint k, float3* lo, float3* hi) {
  __global const float* p = (__global const float*)(regions + k);
  *lo = vload3(0, p);
  *hi = vload3(1, p);
}

// A region with its infinite (root) sides replaced by the root bounds.
inline void clamp_to_root(__global const Grid* grid, float3* lo, float3* hi) {
  *lo = max_finite(*lo, vload3(0, grid->bounds_lo));
  *hi = min_finite(*hi, vload3(0, grid->bounds_hi));
}

// Is the box [lo, hi] strictly inside the region [rlo, rhi]? A box touching
// a plane touches the leaf on its other side too; infinite sides never fail.
inline bool strictly_inside(float3 lo, float3 hi, float3 rlo, float3 rhi) {
  return all3(lo > rlo && hi < rhi);
}

// A descent's pending node and its box; `known`: the triangle's surface is
// known to touch the node's region, from exact facts (comparisons, and exact
// tests that found a sibling empty), never from an exact test that said yes
// (those are conservative).
typedef struct {
  float3 lo, hi;
  uint ref;
  bool known;
} BoxEntry;

#define kPruneAfter 4u
// Nodes one triangle's descent may visit before it is declared oversized:
// bounds the build's work for any scene, not only its references.
#define kNodeBudget 512u
#define kAborted 0xFFFFFFFFu
// Foreign leaves remembered per triangle by the count pass, so that the write
// pass descends again only for triangles touching more.
#define kInlineLeaves 4u
// Foreign leaves the count pass keeps during one walk and counts only when it
// ends within the limit: a walk that stops (an oversized triangle) then has
// nothing to take back. With a limit above this, leaves are counted as they
// are met and a stopped walk is walked again to take them back.
#define kCountedLeaves 16u

// Whether a count walk with this limit counts its leaves as it meets them
// (and a stopped walk must undo them), or keeps them for its caller.
inline bool counts_as_met(uint limit) { return limit > kCountedLeaves; }

// Leaf `leaf`'s region: its parent's, cut by the parent's plane on the
// leaf's side (tree_regions stores node regions only).
inline void leaf_region_of(uint leaf, __global const uint* leaf_parent,
                           __global const Box* node_region, __global const KdNode* nodes,
                           float3* lo, float3* hi) {
  uint p = leaf_parent[leaf];
  if (p == kNoParent) {  // a tree of one leaf
    *lo = (float3)(-INFINITY);
    *hi = (float3)(INFINITY);
    return;
  }
  load_region(node_region, p >> 1, lo, hi);
  KdNode node = nodes[p >> 1];
  if (p & 1u) {
    *lo = with_axis(*lo, node_axis(node), node.plane);
  } else {
    *hi = with_axis(*hi, node_axis(node), node.plane);
  }
}

// Where triangle r's descent starts: the lowest ancestor of its home leaf
// whose region strictly holds its box (the root holds every box).
inline uint descent_root(uint home, float3 lo, float3 hi, __global const uint* leaf_parent,
                         __global const uint* node_parent, __global const Box* node_region) {
  uint p = leaf_parent[home];
  uint node = p == kNoParent ? kNoParent : p >> 1;
  while (node != kNoParent) {
    float3 rlo, rhi;
    load_region(node_region, node, &rlo, &rhi);
    if (strictly_inside(lo, hi, rlo, rhi)) break;
    node = node_parent[node];
  }
  return node;
}

#define kModeCount \
  0u                   // remember the first kCountedLeaves leaves (and add one to leaf_count
                       // of each when the limit is above that), stop past the limit
#define kModeWrite 1u  // write references into slots taken from leaf_count
#define kModeUndo 2u   // take back what kModeCount added before it stopped (same walk)

// The next free place in list k (first[k] .. first[k + 1]), whose count
// (the list's size after the count pass) counts down to zero: places are
// handed out from the front, so that work-items running in triangle order
// fill a list nearly in order, which sort_lists then has little to do for.
inline uint next_slot(__global const uint* first, __global uint* count, uint k) {
  uint size = first[k + 1] - first[k];
  return first[k] + (size - atomic_dec(&count[k]));
}

// The outcomes of a descent's exact tests, in walk order, one bit each: the
// count pass records them, and the write pass of a triangle with more foreign
// leaves than the inline slots hold replays them instead of testing again (the
// walk between tests is the same, so the n-th test is the same box). They fit
// in two of the inline slots, which such a triangle does not use.
#define kTestLogBits 64u
// tri_foreign flag: the triangle's inline slots hold its test log.
#define kHasTestLog 0x80000000u

typedef struct {
  ulong bits;
  uint n;       // tests so far (may pass kTestLogBits: then the log is incomplete)
  bool replay;  // take the first kTestLogBits outcomes from bits instead of testing
} TestLog;

inline TestLog test_log(ulong bits, bool replay) {
  TestLog log;
  log.bits = bits;
  log.n = 0u;
  log.replay = replay;
  return log;
}

// The exact test of the triangle (whose bounding box meets the box: the
// descent follows the box) against [lo, hi], recorded in or replayed from `log`.
inline bool logged_touches_box(float3 a, float3 b, float3 c, float3 lo, float3 hi, TestLog* log) {
  uint i = log->n++;
  if (log->replay && i < kTestLogBits) return (log->bits >> i) & 1ul;
  bool touches = touches_box(a, b, c, lo, hi);
  if (touches && i < kTestLogBits) log->bits |= 1ul << i;
  return touches;
}

// Visits the leaves other than `home` that triangle r touches, in a fixed
// order, doing what `mode` says at each. Returns the number of leaves
// visited, or kAborted past the limit or the node budget.
//
// Every such leaf lies beside the home leaf's path: below some ancestor P,
// in P's child away from home, whose side of P's plane the triangle's box
// reaches; and P is at or below the lowest ancestor whose region strictly
// holds the box (no leaf outside that region can touch the box). So the walk
// climbs from home to that ancestor, starting a descent into the far child
// of every ancestor whose plane the box reaches, and never walks back down
// the home path itself.
inline uint descend(float3 a, float3 b, float3 c, uint r, uint home, __global const KdNode* nodes,
                    __global const uint* leaf_parent, __global const uint* node_parent,
                    __global const Box* node_region, __global const Grid* grid, uint mode,
                    uint limit, uint* first_leaves, TestLog* log, __global uint* leaf_count,
                    __global const uint* leaf_first, __global uint* refs) {
  float3 tlo, thi;
  triangle_box(a, b, c, &tlo, &thi);
  // The climb's far children (at most one per ancestor) below the
  // descents' own pushes (at most one per level).
  BoxEntry stack[2 * kStackSize];
  uint top = 0;
  uint visited = 0, straddles = 0, nodes_visited = 0;
  uint parent = leaf_parent[home];
  if (parent == kNoParent) return 0u;  // a tree of one leaf
  uint from = (home << 1) | 1u, node = parent >> 1;
  for (;;) {
    if (++nodes_visited > kNodeBudget) return kAborted;
    KdNode pn = nodes[node];
    float3 rlo, rhi;
    load_region(node_region, node, &rlo, &rhi);
    uint axis = node_axis(pn);
    float p = pn.plane;
    bool from_left = node_left(pn) == from;
    bool holds = strictly_inside(tlo, thi, rlo, rhi);
    if (from_left ? get_axis(thi, axis) >= p : get_axis(tlo, axis) <= p) {
      float3 lo = rlo, hi = rhi;
      clamp_to_root(grid, &lo, &hi);
      stack[top].ref = from_left ? node_right(pn) : node_left(pn);
      stack[top].lo = from_left ? with_axis(lo, axis, p) : lo;
      stack[top].hi = from_left ? hi : with_axis(hi, axis, p);
      // Where the region holds the box, the vertex beyond the plane lies in
      // the far child: the surface touches it.
      stack[top].known = holds;
      ++top;
      ++straddles;
    }
    if (holds) break;
    uint up = node_parent[node];
    if (up == kNoParent) break;
    from = node << 1;
    node = up;
  }
  while (top > 0) {
    --top;
    uint ref = stack[top].ref;
    float3 lo = stack[top].lo, hi = stack[top].hi;
    bool known = stack[top].known;
    bool reached = true;
    while (!ref_is_leaf(ref)) {
      KdNode node = nodes[ref_index(ref)];
      uint axis = node_axis(node);
      float p = node.plane;
      bool go_left = get_axis(tlo, axis) <= p;
      bool go_right = get_axis(thi, axis) >= p;
      if (++nodes_visited > kNodeBudget) return kAborted;
      float3 left_hi = with_axis(hi, axis, p), right_lo = with_axis(lo, axis, p);
      // A box on one side of the plane takes the surface's touch with it.
      bool left_known = known, right_known = known;
      if (go_left && go_right) {
        left_known = false;
        right_known = false;
        // A large triangle's box can reach far more leaves than its surface:
        // after a few straddles, prune the sides by the exact test too. The
        // surface touches a known node on the other side of one it misses.
        if (++straddles > kPruneAfter) {
          go_left = logged_touches_box(a, b, c, lo, left_hi, log);
          right_known = known && !go_left;
          go_right = right_known || logged_touches_box(a, b, c, right_lo, hi, log);
          left_known = known && !go_right;
        }
      }
      if (go_left && go_right) {
        stack[top].ref = node_right(node);
        stack[top].lo = right_lo;
        stack[top].hi = hi;
        stack[top].known = right_known;
        ++top;
        ref = node_left(node);
        hi = left_hi;
        known = left_known;
      } else if (go_left) {
        ref = node_left(node);
        hi = left_hi;
        known = left_known;
      } else if (go_right) {
        ref = node_right(node);
        lo = right_lo;
        known = right_known;
      } else {
        reached = false;  // the exact test found neither side (rounding at a degenerate box)
        break;
      }
    }
    uint leaf = ref_index(ref);
    // The exact test at every leaf whose touch is not known: inner nodes are
    // pruned by the box, which is cheaper and gives the same references (the
    // test says yes wherever the surface touches).
    if (reached && leaf != home && (known || logged_touches_box(a, b, c, lo, hi, log))) {
      if (mode == kModeWrite) {
        refs[next_slot(leaf_first, leaf_count, leaf)] = r;
      } else {
        if (visited == limit) return kAborted;  // over the cap: stop counting
        if (mode == kModeCount) {
          // Up to kCountedLeaves leaves are kept and counted by the caller
          // once the walk is known not to stop; beyond, counted as met.
          if (visited < kCountedLeaves) first_leaves[visited] = leaf;
          if (counts_as_met(limit)) atomic_inc(&leaf_count[leaf]);
        } else {
          atomic_dec(&leaf_count[leaf]);
        }
      }
      visited += 1;
    }
  }
  return visited;
}

// Does the segment [u, v] cross the plane x_axis = p at a point strictly
// inside the box [lo, hi] on the other two axes, by more than the
// crossing's rounding? Then the triangle holding the edge touches both closed
// sides of the plane within the box, which no exact test need confirm.
inline bool crosses_inside(float3 u, float3 v, uint axis, float p, float3 lo, float3 hi) {
  float ua = get_axis(u, axis) - p, va = get_axis(v, axis) - p;
  if (!((ua < 0.0f && va > 0.0f) || (ua > 0.0f && va < 0.0f))) return false;
  float t = ua / (ua - va);
  float3 q = u + t * (v - u);
  float3 margin = 0x1.0p-20f * (fabs(u) + fabs(v) + fabs(lo) + fabs(hi));
  int3 inside = (q > lo + margin) & (q < hi - margin);
  inside = select(inside, (int3)(-1), (int3)((int)axis) == (int3)(0, 1, 2));
  return all3(inside);
}

// Pieces of a frontier: a node or leaf reference and its region (as two
// corner vectors: a Box's arrays indexed by the axis live in memory, and
// every plane cut waited on a store there).
#define kFrontierCapacity 32u

typedef struct {
  float3 lo, hi;
  uint ref;
} Piece;

// Appends p to pieces[*count] unless that would pass cap (then *over).
inline void add_piece(Piece* pieces, uint* count, uint cap, bool* over, Piece p) {
  if (*count == cap) {
    *over = true;
  } else {
    pieces[(*count)++] = p;
  }
}

// Covers the triangle, below the start node, with at most max(1, cap)
// pieces: breadth first, each step replaces every node of the frontier by
// those of its children the triangle's surface touches (by its box where that
// decides, else by an edge crossing the plane inside the piece, else the exact
// test), and the step that would make more than `cap` pieces is not taken.
// What remains are the leaves it touches and the nodes holding the rest of its
// surface; their references go to refs. `log` records each straddle's two
// decisions, or replays them (the write pass, from the count pass's log).
inline uint frontier(float3 a, float3 b, float3 c, uint start_ref, float3 start_lo, float3 start_hi,
                     __global const KdNode* nodes, uint cap, uint* refs, TestLog* log) {
  cap = min(cap, kFrontierCapacity);
  float3 tlo, thi;
  triangle_box(a, b, c, &tlo, &thi);
  // The frontier and the next step's, swapped after each step taken.
  Piece buffers[2][kFrontierCapacity];
  uint current = 0, count = 1;
  buffers[0][0].ref = start_ref;
  buffers[0][0].lo = start_lo;
  buffers[0][0].hi = start_hi;
  for (uint step = 0; step < kStackSize; ++step) {
    Piece* from = buffers[current];
    Piece* next = buffers[current ^ 1u];
    uint next_count = 0;
    bool expanded = false, over = false;
    for (uint i = 0; i < count && !over; ++i) {
      Piece e = from[i];
      if (ref_is_leaf(e.ref)) {
        add_piece(next, &next_count, cap, &over, e);
        continue;
      }
      expanded = true;
      KdNode node = nodes[ref_index(e.ref)];
      uint axis = node_axis(node);
      float p = node.plane;
      Piece left = e, right = e;
      left.ref = node_left(node);
      left.hi = with_axis(e.hi, axis, p);
      right.ref = node_right(node);
      right.lo = with_axis(e.lo, axis, p);
      // Every piece is touched by the surface, so when the triangle's box
      // lies on one side of the plane that child is touched too, and when it
      // reaches both sides at least one of them is: the exact test runs only
      // where the box cannot tell.
      bool reach_left = get_axis(tlo, axis) <= p;
      bool reach_right = get_axis(thi, axis) >= p;
      bool take_left = reach_left, take_right = reach_right;
      if (reach_left && reach_right) {
        // Two bits of the log a straddle: which children were taken.
        uint i = log->n;
        log->n += 2u;
        if (log->replay && i + 1u < kTestLogBits) {
          take_left = (log->bits >> i) & 1ul;
          take_right = (log->bits >> (i + 1u)) & 1ul;
        } else {
          // An edge crossing the plane inside the piece touches both
          // children (a long triangle's frontier meets its own edges at
          // most planes); else the exact tests decide.
          bool both = crosses_inside(a, b, axis, p, e.lo, e.hi) ||
                      crosses_inside(b, c, axis, p, e.lo, e.hi) ||
                      crosses_inside(c, a, axis, p, e.lo, e.hi);
          take_left = both || touches_box(a, b, c, left.lo, left.hi);
          take_right = both || !take_left || touches_box(a, b, c, right.lo, right.hi);
          if (i + 1u < kTestLogBits) {
            log->bits |= ((take_left ? 1ul : 0ul) | (take_right ? 2ul : 0ul)) << i;
          }
        }
      }
      if (take_left) add_piece(next, &next_count, cap, &over, left);
      if (!over && take_right) add_piece(next, &next_count, cap, &over, right);
    }
    if (over || !expanded) break;
    current ^= 1u;
    count = next_count;
  }
  for (uint i = 0; i < count; ++i) refs[i] = buffers[current][i].ref;
  return count;
}

// The start of triangle r's descent: node reference and clamped region.
inline uint descent_start(uint home, float3 lo, float3 hi, __global const uint* leaf_parent,
                          __global const uint* node_parent, __global const Box* node_region,
                          __global const Grid* grid, __global const uint* header, float3* rlo,
                          float3* rhi) {
  uint start = descent_root(home, lo, hi, leaf_parent, node_parent, node_region);
  *rlo = (float3)(-INFINITY);
  *rhi = (float3)(INFINITY);
  if (start != kNoParent) load_region(node_region, start, rlo, rhi);
  clamp_to_root(grid, rlo, rhi);
  return start == kNoParent ? header[kHeaderRoot] : (start << 1);
}

// How many leaves the segment [u, v] touches below node reference `start`,
// whose region holds it, counted up to `cap`: the segment walked through the
// tree as a ray over t in [0, 1]. An edge is part of the surface, so the
// triangle touches at least these leaves: one long edge across many of them
// (a crossing sliver, a cable) shows the triangle oversized without the
// descent and its exact tests. A side of a plane is taken only where the
// segment surely reaches it (past a bound on the crossing's rounding, or
// exactly in the plane), so the count never exceeds the leaves it touches.
inline uint edge_leaves(float3 u, float3 v, uint start, __global const KdNode* nodes, uint cap) {
  float3 d = v - u, inv_d = 1.0f / d;
  uint refs[kStackSize];
  float2 spans[kStackSize];
  uint top = 1, count = 0;
  refs[0] = start;
  spans[0] = (float2)(0.0f, 1.0f);
  while (top > 0) {
    --top;
    uint ref = refs[top];
    float t0 = spans[top].x, t1 = spans[top].y;
    while (!ref_is_leaf(ref)) {
      KdNode node = nodes[ref_index(ref)];
      uint axis = node_axis(node);
      float p = node.plane, ua = get_axis(u, axis), da = get_axis(d, axis);
      float ia = get_axis(inv_d, axis);
      uint near = node_left(node), far = node_right(node);
      float split = t1;  // where the near side's interval ends, the far side's starts
      bool to_near, to_far;
      if (da == 0.0f) {
        to_near = ua <= p;
        to_far = ua >= p;
      } else {
        if (da < 0.0f) {
          near = node_right(node);
          far = node_left(node);
        }
        float tp = (p - ua) * ia;
        float slack = ((fabs(p) + fabs(ua)) * fabs(ia) + fabs(tp)) * 0x1.0p-21f;
        to_near = tp - slack > t0;
        to_far = tp + slack < t1;
        // Within the rounding of both ends: the side holding the interval's middle.
        if (!to_near && !to_far) {
          to_near = tp >= 0.5f * (t0 + t1);
          to_far = !to_near;
        }
        split = clamp(tp, t0, t1);
      }
      if (to_near && to_far) {
        if (top == kStackSize) return cap;  // deeper than any tree: count it as many
        refs[top] = far;
        spans[top] = (float2)(split, t1);
        ++top;
        t1 = split;
        ref = near;
      } else {
        ref = to_near ? near : far;
      }
    }
    if (++count >= cap) return count;
  }
  return count;
}

// A triangle this many times longer than its home leaf along some axis has
// its longest edge walked first (edge_leaves).
#define kLongTriangle 8.0f

// Counts each triangle's foreign leaves: tri_foreign[r] = their number, or
// kOversized when the triangle touches more than max_leaves leaves and is
// covered by a frontier instead (its leaves counted in leaf_count, its nodes
// in node_count). A triangle with at most kInlineLeaves foreign leaves keeps
// them in inline_leaves[kInlineLeaves r ...]; one with more keeps its test log
// there instead (tri_foreign flagged kHasTestLog) when the log is complete.
// leaf_count[leaf] counts them per leaf.
__kernel void count_references(__global const float* tris, uint n, __global const KdNode* nodes,
                               __global const Grid* grid, __global const uint* tri_leaf,
                               __global const uint* leaf_parent, __global const Box* node_region,
                               __global const uint* node_parent, uint max_leaves,
                               __global uint* leaf_count, __global uint* tri_foreign,
                               __global uint* inline_leaves, __global uint* node_count,
                               __global const uint* header) {
  uint r = get_global_id(0);
  if (r >= n) return;
  float3 a, b, c;
  load_triangle(tris, r, &a, &b, &c);
  float3 lo, hi;
  triangle_box(a, b, c, &lo, &hi);
  uint home = tri_leaf[r];
  float3 rlo, rhi;
  leaf_region_of(home, leaf_parent, node_region, nodes, &rlo, &rhi);
  if (strictly_inside(lo, hi, rlo, rhi)) {
    tri_foreign[r] = 0u;  // most triangles: the home reference only
    return;
  }
  uint first[kCountedLeaves];
  TestLog log = test_log(0ul, false);
  // A long triangle whose longest edge alone touches more than max_leaves
  // leaves is oversized: the descent would stop there too.
  bool edge_over = false;
  // The descent's start, found once for the edge walk and the frontier.
  float3 start_lo, start_hi;
  uint start_ref = 0u;
  bool have_start = false;
  if (any3(hi - lo > kLongTriangle * (rhi - rlo))) {
    start_ref = descent_start(home, lo, hi, leaf_parent, node_parent, node_region, grid, header,
                              &start_lo, &start_hi);
    have_start = true;
    float3 u = a, v = b;
    float ab = dot(b - a, b - a), bc = dot(c - b, c - b), ca = dot(a - c, a - c);
    if (bc > ab && bc >= ca) {
      u = b;
      v = c;
    } else if (ca > ab && ca > bc) {
      u = c;
      v = a;
    }
    edge_over = edge_leaves(u, v, start_ref, nodes, max_leaves + 1u) > max_leaves;
  }
  // The home leaf counts against the cap too.
  uint count = edge_over ? kAborted
                         : descend(a, b, c, r, home, nodes, leaf_parent, node_parent, node_region,
                                   grid, kModeCount, max_leaves - 1u, first, &log, leaf_count,
                                   leaf_count, leaf_count);
  bool counted_as_met = counts_as_met(max_leaves - 1u);
  if (count == kAborted) {
    if (counted_as_met && !edge_over) {
      // The same walk again, stopping where the count stopped, takes back
      // its additions.
      log.replay = log.n <= kTestLogBits;  // every test so far logged
      log.n = 0u;
      descend(a, b, c, r, home, nodes, leaf_parent, node_parent, node_region, grid, kModeUndo,
              max_leaves - 1u, first, &log, leaf_count, leaf_count, leaf_count);
    }
    tri_foreign[r] = kOversized;
    // Leaf pieces plus the home reference stay within max_leaves.
    if (!have_start) {
      start_ref = descent_start(home, lo, hi, leaf_parent, node_parent, node_region, grid, header,
                                &start_lo, &start_hi);
    }
    uint pieces[kFrontierCapacity];
    TestLog frontier_log = test_log(0ul, false);
    uint m = frontier(a, b, c, start_ref, start_lo, start_hi, nodes, max_leaves - 1u, pieces,
                      &frontier_log);
    // The write pass replays the frontier's decisions (its first
    // kTestLogBits / 2 straddles) from the inline slots, which an oversized
    // triangle does not use.
    inline_leaves[kInlineLeaves * r] = (uint)frontier_log.bits;
    inline_leaves[kInlineLeaves * r + 1] = (uint)(frontier_log.bits >> 32);
    for (uint i = 0; i < m; ++i) {
      uint j = ref_index(pieces[i]);
      if (!ref_is_leaf(pieces[i])) {
        atomic_inc(&node_count[j]);
      } else if (j != home) {
        atomic_inc(&leaf_count[j]);
      }
    }
    return;
  }
  if (!counted_as_met) {
    for (uint i = 0; i < count; ++i) atomic_inc(&leaf_count[first[i]]);
  }
  if (count <= kInlineLeaves) {
    tri_foreign[r] = count;
    for (uint i = 0; i < count; ++i) inline_leaves[kInlineLeaves * r + i] = first[i];
  } else if (log.n <= kTestLogBits) {
    tri_foreign[r] = count | kHasTestLog;
    inline_leaves[kInlineLeaves * r] = (uint)log.bits;
    inline_leaves[kInlineLeaves * r + 1] = (uint)(log.bits >> 32);
  } else {
    tri_foreign[r] = count;  // too many tests to log: the write pass tests again
  }
}

// Writes each triangle's foreign references into the leaves' ranges
// (leaf_first, from a scan of leaf_count, which this pass counts back down to
// zero) and a frontier's node pieces into the nodes' lists (node_first, from a
// scan of node_count, counted down the same way).
__kernel void write_references(__global const float* tris, uint n, __global const KdNode* nodes,
                               __global const Grid* grid, __global const uint* tri_leaf,
                               __global const uint* leaf_parent, __global const Box* node_region,
                               __global const uint* node_parent, __global const uint* tri_foreign,
                               __global const uint* inline_leaves, __global uint* leaf_count,
                               __global const uint* leaf_first, __global uint* refs,
                               uint frontier_pieces, __global uint* node_count,
                               __global const uint* node_first, __global uint* node_refs,
                               __global const uint* header) {
  uint r = get_global_id(0);
  if (r >= n) return;
  uint count = tri_foreign[r];
  if (count == 0u) return;
  if (count <= kInlineLeaves) {
    for (uint i = 0; i < count; ++i) {
      uint leaf = inline_leaves[kInlineLeaves * r + i];
      refs[next_slot(leaf_first, leaf_count, leaf)] = r;
    }
    return;
  }
  // More foreign leaves than the inline slots hold, or an oversized triangle's
  // frontier: find them again as the count pass did.
  float3 a, b, c;
  load_triangle(tris, r, &a, &b, &c);
  uint home = tri_leaf[r];
  if (count == kOversized) {
    float3 lo, hi;
    triangle_box(a, b, c, &lo, &hi);
    float3 start_lo, start_hi;
    uint start_ref = descent_start(home, lo, hi, leaf_parent, node_parent, node_region, grid,
                                   header, &start_lo, &start_hi);
    uint pieces[kFrontierCapacity];
    TestLog log = test_log((ulong)inline_leaves[kInlineLeaves * r] |
                               ((ulong)inline_leaves[kInlineLeaves * r + 1] << 32),
                           true);
    uint m = frontier(a, b, c, start_ref, start_lo, start_hi, nodes, frontier_pieces, pieces, &log);
    for (uint i = 0; i < m; ++i) {
      uint j = ref_index(pieces[i]);
      if (!ref_is_leaf(pieces[i])) {
        node_refs[next_slot(node_first, node_count, j)] = r;
      } else if (j != home) {
        refs[next_slot(leaf_first, leaf_count, j)] = r;
      }
    }
  } else {
    uint first[kInlineLeaves];
    bool replay = (count & kHasTestLog) != 0u;
    ulong bits = replay ? (ulong)inline_leaves[kInlineLeaves * r] |
                              ((ulong)inline_leaves[kInlineLeaves * r + 1] << 32)
                        : 0ul;
    TestLog log = test_log(bits, replay);
    descend(a, b, c, r, home, nodes, leaf_parent, node_parent, node_region, grid, kModeWrite, 0,
            first, &log, leaf_count, leaf_first, refs);
  }
}

// Moves v[root] down the max-heap v[0..size) to where it belongs.
inline void sift_down(__global uint* v, uint root, uint size) {
  for (;;) {
    uint child = 2 * root + 1;
    if (child >= size) return;
    if (child + 1 < size && v[child] < v[child + 1]) ++child;
    if (v[root] >= v[child]) return;
    uint t = v[root];
    v[root] = v[child];
    v[child] = t;
    root = child;
  }
}

// Sorts each list (a leaf's foreign references, a node's triangles) by
// triangle position: the atomic slots above are handed out in whatever order
// the work-groups ran. Work-items run in triangle order within a work-group,
// and work-groups mostly in order, so a list comes nearly sorted: insertion
// sort, whose moves are the list's inversions, while they stay within
// kSortMoves per entry; heapsort (no worst case) for a list that has more.
// (The crossing slivers' node lists, thousands of triangles each, took a
// heapsort a tenth of the build.)
#define kSortMoves 16u

__kernel void sort_lists(__global const uint* first, uint lists, __global uint* refs) {
  uint list = get_global_id(0);
  if (list >= lists) return;
  uint begin = first[list], end = first[list + 1];
  uint size = end - begin;
  __global uint* v = refs + begin;
  uint budget = max(size, 32u) * kSortMoves;
  uint i = 1;
  for (; i < size; ++i) {
    uint x = v[i];
    uint j = i;
    while (j > 0 && v[j - 1] > x && budget > 0) {
      v[j] = v[j - 1];
      --j;
      --budget;
    }
    v[j] = x;
    if (budget == 0) break;
  }
  if (i >= size) return;
  // Heapsort: build a max-heap, then move the maximum to the end.
  for (uint start = size / 2; start-- > 0;) sift_down(v, start, size);
  for (uint last = size - 1; last > 0; --last) {
    uint t = v[0];
    v[0] = v[last];
    v[last] = t;
    sift_down(v, 0, last);
  }
}

// The box of each leaf's contents: its home and foreign triangles' boxes
// clipped to its region. Path compression leaves much empty space in a
// leaf's region; traversal skips a leaf whose content box the ray misses.
__kernel void leaf_content_boxes(__global const float* tris, __global const Grid* grid,
                                 __global const uint* leaf_home, __global const uint* leaf_first,
                                 __global const uint* refs, __global const KdNode* nodes,
                                 __global const uint* leaf_parent, __global const Box* node_region,
                                 uint leaf_count, __global float* leaf_lo,
                                 __global float* leaf_hi) {
  uint leaf = get_global_id(0);
  if (leaf >= leaf_count) return;
  float3 rlo, rhi;
  leaf_region_of(leaf, leaf_parent, node_region, nodes, &rlo, &rhi);
  clamp_to_root(grid, &rlo, &rhi);
  float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
  uint home_end = leaf_home[leaf + 1], foreign_begin = leaf_first[leaf];
  uint total = home_end - leaf_home[leaf] + leaf_first[leaf + 1] - foreign_begin;
  prefetch_foreign(tris, refs, foreign_begin, leaf_first[leaf + 1]);
  for (uint i = 0; i < total; ++i) {
    uint home_i = leaf_home[leaf] + i;
    uint t = home_i < home_end ? home_i : refs[foreign_begin + (home_i - home_end)];
    float3 a, b, c;
    load_triangle(tris, t, &a, &b, &c);
    float3 tlo, thi;
    triangle_box(a, b, c, &tlo, &thi);
    lo = min_finite(lo, max_finite(tlo, rlo));
    hi = max_finite(hi, min_finite(thi, rhi));
  }
  vstore3(lo, leaf, leaf_lo);
  vstore3(hi, leaf, leaf_hi);
}

// The box of each node's contents, bottom up: the union of its children's
// content boxes and of its own list's triangles' boxes clipped to its region.
// Traversal clips a ray's interval to it on entering the node, which skips
// the empty space the node's region holds beyond its contents (a detailed
// object in a much larger scene leaves regions reaching far past it). One
// work-item per leaf climbs; at each node the first child to arrive stops and
// the second, which knows both children are done, writes the node's box
// (as bvh.cl's climb does over the wide nodes). visits is zero on entry.
#define kClipFraction 0.5f

// The union of the content boxes of node n's two children, each a leaf's
// (leaf_lo, leaf_hi) or a node's (node_lo, node_hi), 3 floats a corner.
inline void children_box(KdNode n, __global const float* leaf_lo, __global const float* leaf_hi,
                         __global const float* node_lo, __global const float* node_hi, float3* lo,
                         float3* hi) {
  uint c[2] = {node_left(n), node_right(n)};
  *lo = (float3)(INFINITY);
  *hi = (float3)(-INFINITY);
  for (uint i = 0; i < 2; ++i) {
    bool leaf = ref_is_leaf(c[i]);
    uint j = ref_index(c[i]);
    *lo = min_finite(*lo, vload3(j, leaf ? leaf_lo : node_lo));
    *hi = max_finite(*hi, vload3(j, leaf ? leaf_hi : node_hi));
  }
}

__kernel void node_content_boxes(__global const float* tris, __global const Grid* grid,
                                 __global KdNode* nodes, __global const uint* leaf_parent,
                                 __global const uint* node_parent, __global const Box* node_region,
                                 __global const uint* node_first, __global const uint* node_refs,
                                 __global const float* leaf_lo, __global const float* leaf_hi,
                                 uint leaf_count, __global uint* visits, __global float* node_lo,
                                 __global float* node_hi) {
  uint leaf = get_global_id(0);
  if (leaf >= leaf_count) return;
  uint p = leaf_parent[leaf];
  uint node = p == kNoParent ? kNoParent : p >> 1;
  while (node != kNoParent) {
    if (!last_arrival(visits, node, 2u)) return;
    float3 lo, hi;
    children_box(nodes[node], leaf_lo, leaf_hi, node_lo, node_hi, &lo, &hi);
    uint end = node_first[node + 1];
    float3 rlo, rhi;
    load_region(node_region, node, &rlo, &rhi);
    clamp_to_root(grid, &rlo, &rhi);
    if (node_first[node] != end) {
      for (uint k = node_first[node]; k < end; ++k) {
        float3 a, b, cc, tlo, thi;
        load_triangle(tris, node_refs[k], &a, &b, &cc);
        triangle_box(a, b, cc, &tlo, &thi);
        lo = min_finite(lo, max_finite(tlo, rlo));
        hi = max_finite(hi, min_finite(thi, rhi));
      }
    }
    vstore3(lo, node, node_lo);
    vstore3(hi, node, node_hi);
    // Worth a clip where the contents leave much of the region empty along
    // some axis: a surface's node holds a sheet, thin across it, in a region
    // as deep as it is wide (clipping only where all three axes shrank cost
    // the dragon's camera rays a fifth more time in the packets).
    if (any(hi - lo < kClipFraction * (rhi - rlo))) nodes[node].right |= kNodeClips;
    node = node_parent[node];
  }
}

// Flags the nodes that hold a list (kNodeHasList in the right word), so that
// traversal reads node_first only for them.
__kernel void mark_node_lists(__global const uint* node_first, uint node_count,
                              __global KdNode* nodes) {
  uint k = get_global_id(0);
  if (k >= node_count) return;
  if (node_first[k + 1] != node_first[k]) nodes[k].right |= kNodeHasList;
}

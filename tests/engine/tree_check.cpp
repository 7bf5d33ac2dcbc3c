// Host-side tree checks; see tree_check.hpp.
#include "tree_check.hpp"

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <sstream>
#include <unordered_set>

namespace pathkd::test {

namespace {

V3 vertex(const HostTree& tree, size_t tri, int i) {
  const float* p = &tree.triangles[9 * tri + 3 * i];
  return {p[0], p[1], p[2]};
}

Tri triangle(const HostTree& tree, size_t tri) {
  return {vertex(tree, tri, 0), vertex(tree, tri, 1), vertex(tree, tri, 2)};
}

std::string box_text(const Box& b) {
  std::ostringstream os;
  os.precision(9);
  os << "[" << b.lo.x << " " << b.lo.y << " " << b.lo.z << "]-[" << b.hi.x << " " << b.hi.y << " "
     << b.hi.z << "]";
  return os.str();
}

std::string tri_text(const Tri& t) {
  std::ostringstream os;
  os.precision(9);
  for (const V3& v : t) os << "(" << v.x << " " << v.y << " " << v.z << ")";
  return os.str();
}

/// A walk of the tree from its root: each leaf's region, the in-order sequence of nodes and
/// leaves, depths; robust against malformed trees (bad indices, cycles).
struct Walk {
  struct Item {
    bool leaf;
    uint32_t index;
  };
  std::vector<Item> in_order;
  std::vector<Box> leaf_region;  // by leaf index
  std::vector<Box> node_region;  // by node index
  std::vector<uint32_t> node_seen, leaf_seen;
  uint32_t max_depth = 0;
  bool malformed = false;
};

Walk walk(const HostTree& tree, TreeReport& report) {
  Walk w;
  const uint32_t leaves = tree.leaf_first.empty() ? 0 : uint32_t(tree.leaf_first.size() - 1);
  w.leaf_region.resize(leaves);
  w.node_region.resize(tree.nodes.size());
  w.node_seen.assign(tree.nodes.size(), 0);
  w.leaf_seen.assign(leaves, 0);
  Box root;
  for (int a = 0; a < 3; ++a) {
    root.lo[a] = tree.bounds_lo[a];
    root.hi[a] = tree.bounds_hi[a];
  }
  // Recursive in-order walk with an explicit bound on depth (a cycle cannot run forever).
  struct Frame {
    uint32_t ref;
    Box region;
    uint32_t depth;
    int state;  // 0: enter, 1: left done
  };
  std::vector<Frame> stack{{tree.root, root, 0, 0}};
  while (!stack.empty()) {
    Frame& f = stack.back();
    const uint32_t index = child_index(f.ref);
    if (child_is_leaf(f.ref)) {
      if (index >= leaves) {
        report.error("child ref " + std::to_string(f.ref) + " names leaf " + std::to_string(index) +
                     " of " + std::to_string(leaves));
        w.malformed = true;
      } else {
        if (w.leaf_seen[index]++ == 0) w.leaf_region[index] = f.region;
        w.in_order.push_back({true, index});
      }
      w.max_depth = std::max(w.max_depth, f.depth);
      stack.pop_back();
      continue;
    }
    if (index >= tree.nodes.size()) {
      report.error("child ref " + std::to_string(f.ref) + " names node " + std::to_string(index) +
                   " of " + std::to_string(tree.nodes.size()));
      w.malformed = true;
      stack.pop_back();
      continue;
    }
    const HostTree::Node& n = tree.nodes[index];
    if (f.state == 0) {
      if (w.node_seen[index]++ > 0) {
        report.error("node " + std::to_string(index) + " is reached twice");
        w.malformed = true;
        stack.pop_back();
        continue;
      }
      if (f.depth >= 200) {
        report.error("tree deeper than 200 internal nodes (cycle?) at node " +
                     std::to_string(index));
        w.malformed = true;
        stack.pop_back();
        continue;
      }
      if (n.axis > 2) {
        report.error("node " + std::to_string(index) + " has axis " + std::to_string(n.axis));
        w.malformed = true;
        stack.pop_back();
        continue;
      }
      f.state = 1;
      w.node_region[index] = f.region;
      Box left = f.region;
      left.hi[int(n.axis)] = std::min(left.hi[int(n.axis)], double(n.plane));
      const uint32_t depth = f.depth + 1;
      stack.push_back({n.left, left, depth, 0});
    } else {
      w.in_order.push_back({false, index});
      Box right = f.region;
      right.lo[int(n.axis)] = std::max(right.lo[int(n.axis)], double(n.plane));
      const uint32_t depth = f.depth + 1;
      const uint32_t ref = n.right;
      stack.pop_back();
      stack.push_back({ref, right, depth, 0});
    }
  }
  return w;
}

/// Engine's quantized coordinate of axis `a` encoded in `code`.
uint64_t decode_axis(const GridView& g, uint64_t code, uint32_t axis) {
  uint64_t q = 0;
  for (uint32_t b = 0; b < g.code_bits && b < 64; ++b) {
    if (g.axis_of_bit[b] == axis && ((code >> b) & 1u)) q |= uint64_t(1) << g.level_of_bit[b];
  }
  return q;
}

// The sub code's 10-bit cell index on axis a (kernels/tree.cl: x at bits 3i + 2, y at 3i + 1,
// z at 3i).
uint32_t sub_axis_value(uint32_t sub, uint32_t a) {
  uint32_t q = 0;
  for (uint32_t i = 0; i < 10; ++i) q |= ((sub >> (3 * i + 2 - a)) & 1u) << i;
  return q;
}

double float_ulp(double x) {
  const float f = float(std::fabs(x));
  return double(std::nextafter(f, INFINITY)) - double(f);
}

Box root_box(const HostTree& tree) {
  Box root;
  for (int a = 0; a < 3; ++a) {
    root.lo[a] = tree.bounds_lo[a];
    root.hi[a] = tree.bounds_hi[a];
  }
  return root;
}

/// The absolute shrink for leaf regions.
double shrink_amount(const HostTree& tree, double shrink_rel) {
  const Box root = root_box(tree);
  double magnitude = 0;
  for (int a = 0; a < 3; ++a)
    magnitude = std::max({magnitude, std::fabs(root.lo[a]), std::fabs(root.hi[a])});
  return shrink_rel * (root.diagonal() + magnitude);
}

/// A leaf region shrunk by `shrink`; false when it has no volume in a non-flat axis (every point
/// of such a slab belongs to a neighbouring leaf too).
bool shrunk_region(Box region, const Box& root, double shrink, Box* out) {
  for (int a = 0; a < 3; ++a) {
    if (region.hi[a] - region.lo[a] > 2 * shrink) {
      region.lo[a] += shrink;
      region.hi[a] -= shrink;
    } else if (root.hi[a] - root.lo[a] > 2 * shrink) {
      return false;
    }
  }
  *out = region;
  return true;
}

}  // namespace

void TreeReport::error(const std::string& message) {
  ++error_count;
  if (errors.size() < 12) errors.push_back(message);
}

std::string TreeReport::text() const {
  std::ostringstream os;
  os << error_count << " tree errors";
  for (const std::string& e : errors) os << "\n  " << e;
  if (error_count > errors.size()) os << "\n  ... and " << error_count - errors.size() << " more";
  return os.str();
}

void check_triangles(const HostTree& tree, const OracleScene& scene, TreeReport& report) {
  if (tree.triangles.size() != 9 * scene.tris.size()) {
    report.error("HostTree::triangles holds " + std::to_string(tree.triangles.size()) +
                 " floats, expected 9 * " + std::to_string(scene.tris.size()));
    return;
  }
  for (size_t t = 0; t < scene.tris.size(); ++t) {
    for (int i = 0; i < 3; ++i) {
      const V3 e = vertex(tree, t, i), o = scene.tris[t][i];
      for (int a = 0; a < 3; ++a) {
        const double tol = 1e-6 * std::max(scene.transform_magnitude[t], std::fabs(o[a]));
        if (!(std::fabs(e[a] - o[a]) <= tol)) {
          std::ostringstream os;
          os.precision(9);
          os << "triangle " << t << " (mesh " << scene.mesh_of[t] << " prim " << scene.prim_of[t]
             << ") vertex " << i << " axis " << a << ": engine " << e[a] << ", expected " << o[a];
          report.error(os.str());
          break;
        }
      }
    }
  }
}

namespace {

// The sub code of sorted key i (triangle id, centre c on axis a, in cell q) against the host's
// quantization on its cell's sub grid (kernels/tree.cl, sub_grid_of: the levels float resolves
// there, at most 10), tolerating a centre within 1e-6 relative of a sub cell boundary.
void check_sub_code(const HostTree& tree, const GridView& g, size_t i, uint64_t id, uint32_t a,
                    double c, uint64_t q, uint32_t sub, TreeReport& report) {
  const float cell = g.cell[a];
  const float lo_f =
      std::clamp(g.origin[a] + float(q) * cell, tree.bounds_lo[a], tree.bounds_hi[a]);
  const float magnitude = std::max(std::fabs(lo_f), std::fabs(lo_f + cell));
  const float ratio = cell / std::max(magnitude * 0x1.0p-21f, FLT_MIN);
  const uint32_t levels = ratio >= 2.0f ? std::min(10u, uint32_t(std::floor(std::log2(ratio)))) : 0;
  const uint32_t got = sub_axis_value(sub, a);
  const uint32_t shift = 10 - levels;
  if ((got & ((1u << shift) - 1)) != 0) {
    report.error("key " + std::to_string(i) + " axis " + std::to_string(a) + ": sub code " +
                 std::to_string(got) + " has bits below its " + std::to_string(levels) + " levels");
    return;
  }
  if (levels == 0) return;
  const double sub_cell = double(cell) / double(1u << levels);
  const double top = double((1u << levels) - 1);
  const double tol = 1e-6 * std::max({std::fabs(c), std::fabs(double(lo_f)), double(cell)});
  const double q_lo = std::clamp(std::floor((c - tol - double(lo_f)) / sub_cell), 0.0, top);
  const double q_hi = std::clamp(std::floor((c + tol - double(lo_f)) / sub_cell), 0.0, top);
  const double value = double(got >> shift);
  if (value < q_lo || value > q_hi) {
    std::ostringstream os;
    os.precision(12);
    os << "triangle " << id << " axis " << a << ": centre " << c << " has sub cell " << value
       << " of its cell [" << lo_f << ", +" << cell << "], the host's is " << q_lo << ".." << q_hi;
    report.error(os.str());
  }
}

}  // namespace

void check_grid_and_keys(const HostTree& tree, const TreeStats& stats,
                         const TreeCheckOptions& options, TreeReport& report) {
  const GridView& g = tree.grid;
  const uint32_t n = stats.triangles;
  if (n == 0) return;
  if (g.code_bits != g.bits[0] + g.bits[1] + g.bits[2]) {
    report.error("grid code_bits " + std::to_string(g.code_bits) + " != sum of bits");
  }
  if (g.code_bits > options.config.max_code_bits) {
    report.error("grid code_bits " + std::to_string(g.code_bits) + " > max_code_bits " +
                 std::to_string(options.config.max_code_bits));
  }
  if (g.code_bits + g.id_bits > 64) report.error("code_bits + id_bits > 64");
  if (g.id_bits < 64 && (uint64_t(1) << g.id_bits) < n) {
    report.error("id_bits " + std::to_string(g.id_bits) + " cannot hold " + std::to_string(n) +
                 " triangle ids");
  }
  for (int a = 0; a < 3; ++a) {
    if (stats.code_bits[a] != g.bits[a]) {
      report.error("stats.code_bits[" + std::to_string(a) + "] " +
                   std::to_string(stats.code_bits[a]) + " != grid.bits " +
                   std::to_string(g.bits[a]));
    }
    if (g.bits[a] > 0 && !(g.cell[a] > 0 && std::isfinite(g.cell[a]))) {
      report.error("grid cell[" + std::to_string(a) + "] = " + std::to_string(g.cell[a]));
    }
    if (!std::isfinite(g.origin[a])) report.error("grid origin not finite");
  }
  // Each axis's bits hold its levels 0 .. bits-1 once, higher code bits holding higher levels.
  {
    int64_t last_level[3] = {-1, -1, -1};
    uint32_t count[3] = {0, 0, 0};
    for (uint32_t b = 0; b < g.code_bits && b < 64; ++b) {
      const uint32_t a = g.axis_of_bit[b];
      if (a > 2) {
        report.error("axis_of_bit[" + std::to_string(b) + "] = " + std::to_string(a));
        return;
      }
      if (int64_t(g.level_of_bit[b]) != last_level[a] + 1) {
        report.error("code bit " + std::to_string(b) + " holds level " +
                     std::to_string(g.level_of_bit[b]) + " of axis " + std::to_string(a) +
                     ", expected level " + std::to_string(last_level[a] + 1));
      }
      last_level[a] = g.level_of_bit[b];
      ++count[a];
    }
    for (int a = 0; a < 3; ++a) {
      if (count[a] != g.bits[a])
        report.error("axis " + std::to_string(a) + " has the wrong bit count");
    }
  }
  if (!options.keys_kept) return;
  const std::vector<uint64_t>& keys = tree.sorted_keys;
  if (keys.size() != n) {
    report.error("sorted_keys holds " + std::to_string(keys.size()) + " keys, expected " +
                 std::to_string(n));
    return;
  }
  const uint64_t id_mask = g.id_bits >= 64 ? ~uint64_t(0) : (uint64_t(1) << g.id_bits) - 1;
  const std::vector<uint32_t>& subs = tree.sorted_subs;
  if (subs.size() != n) {
    report.error("sorted_subs holds " + std::to_string(subs.size()) + " sub codes, expected " +
                 std::to_string(n));
    return;
  }
  // Keys are ordered by (code, sub code, id); sub codes are 0 outside the runs of equal codes
  // longer than a leaf.
  std::vector<uint8_t> in_long_run(n, 0);
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    while (j < n && keys[j] >> g.id_bits == keys[i] >> g.id_bits) ++j;
    if (j - i > leaf_size_of(options.config))
      std::fill(&in_long_run[i], &in_long_run[j - 1] + 1, 1);
    i = j;
  }
  std::vector<uint8_t> seen(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const uint64_t code_now = keys[i] >> g.id_bits;
    if (i > 0) {
      const uint64_t code_before = keys[i - 1] >> g.id_bits;
      const bool ordered =
          code_before < code_now ||
          (code_before == code_now &&
           (subs[i - 1] < subs[i] || (subs[i - 1] == subs[i] && keys[i - 1] < keys[i])));
      if (!ordered)
        report.error("sorted keys not strictly increasing by (code, sub code, id) at " +
                     std::to_string(i));
    }
    if (!in_long_run[i] && subs[i] != 0) {
      report.error("key " + std::to_string(i) + " has sub code " + std::to_string(subs[i]) +
                   " outside a run of equal codes longer than a leaf");
    }
    const uint64_t id = keys[i] & id_mask;
    if (id >= n) {
      report.error("key " + std::to_string(i) + " holds id " + std::to_string(id));
      continue;
    }
    if (seen[id]++)
      report.error("triangle id " + std::to_string(id) + " appears twice in the keys");
    const uint64_t code = g.id_bits >= 64 ? 0 : keys[i] >> g.id_bits;
    if (g.code_bits < 64 && (code >> g.code_bits) != 0) {
      report.error("key " + std::to_string(i) + " has code bits above code_bits");
    }
    if (tree.triangles.size() < 9 * size_t(n)) continue;
    const Tri t = triangle(tree, id);
    for (uint32_t a = 0; a < 3; ++a) {
      // The position quantized is the triangle's bounding-box centre (kernels/morton.cl).
      const int ax = int(a);
      const double c = 0.5 * (std::min({t[0][ax], t[1][ax], t[2][ax]}) +
                              std::max({t[0][ax], t[1][ax], t[2][ax]}));
      const uint64_t q = decode_axis(g, code, a);
      if (g.bits[a] == 0) continue;
      if (in_long_run[i]) check_sub_code(tree, g, i, id, a, c, q, subs[i], report);
      const uint64_t qmax = (uint64_t(1) << g.bits[a]) - 1;
      const double origin = g.origin[a], cell = g.cell[a];
      const double lo = q == 0 ? -INFINITY : origin + double(q) * cell;
      const double hi = q >= qmax ? INFINITY : origin + double(q + 1) * cell;
      const double host_q = std::clamp(std::floor((c - origin) / cell), 0.0, double(qmax));
      if (uint64_t(host_q) == q) continue;
      // A mismatch is tolerated only at a cell boundary, within 1e-6 relative.
      const double tol = 1e-6 * std::max({std::fabs(c), std::fabs(origin),
                                          std::fabs(origin + cell * double(qmax + 1))});
      if (c >= lo - tol && c <= hi + tol) {
        ++report.tolerated_code_mismatches;
      } else {
        std::ostringstream os;
        os.precision(12);
        os << "triangle " << id << " axis " << a << ": centroid " << c << " quantizes to " << host_q
           << " on the host, engine code says " << q << " (cell [" << lo << ", " << hi << "])";
        report.error(os.str());
      }
    }
  }
}

void check_structure(const HostTree& tree, const TreeStats& stats, const TreeCheckOptions& options,
                     TreeReport& report) {
  const uint32_t n = stats.triangles;
  if (tree.triangles.size() != 9 * size_t(n)) {
    report.error("triangles holds " + std::to_string(tree.triangles.size()) + " floats for " +
                 std::to_string(n) + " triangles");
  }
  if (stats.references != tree.refs.size()) {
    report.error("stats.references " + std::to_string(stats.references) + " != refs.size() " +
                 std::to_string(tree.refs.size()));
  }
  if (stats.oversized != tree.node_lists.size()) {
    report.error("stats.oversized " + std::to_string(stats.oversized) +
                 " != node-list references " + std::to_string(tree.node_lists.size()));
  }
  if (n == 0) {
    if (!tree.refs.empty() || !tree.node_lists.empty()) report.error("empty scene with references");
    return;
  }
  // Node and leaf slots may outnumber the tree reached from the root (collapsed subtrees).
  const uint32_t leaves = tree.leaf_first.empty() ? 0 : uint32_t(tree.leaf_first.size() - 1);
  if (leaves == 0) {
    report.error("no leaf slots for " + std::to_string(n) + " triangles");
    return;
  }

  if (tree.leaf_first[0] != 0 || tree.leaf_first.back() != tree.refs.size()) {
    report.error("leaf_first does not span refs");
  }
  for (uint32_t k = 0; k < leaves; ++k) {
    if (tree.leaf_first[k] > tree.leaf_first[k + 1]) {
      report.error("leaf_first decreases at leaf " + std::to_string(k));
      return;
    }
  }
  if (tree.leaf_first.back() > tree.refs.size()) return;
  // Root bounds hold every triangle.
  for (size_t i = 0; i + 2 < tree.triangles.size(); i += 3) {
    for (int a = 0; a < 3; ++a) {
      if (!(tree.triangles[i + a] >= tree.bounds_lo[a] &&
            tree.triangles[i + a] <= tree.bounds_hi[a])) {
        report.error("vertex of triangle " + std::to_string(i / 9) + " outside the root bounds");
        i = tree.triangles.size();
        break;
      }
    }
  }
  Walk w = walk(tree, report);
  uint32_t reached_nodes = 0, reached_leaves = 0;
  for (uint32_t k = 0; k < tree.nodes.size(); ++k) reached_nodes += w.node_seen[k] > 0;
  for (uint32_t k = 0; k < leaves; ++k) {
    if (w.leaf_seen[k] > 1) {
      report.error("leaf " + std::to_string(k) + " is reached " + std::to_string(w.leaf_seen[k]) +
                   " times");
    }
    if (w.leaf_seen[k] == 0 && tree.leaf_first[k] != tree.leaf_first[k + 1]) {
      report.error("unreached leaf slot " + std::to_string(k) + " holds " +
                   std::to_string(tree.leaf_first[k + 1] - tree.leaf_first[k]) + " references");
    }
    reached_leaves += w.leaf_seen[k] > 0;
  }
  if (!w.malformed) {
    if (reached_nodes != stats.nodes) {
      report.error("stats.nodes " + std::to_string(stats.nodes) +
                   " != nodes reached from the root " + std::to_string(reached_nodes));
    }
    if (reached_leaves != stats.leaves) {
      report.error("stats.leaves " + std::to_string(stats.leaves) +
                   " != leaves reached from the root " + std::to_string(reached_leaves));
    }
    if (reached_nodes + 1 != reached_leaves) {
      report.error(std::to_string(reached_nodes) + " nodes and " + std::to_string(reached_leaves) +
                   " leaves reached: not a proper binary tree");
    }
  }
  if (w.max_depth > 64) report.error("depth " + std::to_string(w.max_depth) + " > 64");
  if (!w.malformed && w.max_depth != stats.max_depth) {
    report.error("stats.max_depth " + std::to_string(stats.max_depth) + " != walked depth " +
                 std::to_string(w.max_depth));
  }
  // Planes inside their node's closed region: recompute regions top-down.
  if (!w.malformed) {
    struct Item {
      uint32_t ref;
      Box region;
    };
    Box root;
    for (int a = 0; a < 3; ++a) {
      root.lo[a] = tree.bounds_lo[a];
      root.hi[a] = tree.bounds_hi[a];
    }
    std::vector<Item> stack{{tree.root, root}};
    while (!stack.empty()) {
      Item it = stack.back();
      stack.pop_back();
      if (child_is_leaf(it.ref)) continue;
      const HostTree::Node& nd = tree.nodes[child_index(it.ref)];
      const int a = int(nd.axis);
      if (!(nd.plane >= it.region.lo[a] && nd.plane <= it.region.hi[a])) {
        std::ostringstream os;
        os.precision(9);
        os << "node " << child_index(it.ref) << " plane " << nd.plane << " (axis " << a
           << ") outside its region " << box_text(it.region);
        report.error(os.str());
      }
      Box l = it.region, r = it.region;
      l.hi[a] = std::min(l.hi[a], double(nd.plane));
      r.lo[a] = std::max(r.lo[a], double(nd.plane));
      stack.push_back({nd.left, l});
      stack.push_back({nd.right, r});
    }
  }
  // References: ids in range, no duplicates in a leaf, bounded per triangle, oversized
  // unreferenced.
  std::vector<uint32_t> per_tri(n, 0);
  for (uint32_t k = 0; k < leaves; ++k) {
    std::vector<uint32_t> ids(tree.refs.begin() + tree.leaf_first[k],
                              tree.refs.begin() + tree.leaf_first[k + 1]);
    std::sort(ids.begin(), ids.end());
    for (size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] >= n) {
        report.error("leaf " + std::to_string(k) + " references triangle " +
                     std::to_string(ids[i]));
        continue;
      }
      if (i > 0 && ids[i] == ids[i - 1]) {
        report.error("leaf " + std::to_string(k) + " references triangle " +
                     std::to_string(ids[i]) + " twice");
        continue;
      }
      ++per_tri[ids[i]];
    }
  }
  // Node lists: one per node, ids in range, no duplicates in a list; a triangle's pieces (its
  // leaves and list nodes) bounded.
  std::vector<uint32_t> per_tri_nodes(n, 0);
  if (tree.node_list_first.size() != tree.nodes.size() + 1 ||
      tree.node_list_first.back() != tree.node_lists.size()) {
    report.error("node list table does not span the node lists");
  } else {
    for (size_t k = 0; k < tree.nodes.size(); ++k) {
      std::vector<uint32_t> ids(tree.node_lists.begin() + tree.node_list_first[k],
                                tree.node_lists.begin() + tree.node_list_first[k + 1]);
      std::sort(ids.begin(), ids.end());
      for (size_t i = 0; i < ids.size(); ++i) {
        if (ids[i] >= n || (i > 0 && ids[i] == ids[i - 1])) {
          report.error("node " + std::to_string(k) + " lists triangle " + std::to_string(ids[i]) +
                       " out of range or twice");
          continue;
        }
        ++per_tri_nodes[ids[i]];
      }
    }
  }
  for (uint32_t t = 0; t < n; ++t) {
    // Every triangle stays in its home leaf (the leaf of its own code).
    if (per_tri[t] == 0) {
      report.error("triangle " + std::to_string(t) + " is referenced by no leaf");
    }
    if (per_tri_nodes[t] > 0 &&
        per_tri[t] + per_tri_nodes[t] > options.config.max_leaves_per_triangle + 1) {
      report.error("triangle " + std::to_string(t) + " is stored " +
                   std::to_string(per_tri[t] + per_tri_nodes[t]) + " times (leaves and nodes)");
    }
    if (per_tri[t] > options.config.max_leaves_per_triangle) {
      report.error("triangle " + std::to_string(t) + " is referenced by " +
                   std::to_string(per_tri[t]) + " leaves > max_leaves_per_triangle " +
                   std::to_string(options.config.max_leaves_per_triangle));
    }
  }
}

void check_radix_tree(const HostTree& tree, const TreeStats& stats, const TreeCheckOptions& options,
                      TreeReport& report) {
  const BuildConfig& config = options.config;
  const double shrink = shrink_amount(tree, options.shrink_rel);
  const uint32_t n = stats.triangles;
  const GridView& g = tree.grid;
  if (n == 0 || tree.sorted_keys.size() != n || g.id_bits >= 64) return;
  if (tree.sorted_subs.size() != n) return;  // check_grid_and_keys reports
  // The runs: of distinct (code, sub code).
  std::vector<uint64_t> codes;
  std::vector<uint32_t> run_subs;
  std::vector<uint32_t> first_key;  // first key index of each run, plus n
  for (uint32_t i = 0; i < n; ++i) {
    const uint64_t c = tree.sorted_keys[i] >> g.id_bits;
    const uint32_t sub = tree.sorted_subs[i];
    if (codes.empty() || codes.back() != c || run_subs.back() != sub) {
      codes.push_back(c);
      run_subs.push_back(sub);
      first_key.push_back(i);
    }
  }
  first_key.push_back(n);
  TreeReport scratch;
  Walk w = walk(tree, scratch);
  if (w.malformed || w.in_order.size() % 2 == 0) return;  // check_structure reports
  std::unordered_set<uint64_t> oversized(tree.node_lists.begin(), tree.node_lists.end());
  const uint64_t id_mask = (uint64_t(1) << g.id_bits) - 1;
  // Expected (axis, plane) of the split between runs a and a + 1: at their codes' highest
  // differing bit (its cell boundary), or, in a run of equal codes, at their sub codes' (that
  // sub cell boundary in the code's cell; bit numbered below the code's bits, as the kd_split_bit
  // of kernels/tree.cl).
  auto split_of = [&](size_t a, uint32_t* axis, double* plane, uint32_t* bit) {
    if (codes[a] != codes[a + 1]) {
      const uint64_t x = codes[a] ^ codes[a + 1];
      const uint32_t code_bit = 63 - uint32_t(std::countl_zero(x));
      *bit = 30 + code_bit;
      *axis = g.axis_of_bit[code_bit];
      const uint32_t level = g.level_of_bit[code_bit];
      const uint64_t q = (decode_axis(g, codes[a + 1], *axis) >> level) << level;
      *plane = double(g.origin[*axis]) + double(q) * double(g.cell[*axis]);
      return;
    }
    *bit = 31 - uint32_t(std::countl_zero(run_subs[a] ^ run_subs[a + 1]));
    *axis = 2 - *bit % 3;
    const uint32_t level = *bit / 3;
    const uint32_t q = (sub_axis_value(run_subs[a + 1], *axis) >> level) << level;
    const double k = double(decode_axis(g, codes[a + 1], *axis));
    *plane = double(g.origin[*axis]) + k * double(g.cell[*axis]) +
             double(q) * double(g.cell[*axis]) / 1024.0;
  };
  // In-order, the tree alternates leaf, node, leaf, ...; each leaf covers consecutive runs,
  // and the node after it splits the last of them from the next one. Inside a
  // collapsed leaf every split is below its neighbours' bits, so the node's pair is the first
  // later pair with the node's axis and plane.
  size_t next_code = 0;  // first run of the current leaf
  for (size_t pos = 0; pos < w.in_order.size(); pos += 2) {
    const Walk::Item& leaf = w.in_order[pos];
    if (!leaf.leaf || (pos + 1 < w.in_order.size() && w.in_order[pos + 1].leaf)) {
      report.error("in-order position " + std::to_string(pos) + " is not alternating leaf/node");
      return;
    }
    size_t last = codes.size() - 1;  // last run of this leaf
    if (pos + 1 < w.in_order.size()) {
      const HostTree::Node& nd = tree.nodes[w.in_order[pos + 1].index];
      bool found = false;
      for (size_t a = next_code; a + 1 < codes.size(); ++a) {
        uint32_t axis, bit;
        double plane;
        split_of(a, &axis, &plane, &bit);
        const double tol =
            4 * float_ulp(std::max(std::fabs(plane), std::fabs(double(g.origin[axis])))) +
            1e-6 * double(g.cell[axis]);
        if (axis == nd.axis && std::fabs(double(nd.plane) - plane) <= tol) {
          last = a;
          found = true;
          break;
        }
      }
      if (!found) {
        std::ostringstream os;
        os.precision(10);
        uint32_t axis = 0, bit = 0;
        double plane = 0;
        if (next_code + 1 < codes.size()) split_of(next_code, &axis, &plane, &bit);
        os << "node " << w.in_order[pos + 1].index << " (axis " << nd.axis << ", plane " << nd.plane
           << ") after run " << next_code
           << " matches no later split of adjacent codes; the next pair splits axis " << axis
           << " at " << plane << " (bit " << bit << ")";
        report.error(os.str());
        return;
      }
    }
    // The leaf references every triangle whose code lies in its run.
    std::unordered_set<uint32_t> refs(tree.refs.begin() + tree.leaf_first[leaf.index],
                                      tree.refs.begin() + tree.leaf_first[leaf.index + 1]);
    const uint32_t run_tris = first_key[last + 1] - first_key[next_code];
    if (last > next_code && run_tris > leaf_size_of(config)) {
      report.error("leaf " + std::to_string(leaf.index) + " covers runs " +
                   std::to_string(next_code) + ".." + std::to_string(last) + " holding " +
                   std::to_string(run_tris) + " triangles > max_leaf_size " +
                   std::to_string(leaf_size_of(config)));
    }
    // (A triangle's box centre need not lie on the triangle: only those whose surface overlaps
    // the leaf's region are required.)
    Box region;
    const bool solid = shrunk_region(w.leaf_region[leaf.index], root_box(tree), shrink, &region);
    for (uint32_t key = first_key[next_code]; solid && key < first_key[last + 1]; ++key) {
      const uint32_t id = uint32_t(tree.sorted_keys[key] & id_mask);
      if (!refs.count(id) && !oversized.count(id) &&
          triangle_box_overlap(triangle(tree, id), region)) {
        report.error("leaf " + std::to_string(leaf.index) + " (runs " + std::to_string(next_code) +
                     ".." + std::to_string(last) + ") does not reference triangle " +
                     std::to_string(id) + " of its codes");
      }
    }
    next_code = last + 1;
  }
  if (next_code != codes.size()) {
    report.error("the tree's leaves cover " + std::to_string(next_code) + " of " +
                 std::to_string(codes.size()) + " runs");
  }
}

namespace {

// A float box, as the device computes content boxes.
struct FBox {
  float lo[3] = {INFINITY, INFINITY, INFINITY};
  float hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  bool empty() const { return !(lo[0] <= hi[0] && lo[1] <= hi[1] && lo[2] <= hi[2]); }
  void grow(const FBox& b) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], b.lo[a]);
      hi[a] = std::max(hi[a], b.hi[a]);
    }
  }
  bool holds(const FBox& b) const {
    if (b.empty()) return true;
    for (int a = 0; a < 3; ++a)
      if (b.lo[a] < lo[a] || b.hi[a] > hi[a]) return false;
    return true;
  }
};

FBox stored_box(const std::vector<float>& boxes, size_t k) {
  FBox b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = boxes[6 * k + size_t(a)];
    b.hi[a] = boxes[6 * k + 3 + size_t(a)];
  }
  return b;
}

// Triangle (global id) `id`'s box clipped to `region`, in float (kernels/references.cl).
FBox clipped_triangle_box(const HostTree& tree, uint32_t id, const FBox& region) {
  FBox b;
  for (int a = 0; a < 3; ++a) {
    float lo = INFINITY, hi = -INFINITY;
    for (int v = 0; v < 3; ++v) {
      const float x = tree.triangles[size_t(id) * 9 + size_t(v) * 3 + size_t(a)];
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    b.lo[a] = std::max(lo, region.lo[a]);
    b.hi[a] = std::min(hi, region.hi[a]);
  }
  return b;
}

std::string fbox_text(const FBox& b) {
  std::ostringstream os;
  os.precision(9);
  os << "[" << b.lo[0] << " " << b.lo[1] << " " << b.lo[2] << " | " << b.hi[0] << " " << b.hi[1]
     << " " << b.hi[2] << "]";
  return os.str();
}

}  // namespace

void check_content_boxes(const HostTree& tree, TreeReport& report) {
  const size_t leaves = tree.leaf_first.empty() ? 0 : tree.leaf_first.size() - 1;
  if (tree.leaf_boxes.size() != 6 * leaves || tree.triangles.empty()) return;
  const bool with_nodes = tree.node_boxes.size() == 6 * tree.nodes.size() && !tree.nodes.empty();
  FBox root;
  std::copy(std::begin(tree.bounds_lo), std::end(tree.bounds_lo), root.lo);
  std::copy(std::begin(tree.bounds_hi), std::end(tree.bounds_hi), root.hi);
  // Any order: a node's expected box comes from its children's stored boxes and its list.
  struct Item {
    uint32_t ref;
    FBox region;
  };
  std::vector<Item> stack{{tree.root, root}};
  size_t visited = 0;
  while (!stack.empty() && visited++ < 4 * (tree.nodes.size() + leaves) + 4) {
    const Item it = stack.back();
    stack.pop_back();
    const uint32_t index = child_index(it.ref);
    if (child_is_leaf(it.ref)) {
      if (index >= leaves) return;  // check_structure reports
      const FBox stored = stored_box(tree.leaf_boxes, index);
      for (uint32_t k = tree.leaf_first[index]; k < tree.leaf_first[index + 1]; ++k) {
        const FBox piece = clipped_triangle_box(tree, tree.refs[k], it.region);
        if (!stored.holds(piece)) {
          report.error("leaf " + std::to_string(index) + " content box " + fbox_text(stored) +
                       " misses triangle " + std::to_string(tree.refs[k]) + "'s piece " +
                       fbox_text(piece));
          break;
        }
      }
      continue;
    }
    if (index >= tree.nodes.size()) return;
    const HostTree::Node& n = tree.nodes[index];
    if (n.axis > 2) return;
    FBox left = it.region, right = it.region;
    left.hi[n.axis] = n.plane;
    right.lo[n.axis] = n.plane;
    stack.push_back({n.left, left});
    stack.push_back({n.right, right});
    if (!with_nodes) continue;
    FBox expected;
    for (uint32_t c : {n.left, n.right}) {
      const std::vector<float>& boxes = child_is_leaf(c) ? tree.leaf_boxes : tree.node_boxes;
      if (6 * size_t(child_index(c)) + 6 > boxes.size()) return;
      expected.grow(stored_box(boxes, child_index(c)));
    }
    for (uint32_t k = tree.node_list_first[index]; k < tree.node_list_first[index + 1]; ++k)
      expected.grow(clipped_triangle_box(tree, tree.node_lists[k], it.region));
    const FBox stored = stored_box(tree.node_boxes, index);
    if (!stored.holds(expected)) {
      report.error("node " + std::to_string(index) + " content box " + fbox_text(stored) +
                   " does not hold its contents " + fbox_text(expected));
    }
    if (n.clips) {
      ++report.clipping_nodes;
      bool thin = false;
      for (int a = 0; a < 3; ++a)
        thin = thin || stored.hi[a] - stored.lo[a] < 0.5f * (it.region.hi[a] - it.region.lo[a]);
      if (!thin) {
        report.error("node " + std::to_string(index) + " clips, but its content box " +
                     fbox_text(stored) + " is not under half its region on any axis");
      }
    }
  }
}

bool triangle_box_overlap(const Tri& tri, const Box& box) {
  const V3 c = 0.5 * (box.lo + box.hi);
  const V3 h = 0.5 * (box.hi - box.lo);
  const V3 v[3] = {tri[0] - c, tri[1] - c, tri[2] - c};
  // Box axes.
  for (int a = 0; a < 3; ++a) {
    const double mn = std::min({v[0][a], v[1][a], v[2][a]});
    const double mx = std::max({v[0][a], v[1][a], v[2][a]});
    if (mn > h[a] || mx < -h[a]) return false;
  }
  auto separated = [&](V3 axis) {
    const double p0 = dot(v[0], axis), p1 = dot(v[1], axis), p2 = dot(v[2], axis);
    const double r = h.x * std::fabs(axis.x) + h.y * std::fabs(axis.y) + h.z * std::fabs(axis.z);
    return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
  };
  // Triangle normal.
  const V3 e[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  if (separated(cross(e[0], e[1]))) return false;
  // Edge x box axis.
  const V3 unit[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const V3& ed : e) {
    for (const V3& u : unit) {
      if (separated(cross(ed, u))) return false;
    }
  }
  return true;
}

void check_references(const HostTree& tree, const TreeCheckOptions& options, TreeReport& report) {
  const size_t n = tree.triangles.size() / 9;
  if (n == 0 || tree.leaf_first.size() < 2) return;
  TreeReport scratch;
  Walk w = walk(tree, scratch);
  if (w.malformed) return;
  const Box root = root_box(tree);
  const double shrink = shrink_amount(tree, options.shrink_rel);
  std::vector<Tri> tris(n);
  std::vector<Box> boxes(n);
  for (size_t t = 0; t < n; ++t) {
    tris[t] = triangle(tree, t);
    for (const V3& v : tris[t]) boxes[t].grow(v);
  }
  // The node lists on each leaf's path from the root: a ray entering the leaf has entered those
  // nodes and tested their triangles.
  const size_t leaf_count = tree.leaf_first.size() - 1;
  std::vector<std::vector<uint32_t>> path_lists(leaf_count);
  if (tree.node_list_first.size() == tree.nodes.size() + 1) {
    std::vector<std::pair<uint32_t, std::vector<uint32_t>>> stack{{tree.root, {}}};
    while (!stack.empty()) {
      auto [ref, lists] = std::move(stack.back());
      stack.pop_back();
      const uint32_t index = child_index(ref);
      if (child_is_leaf(ref)) {
        if (index < leaf_count) path_lists[index] = lists;
        continue;
      }
      if (index >= tree.nodes.size()) continue;
      if (tree.node_list_first[index + 1] > tree.node_list_first[index]) lists.push_back(index);
      stack.push_back({tree.nodes[index].left, lists});
      stack.push_back({tree.nodes[index].right, lists});
    }
  }
  std::vector<uint8_t> in_leaf(n, 0);
  // Leaves each triangle touches, regions grown (check_oversized_rule).
  std::vector<uint32_t> touched(n, 0);
  for (uint32_t k = 0; options.check_oversized_rule && k + 1 < tree.leaf_first.size(); ++k) {
    if (w.leaf_seen[k] == 0) continue;
    Box grown = w.leaf_region[k];
    for (int a = 0; a < 3; ++a) {
      grown.lo[a] = std::max(grown.lo[a], root.lo[a]) - shrink;
      grown.hi[a] = std::min(grown.hi[a], root.hi[a]) + shrink;
    }
    for (size_t t = 0; t < n; ++t) {
      if (triangle_box_overlap(tris[t], grown)) ++touched[t];
    }
  }
  if (options.check_oversized_rule) {
    // No reference without a touch: every triangle a leaf or a node's list holds touches its
    // region, grown by far more than the build's tolerances (1e-5 of the scene's size).
    const double margin = shrink_amount(tree, 1e-5);
    // The triangles ids[first .. last) held by `what` (a leaf or a node) with region `region`.
    auto check_held = [&](const std::string& what, Box region, const std::vector<uint32_t>& ids,
                          uint32_t first, uint32_t last) {
      const std::string text = box_text(region);
      for (int a = 0; a < 3; ++a) {
        region.lo[a] = std::max(region.lo[a], root.lo[a]) - margin;
        region.hi[a] = std::min(region.hi[a], root.hi[a]) + margin;
      }
      for (uint32_t i = first; i < last; ++i) {
        const uint32_t t = ids[i];
        if (t < n && !triangle_box_overlap(tris[t], region)) {
          report.error(what + " " + text + " holds triangle " + std::to_string(t) + " " +
                       tri_text(tris[t]) + ", which does not touch it");
        }
      }
    };
    for (uint32_t k = 0; k + 1 < tree.leaf_first.size(); ++k) {
      if (w.leaf_seen[k] == 0) continue;
      check_held("leaf " + std::to_string(k), w.leaf_region[k], tree.refs, tree.leaf_first[k],
                 tree.leaf_first[k + 1]);
    }
    for (uint32_t j = 0;
         tree.node_list_first.size() == tree.nodes.size() + 1 && j < tree.nodes.size(); ++j) {
      if (w.node_seen[j] == 0) continue;
      check_held("node " + std::to_string(j), w.node_region[j], tree.node_lists,
                 tree.node_list_first[j], tree.node_list_first[j + 1]);
    }
    for (uint32_t t :
         std::unordered_set<uint32_t>(tree.node_lists.begin(), tree.node_lists.end())) {
      if (t < n && touched[t] <= options.config.max_leaves_per_triangle) {
        report.error("triangle " + std::to_string(t) + " " + tri_text(tris[t]) +
                     " is on node lists but touches " + std::to_string(touched[t]) +
                     " leaves <= max_leaves_per_triangle " +
                     std::to_string(options.config.max_leaves_per_triangle));
      }
    }
  }
  for (uint32_t k = 0; k + 1 < tree.leaf_first.size(); ++k) {
    if (w.leaf_seen[k] == 0) continue;
    Box region;
    if (!shrunk_region(w.leaf_region[k], root, shrink, &region)) continue;
    ++report.leaves_checked;
    for (uint32_t i = tree.leaf_first[k]; i < tree.leaf_first[k + 1]; ++i) {
      if (tree.refs[i] < n) in_leaf[tree.refs[i]] = 1;
    }
    for (uint32_t node : path_lists[k]) {
      for (uint32_t i = tree.node_list_first[node]; i < tree.node_list_first[node + 1]; ++i) {
        if (tree.node_lists[i] < n) in_leaf[tree.node_lists[i]] = 1;
      }
    }
    for (size_t t = 0; t < n; ++t) {
      const Box& b = boxes[t];
      if (b.lo.x > region.hi.x || b.hi.x < region.lo.x || b.lo.y > region.hi.y ||
          b.hi.y < region.lo.y || b.lo.z > region.hi.z || b.hi.z < region.lo.z) {
        continue;
      }
      if (!triangle_box_overlap(tris[t], region)) continue;
      ++report.exact_overlap_pairs;
      if (!in_leaf[t]) {
        report.error("leaf " + std::to_string(k) + " region " + box_text(w.leaf_region[k]) +
                     " overlaps triangle " + std::to_string(t) + " " + tri_text(tris[t]) +
                     " but does not reference it");
      }
    }
    for (uint32_t i = tree.leaf_first[k]; i < tree.leaf_first[k + 1]; ++i) {
      if (tree.refs[i] < n) in_leaf[tree.refs[i]] = 0;
    }
    for (uint32_t node : path_lists[k]) {
      for (uint32_t i = tree.node_list_first[node]; i < tree.node_list_first[node + 1]; ++i) {
        if (tree.node_lists[i] < n) in_leaf[tree.node_lists[i]] = 0;
      }
    }
  }
}

void check_centroid_leaves(const HostTree& tree, TreeReport& report) {
  const size_t n = tree.triangles.size() / 9;
  if (n == 0 || tree.leaf_first.size() < 2) return;
  TreeReport scratch;
  if (walk(tree, scratch).malformed) return;
  std::unordered_set<uint32_t> oversized(tree.node_lists.begin(), tree.node_lists.end());
  std::vector<uint32_t> stack;
  for (uint32_t t = 0; t < n; ++t) {
    if (oversized.count(t)) continue;
    const Tri tri = triangle(tree, t);
    const V3 c = (1.0 / 3.0) * (tri[0] + tri[1] + tri[2]);
    bool found = false;
    stack.assign(1, tree.root);
    while (!stack.empty() && !found) {
      const uint32_t ref = stack.back();
      stack.pop_back();
      if (child_is_leaf(ref)) {
        const uint32_t k = child_index(ref);
        found = std::find(tree.refs.begin() + tree.leaf_first[k],
                          tree.refs.begin() + tree.leaf_first[k + 1],
                          t) != tree.refs.begin() + tree.leaf_first[k + 1];
        continue;
      }
      const HostTree::Node& nd = tree.nodes[child_index(ref)];
      const double x = c[int(nd.axis)];
      if (x <= nd.plane) stack.push_back(nd.left);
      if (x >= nd.plane) stack.push_back(nd.right);
    }
    if (!found) {
      report.error("no leaf containing the centroid of triangle " + std::to_string(t) + " " +
                   tri_text(tri) + " references it");
    }
  }
}

void count_reachable(const HostTree& tree, uint32_t* nodes, uint32_t* leaves) {
  TreeReport scratch;
  const Walk w = walk(tree, scratch);
  *nodes = *leaves = 0;
  for (uint32_t s : w.node_seen) *nodes += s > 0;
  for (uint32_t s : w.leaf_seen) *leaves += s > 0;
}

TreeReport check_tree(const HostTree& tree, const TreeStats& stats, const OracleScene& scene,
                      const TreeCheckOptions& options) {
  TreeReport report;
  check_triangles(tree, scene, report);
  check_grid_and_keys(tree, stats, options, report);
  check_structure(tree, stats, options, report);
  if (options.keys_kept) check_radix_tree(tree, stats, options, report);
  check_content_boxes(tree, report);
  check_centroid_leaves(tree, report);
  if (options.exhaustive_refs) check_references(tree, options, report);
  return report;
}

std::vector<std::pair<uint32_t, float>> tree_planes(const HostTree& tree) {
  // Breadth first from the root, so that the first planes are the widest.
  std::vector<std::pair<uint32_t, float>> planes;
  std::vector<uint32_t> level{tree.root}, next;
  while (!level.empty()) {
    next.clear();
    for (uint32_t ref : level) {
      if (child_is_leaf(ref) || child_index(ref) >= tree.nodes.size()) continue;
      const HostTree::Node& n = tree.nodes[child_index(ref)];
      planes.emplace_back(n.axis, n.plane);
      next.push_back(n.left);
      next.push_back(n.right);
    }
    level.swap(next);
  }
  return planes;
}

}  // namespace pathkd::test

#include "bvh_check.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace pathkd::test {

namespace {

constexpr uint32_t kEmpty = 0xFFFFFFFFu;

bool is_leaf(uint32_t ref) { return ref & 1u; }
uint32_t index_of(uint32_t ref) { return ref >> 1; }

/// Does child slot i of node `n` hold the point?
bool holds(const HostBvh::Node& n, int i, const float* p) {
  for (int a = 0; a < 3; ++a) {
    if (!(p[a] >= n.lo[a][i] && p[a] <= n.hi[a][i])) return false;
  }
  return true;
}

}  // namespace

TreeReport check_bvh(const HostBvh& bvh, const TreeStats& stats, const OracleScene& scene) {
  TreeReport report;
  const uint32_t n = stats.triangles;
  if (stats.structure != Structure::kBvh) report.error("stats say the frame is not a BVH");
  if (stats.references != n) {
    report.error("references " + std::to_string(stats.references) + " != triangles " +
                 std::to_string(n));
  }
  if (n == 0) return report;
  // The triangles, against the oracle's world-space ones.
  if (bvh.triangles.size() != size_t(n) * 9 || scene.tris.size() != n) {
    report.error("triangle arrays have the wrong size");
    return report;
  }
  for (uint32_t t = 0; t < n; ++t) {
    for (int v = 0; v < 3; ++v) {
      for (int a = 0; a < 3; ++a) {
        const double want = scene.tris[t][v][a];
        const double got = bvh.triangles[size_t(t) * 9 + size_t(v) * 3 + size_t(a)];
        const double tol = 1e-6 * (std::fabs(want) + scene.transform_magnitude[t]) + 1e-30;
        if (std::fabs(got - want) > tol) {
          report.error("triangle " + std::to_string(t) + " vertex " + std::to_string(v) +
                       " differs from the scene");
          v = 3;
          break;
        }
      }
    }
  }
  // Leaves partition the sorted triangles; sorted ids are a permutation.
  const uint32_t leaves = uint32_t(bvh.leaf_first.size()) - 1;
  if (bvh.leaf_first.empty() || bvh.leaf_first.front() != 0 || bvh.leaf_first.back() != n) {
    report.error("leaf ranges do not span the sorted triangles");
    return report;
  }
  for (uint32_t k = 0; k < leaves; ++k) {
    if (bvh.leaf_first[k] >= bvh.leaf_first[k + 1]) {
      report.error("leaf " + std::to_string(k) + " is empty or out of order");
    }
  }
  std::vector<uint8_t> seen_id(n, 0);
  for (uint32_t id : bvh.sorted_ids) {
    if (id >= n || seen_id[id]++) {
      report.error("sorted ids are not a permutation (id " + std::to_string(id) + ")");
      break;
    }
  }
  if (stats.leaves != leaves) report.error("stats.leaves differs from the leaf table");
  if (stats.nodes != bvh.nodes.size()) report.error("stats.nodes differs from the node count");
  if (!report.ok()) return report;

  // Walk from the root: each node and leaf once, boxes holding what is below.
  std::vector<uint8_t> node_seen(bvh.nodes.size(), 0), leaf_seen(leaves, 0);
  struct Item {
    uint32_t ref;
    uint32_t depth;
  };
  std::vector<Item> stack{{bvh.root, 0}};
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    const uint32_t idx = index_of(it.ref);
    if (is_leaf(it.ref)) {
      if (idx >= leaves || leaf_seen[idx]++) {
        report.error("leaf " + std::to_string(idx) + " reached twice or out of range");
      }
      continue;
    }
    if (idx >= bvh.nodes.size() || node_seen[idx]++) {
      report.error("node " + std::to_string(idx) + " reached twice or out of range");
      continue;
    }
    if (it.depth > 64) {
      report.error("deeper than 64 wide nodes");
      continue;
    }
    const HostBvh::Node& node = bvh.nodes[idx];
    uint32_t used = 0;
    for (int i = 0; i < 4; ++i) {
      const uint32_t c = node.child[i];
      if (c == kEmpty) {
        if (!(node.lo[0][i] == INFINITY && node.hi[0][i] == INFINITY)) {
          report.error("node " + std::to_string(idx) + " slot " + std::to_string(i) +
                       " is empty but its box is not");
        }
        continue;
      }
      ++used;
      if (is_leaf(c)) {
        const uint32_t k = index_of(c);
        if (k >= leaves) continue;  // reported when popped
        for (uint32_t r = bvh.leaf_first[k]; r < bvh.leaf_first[k + 1]; ++r) {
          const float* tri = &bvh.triangles[size_t(bvh.sorted_ids[r]) * 9];
          for (int v = 0; v < 3; ++v) {
            if (!holds(node, i, tri + 3 * v)) {
              report.error("node " + std::to_string(idx) + " slot " + std::to_string(i) +
                           " does not hold triangle " + std::to_string(bvh.sorted_ids[r]) +
                           " of leaf " + std::to_string(k));
              v = 3;
            }
          }
        }
      } else if (index_of(c) < bvh.nodes.size()) {
        const HostBvh::Node& child = bvh.nodes[index_of(c)];
        for (int j = 0; j < 4; ++j) {
          if (child.child[j] == kEmpty) continue;
          const float lo[3] = {child.lo[0][j], child.lo[1][j], child.lo[2][j]};
          const float hi[3] = {child.hi[0][j], child.hi[1][j], child.hi[2][j]};
          if (!holds(node, i, lo) || !holds(node, i, hi)) {
            report.error("node " + std::to_string(idx) + " slot " + std::to_string(i) +
                         " does not hold the boxes of node " + std::to_string(index_of(c)));
            break;
          }
        }
      }
      stack.push_back({c, it.depth + 1});
    }
    if (used < 2 && !(used == 1 && it.ref == bvh.root)) {
      report.error("node " + std::to_string(idx) + " has " + std::to_string(used) + " children");
    }
  }
  for (uint32_t k = 0; k < leaves; ++k) {
    if (!leaf_seen[k]) report.error("leaf " + std::to_string(k) + " is not reached");
  }
  for (size_t j = 0; j < node_seen.size(); ++j) {
    if (!node_seen[j]) report.error("node " + std::to_string(j) + " is not reached");
  }
  return report;
}

std::vector<std::pair<uint32_t, float>> bvh_planes(const HostBvh& bvh) {
  std::vector<std::pair<uint32_t, float>> planes;
  std::vector<uint32_t> level{bvh.root}, next;
  while (!level.empty()) {
    next.clear();
    for (uint32_t ref : level) {
      if (is_leaf(ref) || index_of(ref) >= bvh.nodes.size()) continue;
      const HostBvh::Node& node = bvh.nodes[index_of(ref)];
      for (int i = 0; i < 4; ++i) {
        if (node.child[i] == kEmpty) continue;
        for (uint32_t a = 0; a < 3; ++a) {
          planes.emplace_back(a, node.lo[a][i]);
          planes.emplace_back(a, node.hi[a][i]);
        }
        next.push_back(node.child[i]);
      }
    }
    level.swap(next);
  }
  return planes;
}

}  // namespace pathkd::test

// Host-side checks of a downloaded 4-wide BVH (HostBvh): every node and leaf reached once
// from the root, every child box holding what lies below it, the leaves partitioning the
// sorted triangles, and the triangles themselves.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "oracle.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/inspect/tree_view.hpp"
#include "tree_check.hpp"

namespace pathkd::test {

/// Every check; errors in the report.
TreeReport check_bvh(const HostBvh& bvh, const TreeStats& stats, const OracleScene& scene);

/// The (axis, value) of every face of the child boxes, breadth first from the root: the
/// planes a BVH's box tests decide at, for rays on planes.
std::vector<std::pair<uint32_t, float>> bvh_planes(const HostBvh& bvh);

}  // namespace pathkd::test

// The checkers themselves: the oracle and the tree checks must reject hits and
// trees that are wrong (mutations of correct ones), or the other tests prove nothing.
#include <gtest/gtest.h>

#include <algorithm>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

/// Two parallel triangles, z = 0 (mesh 0) and z = -1 (mesh 1).
std::vector<MeshData> two_layers() {
  MeshData a, b;
  a.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  a.indices = {0, 1, 2};
  b.positions = {0, 0, -1, 1, 0, -1, 0, 1, -1};
  b.indices = {0, 1, 2};
  return {a, b};
}

std::string check(const Oracle& o, const Ray& r, Hit h, TraceMode mode = TraceMode::kClosest) {
  Oracle::CheckInfo info;
  return o.check(r, h, mode, &info);
}

const Hit kMiss{INFINITY, kInvalidId, 0, 0, kInvalidId};

TEST(OracleSelfTest, AcceptsTheRightHitAndRejectsWrongOnes) {
  const Oracle o(make_oracle_scene(two_layers()));
  const Ray down{{0.25f, 0.25f, 1}, 0, {0, 0, -1}, INFINITY};
  const OracleHit best = o.closest(down);
  EXPECT_EQ(best.tri, 0u);
  EXPECT_DOUBLE_EQ(best.t, 1.0);
  EXPECT_DOUBLE_EQ(best.u, 0.25);
  EXPECT_DOUBLE_EQ(best.v, 0.25);
  EXPECT_EQ(check(o, down, {1, 0, 0.25f, 0.25f, 0}), "");
  EXPECT_NE(check(o, down, kMiss), "") << "a miss of a definite hit";
  EXPECT_NE(check(o, down, {2, 0, 0.25f, 0.25f, 1}), "") << "the farther triangle";
  EXPECT_NE(check(o, down, {1.5f, 0, 0.25f, 0.25f, 0}), "") << "a wrong t";
  EXPECT_NE(check(o, down, {1, 0, 0.6f, 0.3f, 0}), "") << "wrong barycentrics";
  EXPECT_NE(check(o, down, {1, 1, 0.25f, 0.25f, 0}), "") << "a prim that does not exist";
  EXPECT_NE(check(o, down, {1, 0, 0.25f, 0.25f, kInvalidId}), "") << "prim with an invalid mesh";
  EXPECT_EQ(check(o, down, {1, 0, 0, 0, 1}, TraceMode::kAny), "")
      << "any hit: the farther one is fine";
  EXPECT_NE(check(o, down, kMiss, TraceMode::kAny), "");
  // tmax before the first triangle: the second is out too.
  const Ray short_ray{{0.25f, 0.25f, 1}, 0, {0, 0, -1}, 0.5f};
  EXPECT_EQ(check(o, short_ray, kMiss), "");
  EXPECT_NE(check(o, short_ray, {1, 0, 0.25f, 0.25f, 0}), "") << "hit beyond tmax";
  // tmin past the first: the second is the closest.
  const Ray late{{0.25f, 0.25f, 1}, 1.5f, {0, 0, -1}, INFINITY};
  EXPECT_EQ(check(o, late, {2, 0, 0.25f, 0.25f, 1}), "");
  EXPECT_NE(check(o, late, {1, 0, 0.25f, 0.25f, 0}), "") << "hit before tmin";
}

TEST(OracleSelfTest, ExcusesOnlyEdgeGrazingRays) {
  const Oracle o(make_oracle_scene(two_layers()));
  // Through the hypotenuse x + y = 1 of both triangles: hit or miss are both acceptable.
  const Ray edge{{0.5f, 0.5f, 1}, 0, {0, 0, -1}, INFINITY};
  EXPECT_EQ(check(o, edge, kMiss), "");
  EXPECT_EQ(check(o, edge, {1, 0, 0.5f, 0.5f, 0}), "");
  // 1e-3 inside the edge (1e-3 of the triangle): not excused.
  const Ray inside{{0.4995f, 0.4995f, 1}, 0, {0, 0, -1}, INFINITY};
  EXPECT_NE(check(o, inside, kMiss), "");
  // 1e-3 outside: a hit is false.
  const Ray outside{{0.5005f, 0.5005f, 1}, 0, {0, 0, -1}, INFINITY};
  EXPECT_NE(check(o, outside, {1, 0, 0.5f, 0.5f, 0}), "");
}

class TreeSelfTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = random_soup(3, 1500);
    BuildConfig cfg;
    built_ = build_kd(scene_, cfg);
    tree_ = download_tree(*built_.frame);
    options_.config = cfg;
    os_ = make_oracle_scene(scene_.meshes);
    ASSERT_TRUE(check_tree(tree_, built_.frame->stats(), os_, options_).ok());
  }
  bool ok(const HostTree& t) { return check_tree(t, built_.frame->stats(), os_, options_).ok(); }
  /// A reached leaf with at least one reference.
  uint32_t some_leaf() {
    for (uint32_t k = 0; k + 1 < tree_.leaf_first.size(); ++k) {
      if (tree_.leaf_first[k + 1] - tree_.leaf_first[k] >= 2) return k;
    }
    return 0;
  }
  TestScene scene_;
  Built built_;
  HostTree tree_;
  TreeCheckOptions options_;
  OracleScene os_;
};

TEST_F(TreeSelfTest, MissingReferenceIsFound) {
  HostTree t = tree_;
  const uint32_t k = some_leaf();
  t.refs.erase(t.refs.begin() + t.leaf_first[k]);
  for (size_t j = k + 1; j < t.leaf_first.size(); ++j) --t.leaf_first[j];
  TreeStats st = built_.frame->stats();
  st.references -= 1;
  EXPECT_FALSE(check_tree(t, st, os_, options_).ok());
}

TEST_F(TreeSelfTest, PlaneOutsideItsRegionIsFound) {
  HostTree t = tree_;
  ASSERT_FALSE(child_is_leaf(t.root));
  HostTree::Node& root = t.nodes[child_index(t.root)];
  root.plane = t.bounds_hi[root.axis] + 1.0f;
  EXPECT_FALSE(ok(t));
}

TEST_F(TreeSelfTest, ShiftedPlaneIsFound) {
  HostTree t = tree_;
  HostTree::Node& root = t.nodes[child_index(t.root)];
  root.plane = std::nextafter(std::nextafter(root.plane, INFINITY), INFINITY) + 1e-4f;
  EXPECT_FALSE(ok(t));
}

TEST_F(TreeSelfTest, UnsortedOrWrongKeysAreFound) {
  HostTree t = tree_;
  std::swap(t.sorted_keys[10], t.sorted_keys[11]);
  EXPECT_FALSE(ok(t));
  t = tree_;
  t.sorted_keys[100] ^= uint64_t(1) << (t.grid.id_bits + t.grid.code_bits - 1);  // top code bit
  EXPECT_FALSE(ok(t));
  t = tree_;
  t.sorted_keys[5] = (t.sorted_keys[5] & ~((uint64_t(1) << t.grid.id_bits) - 1)) |
                     (t.sorted_keys[6] & ((uint64_t(1) << t.grid.id_bits) - 1));  // duplicate id
  EXPECT_FALSE(ok(t));
}

TEST_F(TreeSelfTest, LeafReachedTwiceIsFound) {
  HostTree t = tree_;
  HostTree::Node& root = t.nodes[child_index(t.root)];
  root.right = root.left;
  EXPECT_FALSE(ok(t));
}

TEST_F(TreeSelfTest, MovedTriangleIsFound) {
  HostTree t = tree_;
  t.triangles[9 * 17 + 4] += 0.01f;
  EXPECT_FALSE(ok(t));
}

TEST(BoxOverlapSelfTest, KnownCases) {
  const Box unit{{0, 0, 0}, {1, 1, 1}};
  EXPECT_TRUE(triangle_box_overlap({V3{0.5, 0.5, 0.5}, V3{2, 2, 2}, V3{3, 0, 0}}, unit));
  EXPECT_TRUE(triangle_box_overlap({V3{-1, -1, 0.5}, V3{3, -1, 0.5}, V3{-1, 3, 0.5}}, unit))
      << "large, no vertex inside";
  EXPECT_FALSE(triangle_box_overlap({V3{3.1, 0, 0}, V3{0, 3.1, 0}, V3{0, 0, 3.1}}, unit))
      << "plane x+y+z=3.1 misses the unit cube";
  EXPECT_TRUE(triangle_box_overlap({V3{1, 2, 0}, V3{1, -1, 0}, V3{1, 0, 3}}, unit))
      << "touching the face x = 1";
  EXPECT_FALSE(triangle_box_overlap({V3{1.001, 2, 0}, V3{1.001, -1, 0}, V3{1.001, 0, 3}}, unit));
  // Box-axis overlap but separated by an edge cross axis.
  EXPECT_FALSE(
      triangle_box_overlap({V3{2.55, -0.5, 0.5}, V3{-0.5, 2.55, 0.5}, V3{2.55, 2.55, 0.5}}, unit));
  EXPECT_TRUE(
      triangle_box_overlap({V3{1.95, -0.5, 0.5}, V3{-0.5, 1.95, 0.5}, V3{1.95, 1.95, 0.5}}, unit));
}

}  // namespace
}  // namespace pathkd::test

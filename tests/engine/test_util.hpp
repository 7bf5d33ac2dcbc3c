// Helpers shared by the engine tests: one Engine per process, building a
// TestScene, comparing traced hits with the oracle, checking a downloaded tree,
// and the shared test meshes.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bvh_check.hpp"
#include "oracle.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/inspect/tree_view.hpp"
#include "scenes.hpp"
#include "tree_check.hpp"

namespace pathkd::test {

/// The process's engine (programs are built once per process).
Engine& engine();

/// The structure the engine tests build: kd unless the environment says
/// PATHKD_TEST_STRUCTURE=bvh (CTest runs each suite that does not test kd internals both ways).
Structure test_structure();
/// A default BuildConfig with test_structure().
BuildConfig test_config();

/// A scene built once.
struct Built {
  std::unique_ptr<Scene> scene;
  std::shared_ptr<const Frame> frame;
  BuildConfig config;
};
/// Makes a Scene from `scene` and builds it as test_structure() (config.structure is replaced).
Built build(const TestScene& scene, const BuildConfig& config = {});
/// The same, always as a kd-tree (tests of the kd-tree's own stages).
Built build_kd(const TestScene& scene, const BuildConfig& config = {});

/// Traces `rays` in `mode` and checks every hit with the oracle; failures are reported with
/// `what` (which should name the scene and seed). At most `max_excused` of the rays may be
/// excused (edge-grazing): more would mean the test proves little. Returns the comparison.
Comparison expect_hits_match(const Frame& frame, const Oracle& oracle, std::span<const Ray> rays,
                             TraceMode mode, const std::string& what, double max_excused = 0.05);
/// Both modes.
void expect_hits_match_both(const Frame& frame, const Oracle& oracle, std::span<const Ray> rays,
                            const std::string& what, double max_excused = 0.05);
/// Two frames of one scene answer alike: closest hits equal bit for bit, and any-hit agrees on
/// hit or miss (which triangle an any-hit reports depends on the traversal order).
void expect_same_answers(const Frame& a, const Frame& b, std::span<const Ray> rays,
                         const std::string& what);
/// Downloads the frame's structure and checks it (check_tree for a kd-tree, check_bvh for a
/// BVH); failures reported with `what`. Returns the planes the structure decides at (split
/// planes, or the BVH's box faces), widest first, for rays on planes.
std::vector<std::pair<uint32_t, float>> expect_tree_ok(const Frame& frame, const OracleScene& scene,
                                                       const TreeCheckOptions& options,
                                                       const std::string& what);
/// A kd-tree frame's checks (check_tree), returning its download.
HostTree expect_kd_tree_ok(const Frame& frame, const OracleScene& scene,
                           const TreeCheckOptions& options, const std::string& what);
/// The structure checks alone.
TreeReport check_frame(const Frame& frame, const OracleScene& scene,
                       const TreeCheckOptions& options);
/// Every array of the frame's downloaded structure as bytes, so that two builds compare exactly.
std::string frame_bytes(const Frame& frame);
/// The longest run of sorted keys equal at and above bit `shift` (the precondition of the
/// tests on runs of equal codes or top bits).
uint32_t longest_run(const std::vector<uint64_t>& sorted_keys, uint32_t shift);

/// Each leaf's first sorted triangle (and the count last) of the tree as defined, from the
/// sorted keys and sub codes: the radix tree over the runs (kd: of equal code and sub code;
/// BVH: single triangles, split below a code by sub code, then id) split top down at each
/// range's highest differing bit (Karras 2012), a range of one run or of at most `leaf`
/// triangles being a leaf. Independent of the build's bottom-up search for the leaves; fails
/// the calling test if two splits of one range tie (the tree would be ill defined).
std::vector<uint32_t> reference_leaf_starts(const std::vector<uint64_t>& sorted_keys,
                                            const std::vector<uint32_t>& sorted_subs,
                                            uint32_t id_bits, uint32_t leaf, Structure structure);

/// The folder of the shared meshes (PATHKD_SHARED_DATA), or empty when it does not exist.
std::string shared_data_dir();
/// Loads a mesh file (pathkd_meshio when built, else a minimal OBJ / ASCII PLY reader).
MeshData load_test_mesh(const std::string& path);

/// A named adversarial scene (name is a valid test-name suffix).
struct NamedScene {
  std::string name;
  TestScene (*make)();
  /// Fraction of rays that may be excused: higher for scenes made of edge cases.
  double max_excused = 0.05;
};
/// Prints a NamedScene parameter by its name (gtest).
void PrintTo(const NamedScene& scene, std::ostream* os);
/// Every adversarial scene of scenes.hpp, plus a flat scene.
const std::vector<NamedScene>& adversarial_scenes();
/// gtest name generator for NamedScene parameters.
std::string named_scene_name(const ::testing::TestParamInfo<NamedScene>& info);

/// Every ray with tmin 0 replaced by a copy whose tmax is 0.5 * the hit distance (to test windows).
std::vector<Ray> shorten_to_half(std::span<const Ray> rays, std::span<const Hit> hits);

}  // namespace pathkd::test

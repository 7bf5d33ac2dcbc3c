// The benchmark's scenes: real meshes from ../shared/data (skipped with a
// message when absent) and scenes generated in code (synthetic.hpp).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "mesh.hpp"

namespace pathkd::bench {

/// One named scene.
struct SceneSpec {
  std::string name;
  std::string description;
  /// Path under the data folder; empty for a generated scene.
  std::string file;
  /// Makes a generated scene.
  std::function<TriangleMesh()> generate;
  /// About how many triangles (weights the scene's share of the time limit).
  uint32_t approx_triangles = 0;
  /// Member of the --quick set.
  bool quick = false;
  /// Member of the default full set.
  bool full = false;
  /// add_far_corners at this scale after loading (0: none); the camera then frames the mesh
  /// itself, not the scene's bounds.
  double far_corners = 0.0;
};

/// Every scene the benchmark knows, in report order.
const std::vector<SceneSpec>& scene_catalog();

/// The scene named `name`, or nullptr.
const SceneSpec* find_scene(const std::string& name);

/// A loaded scene, or why it was skipped.
struct LoadedScene {
  std::optional<TriangleMesh> mesh;
  std::string skipped;  ///< non-empty when mesh is empty
  /// What the primary camera frames when not the whole scene (far_corners).
  std::optional<Bounds> view;
};

/// Loads (through pathkd_meshio) or generates the scene; world-space
/// positions, transforms baked in. Missing files and a missing loader skip.
LoadedScene load_scene(const SceneSpec& spec, const std::filesystem::path& data_dir);

/// Whether this build can read mesh files (pathkd_meshio was linked).
bool can_load_files();

}  // namespace pathkd::bench

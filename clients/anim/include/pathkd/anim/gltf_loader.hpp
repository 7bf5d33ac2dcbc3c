// glTF 2.0 (.gltf with external or embedded buffers, .glb) -> Model.
#pragma once

#include <string>

#include "pathkd/anim/model.hpp"

namespace pathkd::anim {

/// Limits of the loader.
struct GltfLoadConfig {
  /// Largest file accepted, in bytes (tinygltf takes 32-bit lengths).
  uint64_t max_file_bytes = 1ull << 31;
};

/// Loads the file's default scene (or its first; every root node when it has
/// none) with its meshes, skins and animations. Textures are not decoded.
/// Throws pathkd::Error: kIoError when the file cannot be read, kParseError
/// naming the offending element when its contents are malformed or use a
/// required extension this loader does not implement (every one but
/// KHR_mesh_quantization and those that change only appearance: Draco and
/// meshopt compression, instancing...); kLimitExceeded past a size limit.
Model load_gltf(const std::string& path, const GltfLoadConfig& config = {});

}  // namespace pathkd::anim

// Reads glTF accessors into plain arrays, checking every reference and byte
// range against the file before touching a byte (glTF 2.0 section 3.6). The one
// accessor reader of the tree: pathkd_meshio's glTF reader (bind pose) and
// pathkd_anim's loader (animations, skins, morph targets) both use it. Callers
// hold a parsed tinygltf::Model; this header is not installed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tinygltf {
class Model;
}

namespace pathkd::gltf {

/// Which component types read_floats accepts.
enum class Components {
  kFloat,              ///< FLOAT only
  kFloatOrNormalized,  ///< FLOAT, or normalized integers (glTF's rules for most attributes)
  kAny,                ///< any component type; integers read as their values
};

/// Reads accessors of one loaded tinygltf model. Every failure throws
/// pathkd::Error (kParseError) whose message starts with `what` (e.g.
/// "mesh 2 primitive 0 POSITION") and names the accessor.
class AccessorReader {
 public:
  explicit AccessorReader(const tinygltf::Model& model) : model_(model) {}

  /// Components per element of an accessor type (TINYGLTF_TYPE_*), 0 if unknown.
  static uint32_t components_of(int type);

  /// Element count of accessor `index` after checking that it exists.
  size_t count(int index, const std::string& what) const;

  /// Floats, components_of(type) per element, of the component types `accepted`
  /// allows; normalized integers are mapped per glTF's rules (c / 127 clamped
  /// to -1 for BYTE, c / 255 for UNSIGNED_BYTE...). Sparse substitutions are
  /// applied. Non-finite values are refused.
  std::vector<float> read_floats(int index, int type, const std::string& what,
                                 Components accepted = Components::kFloatOrNormalized) const;

  /// Unsigned integers (UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT), for
  /// indices and joints, `components` per element of type `type`.
  std::vector<uint32_t> read_uints(int index, int type, const std::string& what) const;

 private:
  struct Raw;
  Raw locate(int index, int type, const std::string& what) const;

  const tinygltf::Model& model_;
};

}  // namespace pathkd::gltf

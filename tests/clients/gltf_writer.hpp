// Test helper: writes small glTF 2.0 files (one embedded base64 buffer) from
// arrays, so that tests can build scenes whose answers they know.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pathkd::test {

class GltfWriter {
 public:
  GltfWriter();
  /// Float accessor ("SCALAR", "VEC3", "VEC4", "MAT4"); returns its index.
  int add_floats(const std::vector<float>& values, const std::string& type);
  /// Unsigned accessor; component_type 5121 (ubyte), 5123 (ushort) or 5125 (uint).
  int add_uints(const std::vector<uint32_t>& values, const std::string& type, int component_type);
  /// A bufferView over raw bytes; returns its index.
  int add_view(const std::vector<uint8_t>& bytes);
  /// The document: add nodes, meshes, skins, animations, scenes directly.
  nlohmann::json& doc() { return doc_; }
  /// Writes the file (buffer as a data URI) and returns its path.
  std::string write(const std::string& path);

 private:
  nlohmann::json doc_;
  std::vector<uint8_t> bin_;
};

/// A fresh path under the test's temporary folder.
std::string temp_path(const std::string& name);

}  // namespace pathkd::test

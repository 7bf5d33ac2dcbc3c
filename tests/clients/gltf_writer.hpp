// Test helper: writes small glTF 2.0 files (one embedded base64 buffer) from
// arrays, so that tests can build scenes whose answers they know.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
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

/// Explicit JSON builders: nlohmann's brace initialization cannot tell an array of one object
/// from the object.
inline nlohmann::json O(std::initializer_list<std::pair<std::string, nlohmann::json>> items) {
  nlohmann::json o = nlohmann::json::object();
  for (const auto& [k, v] : items) o[k] = v;
  return o;
}
inline nlohmann::json A(std::initializer_list<nlohmann::json> items) {
  nlohmann::json a = nlohmann::json::array();
  for (const nlohmann::json& x : items) a.push_back(x);
  return a;
}

/// A fresh path under the test's temporary folder.
std::string temp_path(const std::string& name);

}  // namespace pathkd::test

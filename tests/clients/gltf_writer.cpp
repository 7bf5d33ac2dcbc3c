#include "gltf_writer.hpp"

#include <unistd.h>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace pathkd::test {
namespace {

std::string base64(const std::vector<uint8_t>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], k[v & 63]};
  }
  if (i + 1 == in.size()) {
    const uint32_t v = in[i] << 16;
    out += {k[v >> 18], k[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const uint32_t v = (in[i] << 16) | (in[i + 1] << 8);
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], '='};
  }
  return out;
}

int components(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  return 16;  // MAT4
}

}  // namespace

GltfWriter::GltfWriter() {
  doc_["asset"] = {{"version", "2.0"}};
  doc_["accessors"] = nlohmann::json::array();
  doc_["bufferViews"] = nlohmann::json::array();
}

int GltfWriter::add_view(const std::vector<uint8_t>& bytes) {
  while (bin_.size() % 4) bin_.push_back(0);
  doc_["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}});
  bin_.insert(bin_.end(), bytes.begin(), bytes.end());
  return static_cast<int>(doc_["bufferViews"].size()) - 1;
}

int GltfWriter::add_floats(const std::vector<float>& values, const std::string& type) {
  std::vector<uint8_t> bytes(values.size() * 4);
  std::memcpy(bytes.data(), values.data(), bytes.size());
  const int view = add_view(bytes);
  doc_["accessors"].push_back({{"bufferView", view},
                               {"componentType", 5126},
                               {"count", values.size() / components(type)},
                               {"type", type}});
  return static_cast<int>(doc_["accessors"].size()) - 1;
}

int GltfWriter::add_uints(const std::vector<uint32_t>& values, const std::string& type,
                          int component_type) {
  const int size = component_type == 5121 ? 1 : component_type == 5123 ? 2 : 4;
  std::vector<uint8_t> bytes(values.size() * size);
  for (size_t i = 0; i < values.size(); ++i) std::memcpy(&bytes[i * size], &values[i], size);
  const int view = add_view(bytes);
  doc_["accessors"].push_back({{"bufferView", view},
                               {"componentType", component_type},
                               {"count", values.size() / components(type)},
                               {"type", type}});
  return static_cast<int>(doc_["accessors"].size()) - 1;
}

std::string GltfWriter::write(const std::string& path) {
  nlohmann::json doc = doc_;
  const nlohmann::json buffer = {{"byteLength", bin_.size()},
                                 {"uri", "data:application/octet-stream;base64," + base64(bin_)}};
  doc["buffers"] = nlohmann::json::array();
  doc["buffers"].push_back(buffer);
  std::ofstream(path) << doc.dump(1);
  return path;
}

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("pathkd-clients-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

}  // namespace pathkd::test

// Format dispatch: the extension picks the reader, the gzip magic bytes decide
// inflation, so that readers see plain bytes of one format.
#include "pathkd/mesh_io.hpp"

#include <algorithm>
#include <cctype>
#include <iterator>
#include <string_view>

#include "file_bytes.hpp"
#include "io_error.hpp"
#include "readers.hpp"

namespace pathkd {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

std::string directory_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

}  // namespace

const char* mesh_format_name(MeshFormat format) {
  // In MeshFormat's order.
  static constexpr const char* kNames[] = {"obj", "ply", "off", "gltf", "glb"};
  static_assert(std::size(kNames) == size_t(MeshFormat::kGlb) + 1);
  const auto i = size_t(format);
  return i < std::size(kNames) ? kNames[i] : "unknown";
}

MeshFormat mesh_format_from_path(const std::string& path) {
  std::string name = lower(path);
  if (ends_with(name, ".gz")) name.resize(name.size() - 3);
  if (ends_with(name, ".obj")) return MeshFormat::kObj;
  if (ends_with(name, ".ply")) return MeshFormat::kPly;
  if (ends_with(name, ".off")) return MeshFormat::kOff;
  if (ends_with(name, ".gltf")) return MeshFormat::kGltf;
  if (ends_with(name, ".glb")) return MeshFormat::kGlb;
  io::throw_parse_error(path, "",
                        "unknown mesh format (expected .obj, .ply, .off, .gltf or .glb, "
                        "optionally gzipped as .gz)");
}

LoadedMesh parse_mesh(std::span<const std::byte> bytes, MeshFormat format, const std::string& name,
                      const std::string& base_dir) {
  std::vector<std::byte> inflated;
  const bool gzipped = io::is_gzip(bytes);
  if (gzipped) {
    inflated = io::gunzip(bytes, name);
    bytes = inflated;
  }
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  LoadedMesh loaded;
  switch (format) {
    case MeshFormat::kObj:
      loaded = io::read_obj(text, name);
      break;
    case MeshFormat::kPly:
      loaded = io::read_ply(bytes, name);
      break;
    case MeshFormat::kOff:
      loaded = io::read_off(text, name);
      break;
    case MeshFormat::kGltf:
      loaded = io::read_gltf(bytes, false, name, base_dir);
      break;
    case MeshFormat::kGlb:
      loaded = io::read_gltf(bytes, true, name, base_dir);
      break;
  }
  loaded.info.gzipped = gzipped;
  return loaded;
}

LoadedMesh load_mesh_with_info(const std::string& path) {
  // The format is checked before reading so that a wrong path fails fast.
  const MeshFormat format = mesh_format_from_path(path);
  const std::vector<std::byte> bytes = io::read_file_bytes(path);
  LoadedMesh loaded = parse_mesh(bytes, format, path, directory_of(path));
  loaded.info.file_bytes = bytes.size();
  return loaded;
}

MeshData load_mesh(const std::string& path) { return load_mesh_with_info(path).mesh; }

}  // namespace pathkd

// libFuzzer target: one mesh file in memory through pathkd_meshio's reader of
// PATHKD_FUZZ_FORMAT (obj, ply, off or gltf; gltf also tries the bytes as .glb).
// A file is read or refused with pathkd::Error; what is read must be a valid mesh.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "pathkd/mesh_io.hpp"

#ifndef PATHKD_FUZZ_FORMAT
#error "PATHKD_FUZZ_FORMAT must name the reader (kObj, kPly, kOff or kGltf)"
#endif

namespace {

void parse(std::span<const std::byte> bytes, pathkd::MeshFormat format) {
  try {
    // External glTF buffers resolve in a folder that does not exist: no file is read.
    const pathkd::LoadedMesh loaded =
        pathkd::parse_mesh(bytes, format, "fuzz-input", "/nonexistent-pathkd-fuzz/");
    const auto& mesh = loaded.mesh;
    const size_t vertices = mesh.positions.size() / 3;
    if (mesh.positions.size() % 3 != 0 || mesh.indices.size() % 3 != 0) std::abort();
    for (uint32_t i : mesh.indices) {
      if (i >= vertices) std::abort();  // an index the reader should have refused
    }
  } catch (const pathkd::Error&) {
  }
}

}  // namespace

constexpr pathkd::MeshFormat kFormat = pathkd::MeshFormat::PATHKD_FUZZ_FORMAT;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data), size);
  parse(bytes, kFormat);
  if constexpr (kFormat == pathkd::MeshFormat::kGltf) parse(bytes, pathkd::MeshFormat::kGlb);
  return 0;
}

// One reader per file format, each from bytes in memory to a LoadedMesh.
// mesh_io.cpp picks the reader; the readers share MeshBuilder's fan rule.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "pathkd/mesh_io.hpp"

namespace pathkd::io {

/// Wavefront OBJ: `v` and `f` statements (other statements are recognised and
/// ignored); 1-based and negative (relative) indices; v, v/vt, v//vn, v/vt/vn.
LoadedMesh read_obj(std::string_view text, const std::string& name);

/// PLY: ascii, binary_little_endian, binary_big_endian; any property types.
LoadedMesh read_ply(std::span<const std::byte> bytes, const std::string& name);

/// OFF (and its COFF, NOFF, STOFF variants): counts, vertices, polygons.
LoadedMesh read_off(std::string_view text, const std::string& name);

/// glTF 2.0, JSON (`binary` false) or GLB; the default scene's bind pose.
LoadedMesh read_gltf(std::span<const std::byte> bytes, bool binary, const std::string& name,
                     const std::string& base_dir);

}  // namespace pathkd::io

// Mesh files -> pathkd::MeshData.
//
// Reads OBJ, PLY (ASCII, binary little- and big-endian), OFF and glTF 2.0
// (.gltf, .glb) into one mesh of float32 positions and uint32 triangle indices,
// with the identity transform. Any of the text and PLY formats may be gzipped
// (detected by the gzip magic bytes, so `.ply.gz` and `.obj.gz` both work).
// Polygons become fans (v0, vi, vi+1) in file order, so triangle k of the
// result is the k-th triangle in file order. Every malformed input raises
// pathkd::Error (kIoError when the file cannot be read, kParseError when its
// contents are malformed) with a message naming the file and the line or
// element; nothing malformed is skipped silently.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "pathkd/types.hpp"

namespace pathkd {

/// The file formats load_mesh understands.
enum class MeshFormat { kObj, kPly, kOff, kGltf, kGlb };

/// Short name of a format: "obj", "ply", "off", "gltf", "glb".
const char* mesh_format_name(MeshFormat format);

/// The format a path names by its extension (case-insensitive; a trailing
/// ".gz" is ignored). Throws Error(kParseError) for an unknown extension.
MeshFormat mesh_format_from_path(const std::string& path);

/// What a file held besides its triangles, so that tools can report it.
struct MeshFileInfo {
  MeshFormat format = MeshFormat::kObj;
  bool gzipped = false;             ///< the bytes were gzip-compressed
  uint64_t file_bytes = 0;          ///< bytes read from disk (compressed size if gzipped)
  uint64_t faces = 0;               ///< polygons (OBJ, PLY, OFF) or triangle primitives (glTF)
  uint64_t split_faces = 0;         ///< polygons with more than 3 vertices, split into fans
  uint64_t skipped_primitives = 0;  ///< glTF primitives of point or line modes (no triangles)
  uint64_t mesh_instances = 0;      ///< glTF: node -> mesh references walked in the scene
};

/// A loaded mesh and what the file said about it.
struct LoadedMesh {
  MeshData mesh;
  MeshFileInfo info;
};

/// Loads every triangle of a mesh file into one MeshData (identity transform).
/// glTF files give their default scene's bind pose: each node's mesh placed by
/// the node's world transform (the transform of a skinned node is ignored, as
/// the glTF specification requires), morph targets not applied.
MeshData load_mesh(const std::string& path);

/// load_mesh, plus what the file held.
LoadedMesh load_mesh_with_info(const std::string& path);

/// Parses a mesh held in memory. `name` is used in error messages; `base_dir`
/// is where a .gltf looks for external buffers (empty: the working directory).
/// The bytes may be gzip-compressed.
LoadedMesh parse_mesh(std::span<const std::byte> bytes, MeshFormat format, const std::string& name,
                      const std::string& base_dir = "");

}  // namespace pathkd

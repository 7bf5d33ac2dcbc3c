// Accumulates vertices and polygons into a MeshData, splitting polygons into
// fans (v0, vi, vi+1) so that every reader numbers triangles the same way.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include "pathkd/mesh_io.hpp"

namespace pathkd::io {

/// Most vertices a MeshData can index with uint32 (kInvalidId stays unused).
inline constexpr uint64_t kMaxIndexableVertices = std::numeric_limits<uint32_t>::max();

/// True when a double converts to a finite float without overflow.
inline bool fits_float(double value) {
  return std::isfinite(value) && std::fabs(value) <= std::numeric_limits<float>::max();
}

class MeshBuilder {
 public:
  /// `name` is the file name used in messages.
  MeshBuilder(std::string name, MeshFormat format);

  /// Reserves room, capped so that a count declared by a hostile header
  /// cannot make the loader allocate before the data proves it exists.
  void reserve(uint64_t vertices, uint64_t triangles);

  uint64_t vertex_count() const { return mesh_.positions.size() / 3; }
  uint64_t triangle_count() const { return mesh_.indices.size() / 3; }

  /// Appends a vertex if its coordinates are finite and within float range
  /// and there is room for another uint32-indexed vertex; false otherwise.
  bool try_add_vertex(double x, double y, double z) {
    if (!fits_float(x) || !fits_float(y) || !fits_float(z) ||
        vertex_count() >= kMaxIndexableVertices) {
      return false;
    }
    add_vertex_unchecked(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    return true;
  }
  /// Throws Error(kParseError) naming `where`, for a vertex try_add_vertex refused.
  [[noreturn]] void reject_vertex(double x, double y, double z, const std::string& where) const;
  /// Appends a vertex; throws as reject_vertex when try_add_vertex refuses it.
  template <typename Where>
  void add_vertex(double x, double y, double z, Where&& where) {
    if (!try_add_vertex(x, y, z)) reject_vertex(x, y, z, where());
  }
  /// Appends a vertex known to be finite and in range (glTF data already checked).
  void add_vertex_unchecked(float x, float y, float z) {
    mesh_.positions.push_back(x);
    mesh_.positions.push_back(y);
    mesh_.positions.push_back(z);
  }

  /// Appends a polygon of at least 3 already-validated vertex indices as a
  /// fan; counts it as one face.
  void add_polygon(std::span<const uint32_t> polygon);
  /// Appends one triangle that is not a file face (glTF strips and fans).
  void add_triangle(uint32_t a, uint32_t b, uint32_t c) {
    mesh_.indices.push_back(a);
    mesh_.indices.push_back(b);
    mesh_.indices.push_back(c);
  }

  /// Counters the readers fill in beyond faces.
  MeshFileInfo& info() { return info_; }
  const std::string& name() const { return name_; }

  /// The finished mesh; the builder is left empty.
  LoadedMesh finish();

 private:
  std::string name_;
  MeshData mesh_;
  MeshFileInfo info_;
};

}  // namespace pathkd::io

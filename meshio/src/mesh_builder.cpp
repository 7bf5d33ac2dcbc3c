#include "mesh_builder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "io_error.hpp"

namespace pathkd::io {

namespace {

// Reservations beyond this wait for the data: a header may lie about counts.
constexpr uint64_t kMaxTrustedReserve = uint64_t{1} << 21;

}  // namespace

MeshBuilder::MeshBuilder(std::string name, MeshFormat format) : name_(std::move(name)) {
  info_.format = format;
}

void MeshBuilder::reserve(uint64_t vertices, uint64_t triangles) {
  mesh_.positions.reserve(3 * std::min(vertices, kMaxTrustedReserve));
  mesh_.indices.reserve(3 * std::min(triangles, kMaxTrustedReserve));
}

void MeshBuilder::reject_vertex(double x, double y, double z, const std::string& where) const {
  if (vertex_count() >= kMaxIndexableVertices) {
    throw_parse_error(name_, where, "more vertices than uint32 indices can address");
  }
  const char* which = !fits_float(x) ? "x" : !fits_float(y) ? "y" : "z";
  const double value = !fits_float(x) ? x : !fits_float(y) ? y : z;
  throw_parse_error(name_, where,
                    "vertex " + std::to_string(vertex_count()) + " coordinate " + which + " = " +
                        std::to_string(value) + " is NaN, infinite or beyond float range");
}

void MeshBuilder::add_polygon(std::span<const uint32_t> polygon) {
  for (size_t i = 1; i + 1 < polygon.size(); ++i) {
    add_triangle(polygon[0], polygon[i], polygon[i + 1]);
  }
  ++info_.faces;
  if (polygon.size() > 3) ++info_.split_faces;
}

LoadedMesh MeshBuilder::finish() {
  LoadedMesh out;
  mesh_.positions.shrink_to_fit();
  mesh_.indices.shrink_to_fit();
  out.mesh = std::move(mesh_);
  out.info = info_;
  mesh_ = MeshData{};
  return out;
}

}  // namespace pathkd::io

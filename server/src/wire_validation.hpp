// Checks of verified wire input against the limits, done before any engine
// work. The verifier has already proven every offset in bounds; these check
// what the numbers mean: sizes, counts, limits. What the engine checks itself
// (coordinates, index ranges of a new scene) is left to it.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "failure.hpp"
#include "mesh_rules.hpp"
#include "pathkd/engine.hpp"
#include "server_config.hpp"

namespace pathkd::server {

/// A float vector of the wire as a span (empty when absent).
std::span<const float> as_span(const flatbuffers::Vector<float>* v);

/// CreateScene's meshes as views into the message (which must outlive them),
/// after checking the wire's structure: at least one mesh and at most the mesh
/// limit, index and position counts multiples of 3, the triangle and vertex
/// limits, transforms of 0 or 12 floats, a known motion; an instance names an
/// earlier mesh (an instance of an instance reuses the same geometry), has no
/// indices or positions of its own, and the scene's instances are within their
/// limit. The triangle limit counts
/// the triangles the scene stores: an instance adds none. Coordinates and
/// indices are checked once, by the engine's Scene constructor, with the same
/// codes and messages.
std::optional<Failure> mesh_views(const wire::CreateScene& m, const ServiceLimits& limits,
                                  std::vector<MeshView>& out);

/// The rules of each mesh of `meshes` (views mesh_views accepted).
std::vector<MeshRules> mesh_rules(std::span<const MeshView> meshes);

/// Whether a finite transform (12 floats) maps space onto a plane: one the engine refuses for
/// a mesh traced in its own space (pathkd::transform_flattens), asked here so that an update
/// is refused before any of it is applied.
bool flattening_transform(std::span<const float> transform);

/// Checks UpdateFrame against a scene of `meshes`: mesh indices in range and
/// named once per kind, positions only for deforming meshes that are not
/// instances, transforms only for meshes that are not static and, for placed
/// meshes, do not flatten them (InvalidArgument naming the mesh, element: the
/// mesh), position counts equal to the mesh's, transforms of 12 floats,
/// everything finite, coordinates within +-1e18.
std::optional<Failure> check_update(const wire::UpdateFrame& m, std::span<const MeshRules> meshes);
/// The same for a scene of deforming meshes of `vertex_counts` (no instances).
std::optional<Failure> check_update(const wire::UpdateFrame& m,
                                    std::span<const uint32_t> vertex_counts);

/// Checks TraceRays' ray array: a multiple of 8 floats, at most the limit.
std::optional<Failure> check_ray_count(const wire::TraceRays& m, const ServiceLimits& limits);

/// Checks each ray: finite origin and direction, tmin and tmax not NaN
/// (tmax = +inf is the usual unbounded ray).
std::optional<Failure> check_rays(std::span<const Ray> rays);

}  // namespace pathkd::server

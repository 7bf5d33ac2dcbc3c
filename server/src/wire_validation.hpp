// Checks of verified wire input against the limits and the engine's rules,
// done before any engine work. The verifier has already proven every offset
// in bounds; these check what the numbers mean.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "failure.hpp"
#include "pathkd/engine.hpp"
#include "server_config.hpp"

namespace pathkd::server {

/// A float vector of the wire as a span (empty when absent).
std::span<const float> as_span(const flatbuffers::Vector<float>* v);

/// Copies CreateScene's meshes into `out` after checking the mesh and
/// triangle limits, the transform size and, through validate_mesh, every
/// index and coordinate.
std::optional<Failure> read_meshes(const wire::CreateScene& m, const ServiceLimits& limits,
                                   std::vector<MeshData>& out);

/// Checks UpdateFrame against a scene of `vertex_counts`: mesh indices in
/// range and named once per kind, position counts equal to the mesh's,
/// transforms of 12 floats, everything finite, coordinates within +-1e18.
std::optional<Failure> check_update(const wire::UpdateFrame& m,
                                    std::span<const uint32_t> vertex_counts);

/// Checks TraceRays' ray array: a multiple of 8 floats, at most the limit.
std::optional<Failure> check_ray_count(const wire::TraceRays& m, const ServiceLimits& limits);

/// Checks each ray: finite origin and direction, tmin and tmax not NaN
/// (tmax = +inf is the usual unbounded ray).
std::optional<Failure> check_rays(std::span<const Ray> rays);

}  // namespace pathkd::server

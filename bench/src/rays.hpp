// The rays every system traces: primary rays from a fixed camera framing the
// scene (the paper's protocol), and incoherent rays leaving the surface.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mesh.hpp"
#include "pathkd/types.hpp"

namespace pathkd::bench {

/// A pinhole camera.
struct Camera {
  double eye[3];
  double forward[3];  ///< unit view direction
  double right[3];    ///< unit, scaled by tan(fov / 2) when making rays
  double up[3];       ///< unit
  double tan_half_fov;
};

/// A camera looking at the bounds' center from a fixed oblique direction (front,
/// right, above for y-up meshes), far enough that the bounding sphere fits a
/// 40-degree field of view.
Camera frame_scene(const Bounds& bounds);

/// One ray per pixel center, row-major from the top-left; unit directions,
/// tmin 0, tmax +inf.
std::vector<Ray> primary_rays(const Camera& camera, uint32_t width, uint32_t height);

/// Share of the diagonal used as tmin of incoherent rays, so a ray does not
/// report the triangle it starts on.
inline constexpr double kIncoherentTminScale = 1e-4;

/// Incoherent rays leave their triangle at least this steeply (|cos| to its normal).
inline constexpr double kMinGrazingCosine = 0.01;

/// `count` rays from uniformly chosen triangles (then a uniform point on the
/// triangle) in uniformly random unit directions, save the 1% within
/// kMinGrazingCosine of the triangle's plane; tmin = kIncoherentTminScale x
/// the diagonal, tmax +inf. Triangles rather than area are sampled uniformly so
/// that a scene's many small triangles, not its one huge one, set the rays.
/// `sources`, when given, receives each ray's starting triangle.
std::vector<Ray> incoherent_rays(const TriangleMesh& mesh, const Bounds& bounds, uint32_t count,
                                 uint64_t seed, std::vector<uint32_t>* sources = nullptr);

/// `n` indices spread evenly over [0, count), ascending (all of them if n >= count).
std::vector<uint32_t> even_subsample(size_t count, size_t n);

}  // namespace pathkd::bench

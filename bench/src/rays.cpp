#include "rays.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include "random.hpp"

namespace pathkd::bench {
namespace {

void normalize(double v[3]) {
  double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  for (int a = 0; a < 3; ++a) v[a] /= l;
}

void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

Ray make_ray(const double org[3], const double dir[3], float tmin) {
  Ray ray{};
  for (int a = 0; a < 3; ++a) {
    ray.org[a] = static_cast<float>(org[a]);
    ray.dir[a] = static_cast<float>(dir[a]);
  }
  ray.tmin = tmin;
  ray.tmax = std::numeric_limits<float>::infinity();
  return ray;
}

}  // namespace

Camera frame_scene(const Bounds& bounds) {
  constexpr double kFovDegrees = 40.0;
  Camera cam{};
  cam.tan_half_fov = std::tan(0.5 * kFovDegrees * std::numbers::pi / 180.0);
  double radius = 0.5 * bounds.diagonal();
  double distance = radius / std::sin(0.5 * kFovDegrees * std::numbers::pi / 180.0);
  double toward_eye[3] = {0.45, 0.35, 1.0};
  normalize(toward_eye);
  for (int a = 0; a < 3; ++a) {
    cam.eye[a] = bounds.center(a) + distance * toward_eye[a];
    cam.forward[a] = -toward_eye[a];
  }
  const double world_up[3] = {0.0, 1.0, 0.0};
  cross(cam.forward, world_up, cam.right);
  normalize(cam.right);
  cross(cam.right, cam.forward, cam.up);
  normalize(cam.up);
  return cam;
}

std::vector<Ray> primary_rays(const Camera& camera, uint32_t width, uint32_t height) {
  std::vector<Ray> rays;
  rays.reserve(size_t(width) * height);
  double aspect = double(width) / double(height);
  for (uint32_t y = 0; y < height; ++y) {
    double sy = (1.0 - 2.0 * (y + 0.5) / height) * camera.tan_half_fov;
    for (uint32_t x = 0; x < width; ++x) {
      double sx = (2.0 * (x + 0.5) / width - 1.0) * camera.tan_half_fov * aspect;
      double dir[3];
      for (int a = 0; a < 3; ++a)
        dir[a] = camera.forward[a] + sx * camera.right[a] + sy * camera.up[a];
      normalize(dir);
      rays.push_back(make_ray(camera.eye, dir, 0.0f));
    }
  }
  return rays;
}

std::vector<Ray> incoherent_rays(const TriangleMesh& mesh, const Bounds& bounds, uint32_t count,
                                 uint64_t seed, std::vector<uint32_t>* sources) {
  std::vector<Ray> rays;
  uint32_t triangles = mesh.triangle_count();
  if (triangles == 0) return rays;
  rays.reserve(count);
  Rng rng(seed);
  auto tmin = static_cast<float>(kIncoherentTminScale * bounds.diagonal());
  for (uint32_t n = 0; n < count; ++n) {
    uint64_t tri = rng.below(triangles);
    if (sources) sources->push_back(static_cast<uint32_t>(tri));
    const float* v[3];
    for (int k = 0; k < 3; ++k) v[k] = &mesh.positions[3 * size_t(mesh.indices[3 * tri + k])];
    // Uniform point on the triangle (square-root parametrization).
    double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
    double w0 = 1.0 - r1, w1 = r1 * (1.0 - r2), w2 = r1 * r2;
    double org[3], dir[3];
    for (int a = 0; a < 3; ++a) org[a] = w0 * v[0][a] + w1 * v[1][a] + w2 * v[2][a];
    double e1[3], e2[3], normal[3];
    for (int a = 0; a < 3; ++a) {
      e1[a] = double(v[1][a]) - v[0][a];
      e2[a] = double(v[2][a]) - v[0][a];
    }
    cross(e1, e2, normal);
    double n_len = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    // Directions within kMinGrazingCosine of the starting triangle's plane are
    // drawn again: there a self-hit's t is ill-conditioned in float and could
    // land past tmin (a degenerate triangle keeps its first direction).
    for (;;) {
      double z = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
      double s = std::sqrt(1.0 - z * z);
      dir[0] = s * std::cos(phi);
      dir[1] = s * std::sin(phi);
      dir[2] = z;
      double cosine = (dir[0] * normal[0] + dir[1] * normal[1] + dir[2] * normal[2]) / n_len;
      if (!(n_len > 0) || std::abs(cosine) >= kMinGrazingCosine) break;
    }
    rays.push_back(make_ray(org, dir, tmin));
  }
  return rays;
}

std::vector<uint32_t> even_subsample(size_t count, size_t n) {
  std::vector<uint32_t> out;
  if (n >= count) n = count;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) out.push_back(static_cast<uint32_t>(k * count / n));
  return out;
}

}  // namespace pathkd::bench

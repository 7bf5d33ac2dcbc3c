#include "pathkd/anim/camera.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace pathkd::anim {
namespace {

Vec3 sub(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Vec3 unit(const Vec3& a) {
  const double n = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
  return n > 0 ? Vec3{a.x / n, a.y / n, a.z / n} : Vec3{0, 0, 1};
}

}  // namespace

Camera frame_bounds(const Bounds& b, const Vec3& direction, double fov) {
  Camera c;
  c.vertical_fov_deg = fov;
  if (b.empty()) {
    c.eye = {0, 0, 5};
    return c;
  }
  c.target = {(b.lo.x + b.hi.x) / 2, (b.lo.y + b.hi.y) / 2, (b.lo.z + b.hi.z) / 2};
  const Vec3 e = sub(b.hi, c.target);
  const double radius = std::max(std::sqrt(e.x * e.x + e.y * e.y + e.z * e.z), 1e-6);
  const double distance = radius / std::sin(fov / 2 * std::numbers::pi / 180) * 1.05;
  const Vec3 d = unit(direction);
  c.eye = {c.target.x + d.x * distance, c.target.y + d.y * distance, c.target.z + d.z * distance};
  return c;
}

std::vector<pathkd::Ray> primary_rays(const Camera& c, uint32_t width, uint32_t height) {
  std::vector<pathkd::Ray> rays(size_t{width} * height);
  const Vec3 forward = unit(sub(c.target, c.eye));
  const Vec3 right = unit(cross(forward, c.up));
  const Vec3 up = cross(right, forward);
  const double half_h = std::tan(c.vertical_fov_deg / 2 * std::numbers::pi / 180);
  const double half_w = half_h * width / std::max<uint32_t>(height, 1);
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      const double sx = ((x + 0.5) / width * 2 - 1) * half_w;
      const double sy = (1 - (y + 0.5) / height * 2) * half_h;
      const Vec3 d =
          unit({forward.x + sx * right.x + sy * up.x, forward.y + sx * right.y + sy * up.y,
                forward.z + sx * right.z + sy * up.z});
      pathkd::Ray& r = rays[size_t{y} * width + x];
      r.org[0] = static_cast<float>(c.eye.x);
      r.org[1] = static_cast<float>(c.eye.y);
      r.org[2] = static_cast<float>(c.eye.z);
      r.tmin = 0;
      r.dir[0] = static_cast<float>(d.x);
      r.dir[1] = static_cast<float>(d.y);
      r.dir[2] = static_cast<float>(d.z);
      r.tmax = std::numeric_limits<float>::infinity();
    }
  }
  return rays;
}

std::vector<pathkd::Ray> random_rays(const Bounds& b, uint32_t count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const Vec3 lo = b.empty() ? Vec3{-1, -1, -1} : b.lo;
  const Vec3 hi = b.empty() ? Vec3{1, 1, 1} : b.hi;
  const Vec3 grow{(hi.x - lo.x) * 0.05, (hi.y - lo.y) * 0.05, (hi.z - lo.z) * 0.05};
  std::vector<pathkd::Ray> rays(count);
  for (pathkd::Ray& r : rays) {
    r.org[0] = static_cast<float>(lo.x - grow.x + u(rng) * (hi.x - lo.x + 2 * grow.x));
    r.org[1] = static_cast<float>(lo.y - grow.y + u(rng) * (hi.y - lo.y + 2 * grow.y));
    r.org[2] = static_cast<float>(lo.z - grow.z + u(rng) * (hi.z - lo.z + 2 * grow.z));
    const double z = 2 * u(rng) - 1;
    const double phi = 2 * std::numbers::pi * u(rng);
    const double s = std::sqrt(std::max(0.0, 1 - z * z));
    r.dir[0] = static_cast<float>(s * std::cos(phi));
    r.dir[1] = static_cast<float>(s * std::sin(phi));
    r.dir[2] = static_cast<float>(z);
    r.tmin = 0;
    r.tmax = std::numeric_limits<float>::infinity();
  }
  return rays;
}

}  // namespace pathkd::anim

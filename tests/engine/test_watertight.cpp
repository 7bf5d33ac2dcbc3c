// Watertightness (DESIGN, "The contract"): rays from inside a closed mesh never
// escape through an edge or a vertex. Over a million rays in all, many aimed
// exactly at vertices and edges, some axis-parallel, some starting on planes.
#include <gtest/gtest.h>

#include <cmath>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

double uni(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

V3 unit(Rng& rng) {
  for (;;) {
    V3 v{uni(rng, -1, 1), uni(rng, -1, 1), uni(rng, -1, 1)};
    const double l = length(v);
    if (l > 1e-3 && l <= 1) return (1 / l) * v;
  }
}

Ray ray_from(V3 o, V3 d) {
  return {
      {float(o.x), float(o.y), float(o.z)}, 0.0f, {float(d.x), float(d.y), float(d.z)}, INFINITY};
}

/// Interior rays: a third random, a third aimed at vertices, a third at edge points.
std::vector<Ray> interior_rays(uint64_t seed, size_t count, const TestScene& s,
                               V3 (*origin)(Rng&, const void*), const void* ctx) {
  Rng rng(seed);
  const MeshData& m = s.meshes[0];
  const size_t tris = m.indices.size() / 3;
  std::vector<Ray> rays;
  rays.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    const V3 o = origin(rng, ctx);
    V3 d = unit(rng);
    const size_t t = std::uniform_int_distribution<size_t>(0, tris - 1)(rng);
    const float* a = &m.positions[3 * size_t(m.indices[3 * t])];
    const float* b = &m.positions[3 * size_t(m.indices[3 * t + 1])];
    if (i % 3 == 1) {
      d = V3{a[0], a[1], a[2]} - o;  // through a vertex
    } else if (i % 3 == 2) {
      const double w = (i % 2) ? 0.5 : uni(rng, 0, 1);
      d = (V3{a[0], a[1], a[2]} + w * (V3{b[0], b[1], b[2]} - V3{a[0], a[1], a[2]})) -
          o;  // an edge
    }
    if (i % 7 == 0) d[int(i % 3)] = (i % 2) ? 0.0 : -0.0;  // axis-parallel
    if (length(d) == 0) d = {1, 0, 0};
    rays.push_back(ray_from(o, d));
  }
  return rays;
}

/// What the oracle says about a leaked ray: its closest definite hit.
std::string oracle_view(const Oracle& oracle, const Ray& ray) {
  const OracleHit h = oracle.closest(ray);
  if (h.tri == kInvalidId)
    return " (oracle: no definite hit, " + std::to_string(h.ambiguous) + " ambiguous)";
  return " (oracle: tri " + std::to_string(h.tri) + " t " + std::to_string(h.t) + " u " +
         std::to_string(h.u) + " v " + std::to_string(h.v) + ", " + std::to_string(h.ambiguous) +
         " ambiguous)";
}

/// Counts escapes; reports the first few with their rays and the oracle's view of them.
void expect_no_leaks(const Frame& frame, std::span<const Ray> rays, TraceMode mode,
                     const std::string& what,
                     bool (*plausible)(const Ray&, const Hit&, const void*), const void* ctx,
                     const Oracle& oracle) {
  const std::vector<Hit> hits = frame.trace(rays, mode);
  uint64_t leaks = 0, implausible = 0;
  uint64_t leaks_by_kind[3] = {0, 0, 0};
  std::string first;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (hits[i].prim == kInvalidId) {
      ++leaks_by_kind[i % 3];
      if (leaks++ < 5) {
        first += "\n  leak: ray " + std::to_string(i) + " " + describe_ray(rays[i]) +
                 oracle_view(oracle, rays[i]);
      }
    } else if (mode == TraceMode::kClosest && !plausible(rays[i], hits[i], ctx)) {
      if (implausible++ < 5) {
        first += "\n  implausible hit: ray " + std::to_string(i) + " " + describe_ray(rays[i]) +
                 " " + describe_hit(hits[i]);
      }
    }
  }
  EXPECT_EQ(leaks, 0u) << what << ": " << leaks << " of " << rays.size() << " rays escaped ("
                       << leaks_by_kind[0] << " random, " << leaks_by_kind[1]
                       << " through vertices, " << leaks_by_kind[2]
                       << " through edges; ray index % 3)" << first;
  EXPECT_EQ(implausible, 0u) << what << ": " << implausible << " hits off the surface" << first;
}

struct SphereCtx {
  V3 centre;
  double radius, inner;  // inner: 0.9 of the inscribed radius
  Transform xf = kIdentityTransform;
};

V3 apply_xf(const Transform& m, V3 p) {
  V3 r;
  for (int row = 0; row < 3; ++row) {
    r[row] = m[row * 4] * p.x + m[row * 4 + 1] * p.y + m[row * 4 + 2] * p.z + m[row * 4 + 3];
  }
  return r;
}

V3 sphere_origin(Rng& rng, const void* c) {
  const auto& s = *static_cast<const SphereCtx*>(c);
  const double r = s.inner * std::cbrt(uni(rng, 0, 1));  // before the direction, on any compiler
  const V3 p = s.centre + r * unit(rng);
  return apply_xf(s.xf, p);
}

bool sphere_plausible(const Ray& r, const Hit& h, const void* c) {
  const auto& s = *static_cast<const SphereCtx*>(c);
  // Undo the (rigid, uniformly scaled) transform by measuring in world space around the
  // transformed centre with the transform's scale.
  const double scale = length(V3{s.xf[0], s.xf[4], s.xf[8]});
  const V3 centre = apply_xf(s.xf, s.centre);
  const V3 x = V3{r.org[0], r.org[1], r.org[2]} + double(h.t) * V3{r.dir[0], r.dir[1], r.dir[2]};
  const double d = length(x - centre) / scale;
  return d >= 0.995 * s.radius && d <= s.radius * (1 + 1e-5);
}

TEST(Watertight, Icosphere) {
  SphereCtx ctx{{0.3, -0.2, 0.1}, 1.0, 0.9};
  const TestScene s = icosphere(5, 1.0f, ctx.centre);  // 20,480 triangles
  Built b = build(s);
  const Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = interior_rays(1, 400000, s, sphere_origin, &ctx);
  expect_no_leaks(*b.frame, rays, TraceMode::kClosest, s.name + " closest", sphere_plausible, &ctx,
                  oracle);
  const std::vector<Ray> any = interior_rays(2, 200000, s, sphere_origin, &ctx);
  expect_no_leaks(*b.frame, any, TraceMode::kAny, s.name + " any", sphere_plausible, &ctx, oracle);
}

TEST(Watertight, IcosphereWithDeviceTransform) {
  // Rotation about an oblique axis, uniform scale 3, translation: the device applies it.
  SphereCtx ctx{{0, 0, 0}, 1.0, 0.9};
  const double c = std::cos(0.7), sn = std::sin(0.7), k = 3.0;
  // Rotation about (1,1,1)/sqrt(3) by 0.7 rad (Rodrigues), times 3.
  const double ax = 1 / std::sqrt(3.0);
  const double t = 1 - c;
  const double r[9] = {t * ax * ax + c,       t * ax * ax - sn * ax, t * ax * ax + sn * ax,
                       t * ax * ax + sn * ax, t * ax * ax + c,       t * ax * ax - sn * ax,
                       t * ax * ax - sn * ax, t * ax * ax + sn * ax, t * ax * ax + c};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) ctx.xf[row * 4 + col] = float(k * r[row * 3 + col]);
  }
  ctx.xf[3] = 5.0f;
  ctx.xf[7] = -2.0f;
  ctx.xf[11] = 1.5f;
  TestScene s = icosphere(4, 1.0f);
  s.meshes[0].transform = ctx.xf;
  Built b = build(s);
  const Oracle oracle(make_oracle_scene(s.meshes));
  // Rays are made in object space (origins inside, aimed at vertices and edges) and mapped to
  // world space with the same transform, so they still pass through the world-space vertices.
  const SphereCtx object{{0, 0, 0}, 1.0, 0.9};
  std::vector<Ray> rays = interior_rays(3, 200000, s, sphere_origin, &object);
  Transform lin = ctx.xf;
  lin[3] = lin[7] = lin[11] = 0;
  for (Ray& ray : rays) {
    const V3 o = apply_xf(ctx.xf, V3{ray.org[0], ray.org[1], ray.org[2]});
    const V3 d = apply_xf(lin, V3{ray.dir[0], ray.dir[1], ray.dir[2]});
    ray = ray_from(o, d);
  }
  expect_no_leaks(*b.frame, rays, TraceMode::kClosest, s.name + " transformed", sphere_plausible,
                  &ctx, oracle);
}

struct BoxCtx {
  V3 lo, hi;
  uint32_t n;
};

V3 box_origin(Rng& rng, const void* c) {
  const auto& b = *static_cast<const BoxCtx*>(c);
  V3 o;
  for (int a = 0; a < 3; ++a) {
    const double w = b.hi[a] - b.lo[a];
    o[a] = uni(rng, b.lo[a] + 1e-3 * w, b.hi[a] - 1e-3 * w);
  }
  // A quarter of the origins sit exactly on an interior lattice plane of one axis.
  const uint64_t pick = rng() % 12;
  if (pick < 3) {
    const int a = int(pick);
    const uint32_t i = 1 + uint32_t(rng() % (b.n - 1));
    o[a] = b.lo[a] + (b.hi[a] - b.lo[a]) * i / b.n;
  }
  return o;
}

bool box_plausible(const Ray& r, const Hit& h, const void* c) {
  const auto& b = *static_cast<const BoxCtx*>(c);
  const V3 x = V3{r.org[0], r.org[1], r.org[2]} + double(h.t) * V3{r.dir[0], r.dir[1], r.dir[2]};
  const double tol = 1e-5 * length(b.hi - b.lo);
  double nearest = INFINITY;
  for (int a = 0; a < 3; ++a) {
    nearest = std::min({nearest, std::fabs(x[a] - b.lo[a]), std::fabs(x[a] - b.hi[a])});
    if (x[a] < b.lo[a] - tol || x[a] > b.hi[a] + tol) return false;
  }
  return nearest <= tol;
}

TEST(Watertight, ClosedBoxOnGridPlanes) {
  // Bounds [0, 4]^3 with n = 16: every face and lattice line lies on a power-of-two grid plane.
  BoxCtx ctx{{0, 0, 0}, {4, 4, 4}, 16};
  const TestScene s = closed_box(ctx.n, ctx.lo, ctx.hi);
  Built b = build(s, {});
  const OracleScene os = make_oracle_scene(s.meshes);
  const Oracle oracle(os);
  TreeCheckOptions o;
  o.config = b.config;
  expect_tree_ok(*b.frame, os, o, s.name);
  const std::vector<Ray> rays = interior_rays(4, 300000, s, box_origin, &ctx);
  expect_no_leaks(*b.frame, rays, TraceMode::kClosest, s.name + " closest", box_plausible, &ctx,
                  oracle);
  const std::vector<Ray> any = interior_rays(5, 100000, s, box_origin, &ctx);
  expect_no_leaks(*b.frame, any, TraceMode::kAny, s.name + " any", box_plausible, &ctx, oracle);
}

TEST(Watertight, ClosedBoxOddSizes) {
  BoxCtx ctx{{-1.3, 0.7, 2.1}, {0.9, 5.2, 2.6}, 9};
  const TestScene s = closed_box(ctx.n, ctx.lo, ctx.hi);
  Built b = build(s);
  const Oracle oracle(make_oracle_scene(s.meshes));
  const std::vector<Ray> rays = interior_rays(6, 100000, s, box_origin, &ctx);
  expect_no_leaks(*b.frame, rays, TraceMode::kClosest, s.name, box_plausible, &ctx, oracle);
}

}  // namespace
}  // namespace pathkd::test

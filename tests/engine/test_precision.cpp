// Hit distances: rays leaving the surface of slivers never hit their own triangle, t agrees
// with a double-precision reference on slivers, needles and huge and tiny scales, and a ray
// starting on a triangle's edge with tmin = 0 hits it at t = 0.
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

V3 random_unit_vector(Rng& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (;;) {
    V3 v{g(rng), g(rng), g(rng)};
    const double l = length(v);
    if (l > 1e-6) return (1.0 / l) * v;
  }
}

V3 to_v3(const float* p) { return {p[0], p[1], p[2]}; }

/// Long crossing slivers: about 1 unit long and 1e-5 to 3e-4 wide, random orientations, in a
/// scene of size about 2 (the case that a float t formula gets wrong by 1e-2 of the distances).
TestScene crossing_slivers(uint64_t seed, uint32_t count, double min_width, double max_width) {
  Rng rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  TestScene s{"crossing slivers(seed=" + std::to_string(seed) + ")", {{}}};
  MeshData& m = s.meshes[0];
  for (uint32_t k = 0; k < count; ++k) {
    const V3 c{2 * u01(rng), 2 * u01(rng), 2 * u01(rng)};
    const V3 along = random_unit_vector(rng);
    V3 across = cross(along, random_unit_vector(rng));
    across = (1.0 / length(across)) * across;
    const double len = 0.5 + 0.5 * u01(rng);
    const double width = min_width * std::pow(max_width / min_width, u01(rng));
    const V3 p[3] = {c - (0.5 * len) * along, c + (0.5 * len) * along,
                     c + (0.2 * len * (u01(rng) - 0.5)) * along + width * across};
    for (const V3& v : p) {
      m.positions.insert(m.positions.end(), {float(v.x), float(v.y), float(v.z)});
      m.indices.push_back(uint32_t(m.indices.size()));
    }
  }
  return s;
}

/// Rays leaving a random point of a random triangle (computed in double, rounded to float) in
/// a random direction at least `min_cos` away from the triangle's plane, with the given tmin.
std::vector<Ray> rays_leaving_surface(uint64_t seed, size_t count, const TestScene& s, float tmin,
                                      double min_cos, std::vector<uint32_t>* sources) {
  Rng rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const MeshData& m = s.meshes[0];
  const uint32_t tris = uint32_t(m.indices.size() / 3);
  std::vector<Ray> rays;
  while (rays.size() < count) {
    const uint32_t t = uint32_t(u01(rng) * tris) % tris;
    const V3 a = to_v3(&m.positions[3 * m.indices[3 * t]]);
    const V3 b = to_v3(&m.positions[3 * m.indices[3 * t + 1]]);
    const V3 c = to_v3(&m.positions[3 * m.indices[3 * t + 2]]);
    double x = u01(rng), y = u01(rng);
    if (x + y > 1) x = 1 - x, y = 1 - y;
    const V3 p = a + x * (b - a) + y * (c - a);
    const V3 n = cross(b - a, c - a);
    const V3 d = random_unit_vector(rng);
    if (std::fabs(dot(n, d)) < min_cos * length(n)) continue;
    rays.push_back({{float(p.x), float(p.y), float(p.z)},
                    tmin,
                    {float(d.x), float(d.y), float(d.z)},
                    INFINITY});
    sources->push_back(t);
  }
  return rays;
}

TEST(Precision, RaysLeavingSliversNeverHitTheirOwnTriangle) {
  const TestScene s = crossing_slivers(101, 4000, 1e-5, 3e-4);
  Built b = build(s);
  const Oracle oracle(make_oracle_scene(s.meshes));
  std::vector<uint32_t> sources;
  const std::vector<Ray> rays = rays_leaving_surface(102, 4096, s, 3.5e-4f, 0.05, &sources);
  const std::vector<Hit> hits = b.frame->trace(rays, TraceMode::kClosest);
  size_t self_hits = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (hits[i].prim != sources[i]) continue;
    // Only wrong if the source triangle is not really hit beyond tmin (it never is: the origin
    // lies on it, so its exact t is within rounding of 0).
    const PairResult pr = oracle.test(rays[i], sources[i]);
    if (pr.status == PairStatus::kHit) continue;
    if (++self_hits <= 5) {
      std::printf("  ray %zu hits its own triangle %u at t %.9g (exact t %.3g): %s\n", i,
                  sources[i], hits[i].t, pr.t, describe_ray(rays[i]).c_str());
    }
  }
  EXPECT_EQ(self_hits, 0u) << self_hits << " of " << rays.size()
                           << " rays leaving a sliver hit their own triangle";
  expect_hits_match_both(*b.frame, oracle, rays, s.name + " rays leaving the surface");
}

/// For every engine hit, |t - t_ref| over the double-precision plane distance of the triangle
/// it names, in units of float ulps of t_ref; the largest and how many exceed `max_ulps`.
struct TError {
  double worst_ulps = 0;
  size_t over = 0;
  size_t hits = 0;
};

TError t_error(const Frame& frame, const Oracle& oracle, const OracleScene& os,
               std::span<const Ray> rays, double max_ulps) {
  const std::vector<Hit> hits = frame.trace(rays, TraceMode::kClosest);
  TError e;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (hits[i].prim == kInvalidId) continue;
    const uint32_t id = os.global_id(hits[i].mesh, hits[i].prim);
    const PairResult pr = oracle.test(rays[i], id);
    if (!std::isfinite(pr.t) || pr.t <= 0) continue;
    ++e.hits;
    const float tf = float(pr.t);
    const double ulp = double(std::nextafter(tf, INFINITY)) - double(tf);
    const double ulps = std::fabs(double(hits[i].t) - pr.t) / ulp;
    e.worst_ulps = std::max(e.worst_ulps, ulps);
    if (ulps > max_ulps) {
      if (++e.over <= 5) {
        std::printf("  ray %zu: t %.9g, reference %.12g (%.1f ulps): %s\n", i, hits[i].t, pr.t,
                    ulps, describe_ray(rays[i]).c_str());
      }
    }
  }
  return e;
}

struct ScaledScene {
  const char* name;
  TestScene (*make)();
};

void PrintTo(const ScaledScene& s, std::ostream* os) { *os << s.name; }

class TAccuracy : public ::testing::TestWithParam<ScaledScene> {};

TEST_P(TAccuracy, AgreesWithDoubleWithinTwoUlps) {
  if (!engine().device().has_fp64) {
    GTEST_SKIP() << "the device has no cl_khr_fp64: t comes from float arithmetic, which errs "
                    "on slivers by the coordinates' ulp over the sliver's width";
  }
  const TestScene s = GetParam().make();
  Built b = build(s);
  const OracleScene os = make_oracle_scene(s.meshes);
  const Oracle oracle(os);
  std::vector<Ray> rays = make_rays(RayKind::kAimed, 7, 3000, s);
  std::vector<Ray> more = make_rays(RayKind::kUnnormalized, 8, 1000, s);
  rays.insert(rays.end(), more.begin(), more.end());
  // Double t, rounded once to float: within one ulp; two leave room for the reference's own
  // rounding.
  const TError e = t_error(*b.frame, oracle, os, rays, 2.0);
  std::printf("[ info ] %s: %zu hits, worst t error %.2f float ulps\n", s.name.c_str(), e.hits,
              e.worst_ulps);
  EXPECT_GT(e.hits, rays.size() / 4) << "too few hits to judge";
  EXPECT_EQ(e.over, 0u) << e.over << " hits with t more than 2 ulps from the double reference";
}

TestScene slivers() { return crossing_slivers(201, 3000, 1e-5, 3e-4); }
TestScene needles() { return crossing_slivers(202, 3000, 1e-7, 1e-6); }
TestScene huge() { return scaled_scene(crossing_slivers(203, 2000, 1e-5, 3e-4), 1e13f); }
TestScene tiny() { return scaled_scene(crossing_slivers(204, 2000, 1e-5, 3e-4), 1e-12f); }
TestScene far_offset() { return offset_scene(crossing_slivers(205, 2000, 1e-4, 3e-3), 1e6f); }

INSTANTIATE_TEST_SUITE_P(Scales, TAccuracy,
                         ::testing::Values(ScaledScene{"slivers", slivers},
                                           ScaledScene{"needles", needles},
                                           ScaledScene{"huge", huge}, ScaledScene{"tiny", tiny},
                                           ScaledScene{"far_offset", far_offset}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Precision, RaysFromEdgesAtTminZeroHitAtZero) {
  // A closed box offset by 1e6 (float ulp 0.0625 there): rays start exactly on edges inside its
  // faces (grid lines of the 4 x 4 quads of a face, exact floats) with tmin = 0 and cross the
  // face there, into or out of the box. The origin lies on two coplanar triangles, so the
  // closest hit is at t = 0: watertightness gives it to one of them, and rounding t below tmin
  // must not turn it into a miss or a farther hit. (Rays that only graze the box's own edges,
  // touching the surface at the origin and leaving it, are ambiguous for the oracle and not
  // tested here.)
  const V3 lo{1e6, 1e6, 1e6}, hi{1e6 + 64, 1e6 + 32, 1e6 + 16};
  const TestScene s = closed_box(4, lo, hi);
  Built b = build(s);
  Rng rng(303);
  std::uniform_int_distribution<int> interior_line(1, 3);
  std::uniform_real_distribution<double> along(0.05, 3.95);
  std::vector<Ray> rays;
  const double lo_a[3] = {lo.x, lo.y, lo.z}, hi_a[3] = {hi.x, hi.y, hi.z};
  for (int i = 0; i < 2000; ++i) {
    const int face_axis = i % 3, line_axis = (face_axis + 1 + (i / 3) % 2) % 3;
    const int free_axis = 3 - face_axis - line_axis;
    double c[3];
    c[face_axis] = (i / 6) % 2 ? lo_a[face_axis] : hi_a[face_axis];
    const double step_line = (hi_a[line_axis] - lo_a[line_axis]) / 4;
    const double step_free = (hi_a[free_axis] - lo_a[free_axis]) / 4;
    c[line_axis] = lo_a[line_axis] + step_line * interior_line(rng);
    c[free_axis] = lo_a[free_axis] + step_free * along(rng);
    V3 d = random_unit_vector(rng);
    if (std::fabs(d[face_axis]) < 0.05) d[face_axis] = 0.5;  // across the face, not along it
    rays.push_back({{float(c[0]), float(c[1]), float(c[2])},
                    0.0f,
                    {float(d.x), float(d.y), float(d.z)},
                    INFINITY});
  }
  const std::vector<Hit> hits = b.frame->trace(rays, TraceMode::kClosest);
  size_t not_at_zero = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (hits[i].prim != kInvalidId && hits[i].t == 0.0f) continue;
    if (++not_at_zero <= 5) {
      std::printf("  ray %zu: %s -> %s\n", i, describe_ray(rays[i]).c_str(),
                  describe_hit(hits[i]).c_str());
    }
  }
  EXPECT_EQ(not_at_zero, 0u) << not_at_zero << " of " << rays.size()
                             << " rays starting on the surface did not hit it at t = 0";
}

TEST(Precision, ARayASixteenthOfAnUlpOutsideASliversEdgeMissesIt) {
  // Two slivers of the benchmark's slivers-1m and its primary ray 321088, as floats: the ray
  // passes outside the first sliver's long edge by a barycentric 3.7e-6 (about 4e-9, a
  // sixteenth of an ulp of the coordinates) and hits the second behind it. The float edge
  // functions cannot tell that side; the one within its rounding bound of zero is evaluated in
  // double from the vertices (triangle_test.cl, exact_edges), as the oracle does. The float
  // test took the ray for a hit of the first sliver at t = 1.8913. Both structures, one ray
  // per work-item and packets of 8 and 16 (16 copies of the ray form coherent packets).
  TestScene s{"two slivers of slivers-1m", {{}}};
  MeshData& m = s.meshes[0];
  m.positions = {0x1.9c883ep-1f, 0x1.1c3a92p-5f, 0x1.f0cbf8p-1f, 0x1.9c883ep-1f, 0x1.f5a1eep-1f,
                 0x1.f0cbf8p-1f, 0x1.9c1be2p-1f, 0x1.1c3a92p-5f, 0x1.f115b4p-1f,  // missed
                 0x1.12004cp-5f, 0x1.e5b942p-1f, 0x1.e20a2p-1f,  0x1.f40f7ep-1f, 0x1.e5b942p-1f,
                 0x1.e20a2p-1f,  0x1.12004cp-5f, 0x1.e63886p-1f, 0x1.e1eac8p-1f};  // hit
  m.indices = {0, 1, 2, 3, 4, 5};
  const Ray ray{{0x1.7de61ep+0f, 0x1.45798p+0f, 0x1.5a1c96p+1f},
                0.0f,
                {-0x1.7376c2p-2f, -0x1.57a50ep-3f, -0x1.d55376p-1f},
                INFINITY};
  const Oracle oracle(make_oracle_scene(s.meshes));
  const OracleHit want = oracle.closest(ray);
  ASSERT_EQ(want.tri, 1u) << "the oracle does not see the ray miss the first sliver";
  const std::vector<Ray> rays(16, ray);
  for (const Structure structure : {Structure::kKd, Structure::kBvh}) {
    for (const uint32_t width : {1u, 8u, 16u}) {
      BuildConfig config;
      config.structure = structure;
      config.rays_per_work_item = width;
      Scene scene(engine(), s.meshes, config);
      const std::shared_ptr<const Frame> frame = scene.build();
      const std::vector<Hit> hits = frame->trace(rays, TraceMode::kClosest);
      const std::string what = std::string(structure == Structure::kKd ? "kd" : "BVH") + ", " +
                               std::to_string(width) + " rays a work-item";
      for (const Hit& hit : hits) {
        EXPECT_EQ(hit.prim, 1u) << what << ": " << describe_hit(hit);
        EXPECT_NEAR(hit.t, want.t, 1e-6) << what;
      }
      const std::vector<Hit> any = frame->trace(rays, TraceMode::kAny);
      EXPECT_EQ(any[0].prim, 1u) << what << " (any hit): " << describe_hit(any[0]);
    }
  }
}

TEST(Precision, RaysGrazingSliverEdgesTakeTheExactSide) {
  // Rays aimed at points a few billionths inside and outside the edges of long slivers (1e-6
  // to 1e-4 wide, about 1 long, coordinates about 1: a float ulp is 1.2e-7 there), each group
  // of 8 sharing a direction so that packets stay coherent. The float edge functions cannot
  // tell these sides apart; the test decides every edge function within its error bound of
  // zero in double (triangle_test.cl, kEdgeError), and must then agree with the exact oracle
  // on every ray: the same closest triangle, none excused. A bound too small to cover the
  // float rounding fails here: the test passes with kEdgeError at 2^-23 and above and fails
  // at 2^-24 and below (kd and BVH, one ray or 8 a work-item), so 2^-20 holds a factor of 8.
  const TestScene s = crossing_slivers(41, 300, 1e-6, 1e-4);
  const MeshData& m = s.meshes[0];
  Rng rng(42);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double offsets[8] = {-4e-8, -1e-8, -3e-9, -1e-9, 1e-9, 3e-9, 1e-8, 4e-8};
  std::vector<Ray> rays;
  for (uint32_t t = 0; t < m.indices.size() / 3; ++t) {
    const V3 v[3] = {to_v3(&m.positions[3 * m.indices[3 * t]]),
                     to_v3(&m.positions[3 * m.indices[3 * t + 1]]),
                     to_v3(&m.positions[3 * m.indices[3 * t + 2]])};
    const V3 n = cross(v[1] - v[0], v[2] - v[0]);
    for (int e = 0; e < 3; ++e) {
      const V3 a = v[e], b = v[(e + 1) % 3], c = v[(e + 2) % 3];
      V3 inward = cross(n, b - a);
      inward = (1.0 / length(inward)) * inward;
      if (dot(inward, c - a) < 0) inward = -1.0 * inward;
      V3 d = random_unit_vector(rng);
      while (std::fabs(dot(n, d)) < 0.3 * length(n)) d = random_unit_vector(rng);
      const V3 q = a + (0.1 + 0.8 * u01(rng)) * (b - a);
      for (double offset : offsets) {
        const V3 o = (q + offset * inward) - 1.3 * d;
        rays.push_back({{float(o.x), float(o.y), float(o.z)},
                        0.0f,
                        {float(d.x), float(d.y), float(d.z)},
                        INFINITY});
      }
    }
  }
  // The oracle without margins (closest_hits: the watertight test in double, every pair
  // definite): the margins of Oracle would excuse exactly these rays.
  const std::vector<OracleHit> want = closest_hits(m.positions, m.indices, rays, 2);
  size_t hits = 0;
  for (const OracleHit& w : want) hits += w.hit() ? 1 : 0;
  // Both sides of the edges are taken: about half the rays hit their sliver.
  ASSERT_GT(hits, rays.size() / 4);
  ASSERT_LT(hits, rays.size() * 3 / 4);
  for (const Structure structure : {Structure::kKd, Structure::kBvh}) {
    for (const uint32_t width : {1u, 8u}) {
      BuildConfig config;
      config.structure = structure;
      config.rays_per_work_item = width;
      Scene scene(engine(), s.meshes, config);
      const std::vector<Hit> got = scene.build()->trace(rays, TraceMode::kClosest);
      const std::string what = std::string(structure == Structure::kKd ? "kd" : "BVH") + ", " +
                               std::to_string(width) + " rays a work-item";
      size_t wrong = 0;
      for (size_t i = 0; i < rays.size(); ++i) {
        const uint32_t expected = want[i].hit() ? want[i].tri : kInvalidId;
        if (got[i].prim != expected && ++wrong <= 5) {
          ADD_FAILURE() << what << ": ray " << i << " hit " << describe_hit(got[i])
                        << ", the oracle's triangle " << int64_t(want[i].hit() ? want[i].tri : -1);
        }
      }
      EXPECT_EQ(wrong, 0u) << what << ": rays on the wrong side of an edge, of " << rays.size();
    }
  }
}

}  // namespace
}  // namespace pathkd::test

// pathkd-trace run as a process on files this test writes, its OUT records
// checked against a double-precision brute-force oracle and its stats JSON
// against the run. A failure prints the seed of the scene and rays.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "test_files.hpp"

namespace pathkd::test {
namespace {

constexpr uint32_t kMiss = 0xFFFFFFFFu;
constexpr float kInf = std::numeric_limits<float>::infinity();

struct RayRecord {
  float org[3];
  float tmin;
  float dir[3];
  float tmax;
};
struct HitRecord {
  float t;
  uint32_t prim;
  float u;
  float v;
};
static_assert(sizeof(RayRecord) == 32 && sizeof(HitRecord) == 16);

struct RunResult {
  int exit_code = -1;
  std::string err;
};

RunResult run_trace(const TempDir& dir, const std::string& args) {
  const std::string err_path = dir.path("stderr.txt");
  const std::string command =
      std::string("'") + PATHKD_TRACE_EXE + "' " + args + " 2> '" + err_path + "'";
  const int status = std::system(command.c_str());
  RunResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_path);
  std::stringstream text;
  text << in.rdbuf();
  result.err = text.str();
  return result;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

struct Triangle {
  double p[3][3];
};

// Möller-Trumbore in double precision, without an epsilon: t, u (weight of the
// second vertex), v (third), and the smallest barycentric weight, which tells
// how close to an edge the hit is.
struct OracleHit {
  bool hit = false;
  double t = 0, u = 0, v = 0, edge = 0;
  double cosine = 0;  // |cos| of the angle between the ray and the triangle's normal
};

OracleHit intersect(const Triangle& tri, const RayRecord& ray) {
  const double* a = tri.p[0];
  double e1[3], e2[3], o[3], d[3];
  for (int i = 0; i < 3; ++i) {
    e1[i] = tri.p[1][i] - a[i];
    e2[i] = tri.p[2][i] - a[i];
    o[i] = double(ray.org[i]) - a[i];
    d[i] = ray.dir[i];
  }
  const auto cross = [](const double* x, const double* y, double* z) {
    z[0] = x[1] * y[2] - x[2] * y[1];
    z[1] = x[2] * y[0] - x[0] * y[2];
    z[2] = x[0] * y[1] - x[1] * y[0];
  };
  const auto dot = [](const double* x, const double* y) {
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
  };
  double pv[3], qv[3];
  cross(d, e2, pv);
  const double det = dot(e1, pv);
  OracleHit h;
  if (det == 0) return h;
  const double inv = 1.0 / det;
  h.u = dot(o, pv) * inv;
  cross(o, e1, qv);
  h.v = dot(d, qv) * inv;
  h.t = dot(e2, qv) * inv;
  h.edge = std::min({h.u, h.v, 1 - h.u - h.v});
  double n[3];
  cross(e1, e2, n);
  h.cosine = std::fabs(det) / (std::sqrt(dot(d, d)) * std::sqrt(dot(n, n)));
  h.hit = h.edge >= 0 && h.t >= ray.tmin && h.t <= ray.tmax;
  return h;
}

// A seeded triangle soup in [0, 1]^3 with one quad (two fan triangles) first.
struct Scene {
  std::vector<std::array<double, 3>> vertices;
  std::vector<Triangle> triangles;
  std::string obj;
};

Scene make_scene(uint32_t seed, int soup_triangles) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scene s;
  std::ostringstream obj;
  obj.precision(9);
  const auto add_vertex = [&](double x, double y, double z) {
    // Positions go through float in the file; the oracle uses the same floats.
    const std::array<double, 3> v = {double(float(x)), double(float(y)), double(float(z))};
    s.vertices.push_back(v);
    obj << "v " << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
  };
  add_vertex(0.0, 0.0, 0.5);
  add_vertex(1.0, 0.0, 0.5);
  add_vertex(1.0, 1.0, 0.55);
  add_vertex(0.0, 1.0, 0.5);
  obj << "f 1 2 3 4\n";
  for (int k = 0; k < soup_triangles; ++k) {
    const double c[3] = {unit(rng), unit(rng), unit(rng)};
    for (int v = 0; v < 3; ++v) {
      add_vertex(c[0] + 0.15 * (unit(rng) - 0.5), c[1] + 0.15 * (unit(rng) - 0.5),
                 c[2] + 0.15 * (unit(rng) - 0.5));
    }
    obj << "f -3 -2 -1\n";
  }
  const auto tri = [&](size_t a, size_t b, size_t c) {
    Triangle t;
    for (int i = 0; i < 3; ++i) {
      t.p[0][i] = s.vertices[a][i];
      t.p[1][i] = s.vertices[b][i];
      t.p[2][i] = s.vertices[c][i];
    }
    s.triangles.push_back(t);
  };
  tri(0, 1, 2);
  tri(0, 2, 3);
  for (int k = 0; k < soup_triangles; ++k) tri(4 + 3 * k, 5 + 3 * k, 6 + 3 * k);
  s.obj = obj.str();
  return s;
}

// Rays from outside the unit box: most aimed at interior points of random
// triangles, some in random directions, some with finite [tmin, tmax] windows.
std::vector<RayRecord> make_rays(uint32_t seed, const Scene& scene, int count) {
  std::mt19937 rng(seed ^ 0x9e3779b9u);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<RayRecord> rays;
  for (int i = 0; i < count; ++i) {
    RayRecord r{};
    double o[3], target[3];
    for (int a = 0; a < 3; ++a) o[a] = 0.5 + 2.0 * (unit(rng) - 0.5) * 2.0;
    o[rng() % 3] = unit(rng) < 0.5 ? -1.5 : 2.5;
    const Triangle& t = scene.triangles[rng() % scene.triangles.size()];
    // An interior point, at least 0.05 in barycentric terms from every edge.
    double b1 = 0, b2 = 0;
    do {
      b1 = 0.05 + 0.9 * unit(rng);
      b2 = 0.05 + 0.9 * unit(rng);
    } while (b1 + b2 > 0.95);
    for (int a = 0; a < 3; ++a) {
      target[a] = t.p[0][a] + b1 * (t.p[1][a] - t.p[0][a]) + b2 * (t.p[2][a] - t.p[0][a]);
    }
    const bool random_direction = i % 5 == 4;
    // Unnormalized on purpose: the target lies at t = 1 / scale.
    const double scale = 0.5 + unit(rng);
    for (int a = 0; a < 3; ++a) {
      r.org[a] = float(o[a]);
      r.dir[a] = float(random_direction ? unit(rng) - 0.5 : (target[a] - o[a]) * scale);
    }
    r.tmin = 0;
    r.tmax = kInf;
    if (i % 7 == 3) {
      r.tmin = float(0.2 * unit(rng));
      r.tmax = float(r.tmin + 2.0 * unit(rng));
    }
    rays.push_back(r);
  }
  return rays;
}

struct Oracle {
  int prim = -1;
  OracleHit hit;
};

Oracle closest(const Scene& scene, const RayRecord& ray) {
  Oracle best;
  for (size_t k = 0; k < scene.triangles.size(); ++k) {
    const OracleHit h = intersect(scene.triangles[k], ray);
    if (h.hit && (best.prim < 0 || h.t < best.hit.t)) {
      best.prim = int(k);
      best.hit = h;
    }
  }
  return best;
}

// How near an edge a case must be for a disagreement on which triangle (or
// whether any) was hit to be the two tests' rounding rather than a bug.
constexpr double kEdgeTolerance = 1e-5;

void write_inputs(const TempDir& dir, const Scene& scene, const std::vector<RayRecord>& rays) {
  write_file(dir.path("mesh.obj"), scene.obj);
  std::string bytes(rays.size() * sizeof(RayRecord), '\0');
  std::memcpy(bytes.data(), rays.data(), bytes.size());
  write_file(dir.path("rays.bin"), bytes);
}

std::vector<HitRecord> read_hits(const std::string& path, size_t expected) {
  const std::string bytes = read_bytes(path);
  EXPECT_EQ(bytes.size(), expected * sizeof(HitRecord));
  std::vector<HitRecord> hits(bytes.size() / sizeof(HitRecord));
  std::memcpy(hits.data(), bytes.data(), hits.size() * sizeof(HitRecord));
  return hits;
}

constexpr uint32_t kSeed = 7151;
constexpr int kSoup = 300;
constexpr int kRays = 3000;

TEST(TraceCli, ClosestHitsMatchBruteForceAndStatsDescribeTheRun) {
  TempDir dir;
  const Scene scene = make_scene(kSeed, kSoup);
  const std::vector<RayRecord> rays = make_rays(kSeed, scene, kRays);
  write_inputs(dir, scene, rays);
  const RunResult run =
      run_trace(dir, dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " + dir.path("out.bin") +
                         " --rebuilds 3 --stats " + dir.path("stats.json"));
  ASSERT_EQ(run.exit_code, 0) << "seed " << kSeed << "\n" << run.err;
  const std::vector<HitRecord> hits = read_hits(dir.path("out.bin"), rays.size());
  ASSERT_EQ(hits.size(), rays.size());

  size_t oracle_hits = 0, tolerated = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    SCOPED_TRACE("seed " + std::to_string(kSeed) + " ray " + std::to_string(i));
    const Oracle want = closest(scene, rays[i]);
    const HitRecord& got = hits[i];
    if (want.prim >= 0) ++oracle_hits;
    if (want.prim < 0 || got.prim == kMiss) {
      if ((want.prim < 0) != (got.prim == kMiss)) {
        // Only a hit grazing an edge may be seen by one test and not the other.
        const bool grazing =
            want.prim >= 0
                ? want.hit.edge < kEdgeTolerance
                : got.prim < scene.triangles.size() &&
                      intersect(scene.triangles[got.prim], rays[i]).edge > -kEdgeTolerance;
        EXPECT_TRUE(grazing) << "oracle prim " << want.prim << ", tool prim " << got.prim;
        ++tolerated;
      } else {
        EXPECT_TRUE(std::isinf(got.t) && got.t > 0) << "a miss must report t = +inf";
      }
      continue;
    }
    ASSERT_LT(got.prim, scene.triangles.size());
    const double tolerance = 1e-5 * std::max(1.0, std::fabs(want.hit.t));
    EXPECT_NEAR(got.t, want.hit.t, tolerance);
    if (got.prim != uint32_t(want.prim)) {
      // Another triangle at the same distance (a shared edge) is also correct.
      const OracleHit other = intersect(scene.triangles[got.prim], rays[i]);
      EXPECT_TRUE(other.edge > -kEdgeTolerance && std::fabs(other.t - want.hit.t) <= tolerance)
          << "oracle prim " << want.prim << " t " << want.hit.t << ", tool prim " << got.prim;
      ++tolerated;
      continue;
    }
    // Float barycentrics lose accuracy as 1 / |cos| of the angle between ray
    // and normal (the 2D edge functions of a grazing ray nearly cancel).
    const double uv_tolerance = 1e-4 / std::max(want.hit.cosine, 1e-3);
    EXPECT_NEAR(got.u, want.hit.u, uv_tolerance) << "cos " << want.hit.cosine;
    EXPECT_NEAR(got.v, want.hit.v, uv_tolerance) << "cos " << want.hit.cosine;
  }
  // The scene and rays are made so that both outcomes are common.
  EXPECT_GT(oracle_hits, rays.size() / 2);
  EXPECT_LT(oracle_hits, rays.size());
  EXPECT_LE(tolerated, rays.size() / 100);

  std::ifstream stats_in(dir.path("stats.json"));
  ASSERT_TRUE(stats_in.good()) << run.err;
  const nlohmann::json stats = nlohmann::json::parse(stats_in);
  const size_t triangles = scene.triangles.size();
  EXPECT_EQ(stats.at("triangles").get<size_t>(), triangles);
  EXPECT_EQ(stats.at("rays").get<size_t>(), rays.size());
  EXPECT_EQ(stats.at("rebuilds").get<int>(), 3);
  EXPECT_EQ(stats.at("mode").get<std::string>(), "closest");
  EXPECT_NEAR(stats.at("hits").get<double>(), double(oracle_hits), double(tolerated));
  const auto builds = stats.at("build_ms").get<std::vector<double>>();
  ASSERT_EQ(builds.size(), 3u);
  const double median = stats.at("build_ms_median").get<double>();
  EXPECT_GE(median, stats.at("build_ms_min").get<double>());
  EXPECT_LE(median, stats.at("build_ms_max").get<double>());
  EXPECT_GT(median, 0.0);
  EXPECT_GT(stats.at("trace_ms").get<double>(), 0.0);
  EXPECT_GE(stats.at("nodes").get<uint64_t>(), 1u);
  EXPECT_GE(stats.at("leaves").get<uint64_t>(), 2u);
  EXPECT_EQ(stats.at("leaves").get<uint64_t>(), stats.at("nodes").get<uint64_t>() + 1)
      << "a binary tree has one more leaf than internal nodes";
  EXPECT_GE(stats.at("max_depth").get<uint64_t>(), 1u);
  // Every triangle is referenced by at least one leaf or by the oversized list.
  EXPECT_GE(stats.at("refs_per_triangle").get<double>(), 1.0);
  EXPECT_NEAR(
      stats.at("refs_per_triangle").get<double>(),
      double(stats.at("references").get<uint64_t>() + stats.at("oversized").get<uint64_t>()) /
          triangles,
      1e-9);
  EXPECT_GT(stats.at("tree_bytes").get<uint64_t>(), 0u);
  EXPECT_GE(stats.at("peak_build_bytes").get<uint64_t>(), stats.at("tree_bytes").get<uint64_t>());
  EXPECT_FALSE(stats.at("device").get<std::string>().empty());
}

TEST(TraceCli, AnyHitAgreesWithBruteForceOnHitOrMiss) {
  TempDir dir;
  const Scene scene = make_scene(kSeed + 1, kSoup);
  const std::vector<RayRecord> rays = make_rays(kSeed + 1, scene, kRays);
  write_inputs(dir, scene, rays);
  const RunResult run = run_trace(dir, dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " +
                                           dir.path("out.bin") + " --mode any --quiet");
  ASSERT_EQ(run.exit_code, 0) << "seed " << kSeed + 1 << "\n" << run.err;
  EXPECT_TRUE(run.err.empty()) << "--quiet printed: " << run.err;
  const std::vector<HitRecord> hits = read_hits(dir.path("out.bin"), rays.size());
  ASSERT_EQ(hits.size(), rays.size());
  size_t tolerated = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    SCOPED_TRACE("seed " + std::to_string(kSeed + 1) + " ray " + std::to_string(i));
    const Oracle want = closest(scene, rays[i]);
    if (hits[i].prim == kMiss) {
      if (want.prim >= 0) {
        EXPECT_LT(want.hit.edge, kEdgeTolerance) << "missed oracle prim " << want.prim;
        ++tolerated;
      }
      continue;
    }
    ASSERT_LT(hits[i].prim, scene.triangles.size());
    // Any hit triangle will do, as long as the ray really hits it in its window.
    const OracleHit h = intersect(scene.triangles[hits[i].prim], rays[i]);
    const double tolerance = 1e-5 * std::max(1.0, std::fabs(h.t));
    EXPECT_TRUE(h.edge > -kEdgeTolerance && h.t >= rays[i].tmin - tolerance &&
                h.t <= rays[i].tmax + tolerance)
        << "prim " << hits[i].prim << " is not hit (t " << h.t << ", edge " << h.edge << ")";
  }
  EXPECT_LE(tolerated, rays.size() / 100);
}

TEST(TraceCli, EmptyMeshMissesEveryRayAndEmptyRaysGiveEmptyOut) {
  TempDir dir;
  write_file(dir.path("empty.obj"), "# nothing\n");
  std::vector<RayRecord> rays(5, RayRecord{{0, 0, 0}, 0, {1, 0, 0}, kInf});
  std::string bytes(rays.size() * sizeof(RayRecord), '\0');
  std::memcpy(bytes.data(), rays.data(), bytes.size());
  write_file(dir.path("rays.bin"), bytes);
  RunResult run = run_trace(
      dir, dir.path("empty.obj") + " " + dir.path("rays.bin") + " " + dir.path("out.bin"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const HitRecord& h : read_hits(dir.path("out.bin"), rays.size())) {
    EXPECT_EQ(h.prim, kMiss);
    EXPECT_TRUE(std::isinf(h.t));
  }

  write_file(dir.path("mesh.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  write_file(dir.path("none.bin"), "");
  run = run_trace(dir,
                  dir.path("mesh.obj") + " " + dir.path("none.bin") + " " + dir.path("out2.bin"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(std::filesystem::exists(dir.path("out2.bin")));
  EXPECT_EQ(std::filesystem::file_size(dir.path("out2.bin")), 0u);
}

TEST(TraceCli, ErrorsGoToStderrWithNonZeroExitAndNoOut) {
  TempDir dir;
  write_file(dir.path("mesh.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  write_file(dir.path("rays.bin"), std::string(32, '\0'));
  write_file(dir.path("odd.bin"), std::string(33, '\0'));
  write_file(dir.path("bad.obj"), "v 0 0 0\nf 1 2 3\n");
  const std::string out = dir.path("out.bin");

  RunResult run = run_trace(dir, dir.path("absent.obj") + " " + dir.path("rays.bin") + " " + out);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("absent.obj"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("io_error"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(out)) << "a failed run left OUT behind";

  run = run_trace(dir, dir.path("bad.obj") + " " + dir.path("rays.bin") + " " + out);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("line 2"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(out));

  run = run_trace(dir, dir.path("mesh.obj") + " " + dir.path("odd.bin") + " " + out);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("multiple of the 32-byte"), std::string::npos) << run.err;

  run = run_trace(dir,
                  dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " + dir.path("rays.bin"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(std::filesystem::file_size(dir.path("rays.bin")), 32u) << "OUT overwrote its input";

  run = run_trace(
      dir, dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " + out + " --mode nearest");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--mode"), std::string::npos) << run.err;

  run = run_trace(dir,
                  dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " + out + " --rebuilds 0");
  EXPECT_EQ(run.exit_code, 2);

  run = run_trace(dir, dir.path("mesh.obj"));
  EXPECT_EQ(run.exit_code, 2);
}

TEST(TraceCli, HelpDocumentsOptionsAndFileFormats) {
  TempDir dir;
  const std::string help_path = dir.path("help.txt");
  const RunResult run = run_trace(dir, "--help > '" + help_path + "'");
  EXPECT_EQ(run.exit_code, 0);
  const std::string help = read_bytes(help_path);
  for (const char* needle : {"MESH", "RAYS", "OUT", "--mode", "--rebuilds", "--stats", "--device",
                             "ox oy oz tmin dx dy dz tmax", "0xFFFFFFFF", ".ply.gz", ".glb", ".off",
                             "build_ms_median", "peak_build_bytes", "PATHKD_DEVICE"}) {
    EXPECT_NE(help.find(needle), std::string::npos) << "--help lacks " << needle;
  }
}

}  // namespace
}  // namespace pathkd::test

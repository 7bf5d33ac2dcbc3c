// pathkd-trace run as a process on files this test writes, its OUT records
// checked against the double-precision brute-force oracle (tests/oracle, the
// engine tests' judge) and its stats JSON against the run. A failure prints the
// seed of the scene and rays.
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

#include "oracle.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// OUT's record: pathkd::Hit without the mesh (one mesh per file). RAYS' record
// is pathkd::Ray itself.
struct HitRecord {
  float t;
  uint32_t prim;
  float u;
  float v;
};
static_assert(sizeof(Ray) == 32 && sizeof(HitRecord) == 16);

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

// A seeded triangle soup in [0, 1]^3 with one quad (two fan triangles) first,
// as an OBJ file and as the mesh the oracle judges by.
struct Scene {
  MeshData mesh;
  std::string obj;
  size_t triangles() const { return mesh.indices.size() / 3; }
  /// Vertex k of triangle `tri`, in double.
  std::array<double, 3> vertex(size_t tri, int k) const {
    const float* p = &mesh.positions[3 * size_t(mesh.indices[3 * tri + k])];
    return {p[0], p[1], p[2]};
  }
};

Scene make_scene(uint32_t seed, int soup_triangles) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scene s;
  std::ostringstream obj;
  obj.precision(9);
  const auto add_vertex = [&](double x, double y, double z) {
    // Positions go through float in the file (9 digits read back exactly); the
    // oracle uses the same floats.
    for (double c : {x, y, z}) s.mesh.positions.push_back(float(c));
    obj << "v " << float(x) << ' ' << float(y) << ' ' << float(z) << '\n';
  };
  add_vertex(0.0, 0.0, 0.5);
  add_vertex(1.0, 0.0, 0.5);
  add_vertex(1.0, 1.0, 0.55);
  add_vertex(0.0, 1.0, 0.5);
  obj << "f 1 2 3 4\n";
  for (int k = 0; k < soup_triangles; ++k) {
    const double c[3] = {unit(rng), unit(rng), unit(rng)};
    for (int v = 0; v < 3; ++v) {
      const double x = unit(rng), y = unit(rng), z = unit(rng);  // in this order everywhere
      add_vertex(c[0] + 0.15 * (x - 0.5), c[1] + 0.15 * (y - 0.5), c[2] + 0.15 * (z - 0.5));
    }
    obj << "f -3 -2 -1\n";
  }
  // The quad's fan (v0, vi, vi+1), then the soup in file order: pathkd-trace's order.
  s.mesh.indices = {0, 1, 2, 0, 2, 3};
  for (uint32_t k = 0; k < uint32_t(soup_triangles); ++k) {
    s.mesh.indices.insert(s.mesh.indices.end(), {4 + 3 * k, 5 + 3 * k, 6 + 3 * k});
  }
  s.obj = obj.str();
  return s;
}

// Rays from outside the unit box: most aimed at interior points of random
// triangles, some in random directions, some with finite [tmin, tmax] windows.
std::vector<Ray> make_rays(uint32_t seed, const Scene& scene, int count) {
  std::mt19937 rng(seed ^ 0x9e3779b9u);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Ray> rays;
  for (int i = 0; i < count; ++i) {
    Ray r{};
    double o[3], target[3];
    for (int a = 0; a < 3; ++a) o[a] = 0.5 + 2.0 * (unit(rng) - 0.5) * 2.0;
    o[rng() % 3] = unit(rng) < 0.5 ? -1.5 : 2.5;
    const size_t tri = rng() % scene.triangles();
    const auto p0 = scene.vertex(tri, 0), p1 = scene.vertex(tri, 1), p2 = scene.vertex(tri, 2);
    // An interior point, at least 0.05 in barycentric terms from every edge.
    double b1 = 0, b2 = 0;
    do {
      b1 = 0.05 + 0.9 * unit(rng);
      b2 = 0.05 + 0.9 * unit(rng);
    } while (b1 + b2 > 0.95);
    for (int a = 0; a < 3; ++a) {
      target[a] = p0[a] + b1 * (p1[a] - p0[a]) + b2 * (p2[a] - p0[a]);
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

void write_inputs(const TempDir& dir, const Scene& scene, const std::vector<Ray>& rays) {
  write_file(dir.path("mesh.obj"), scene.obj);
  std::string bytes(rays.size() * sizeof(Ray), '\0');
  std::memcpy(bytes.data(), rays.data(), bytes.size());
  write_file(dir.path("rays.bin"), bytes);
}

// OUT's records as pathkd::Hit (mesh 0, or kInvalidId on a miss).
std::vector<Hit> read_hits(const std::string& path, size_t expected) {
  const std::string bytes = read_bytes(path);
  EXPECT_EQ(bytes.size(), expected * sizeof(HitRecord));
  std::vector<HitRecord> records(bytes.size() / sizeof(HitRecord));
  std::memcpy(records.data(), bytes.data(), records.size() * sizeof(HitRecord));
  std::vector<Hit> hits;
  for (const HitRecord& r : records) {
    hits.push_back({r.t, r.prim, r.u, r.v, r.prim == kInvalidId ? kInvalidId : 0});
  }
  return hits;
}

// Every OUT record judged by the oracle (tests/oracle): no failure, few rays
// excused (edge-grazing), both outcomes common.
Comparison expect_oracle_agrees(const Scene& scene, std::span<const Ray> rays,
                                std::span<const Hit> hits, TraceMode mode, uint32_t seed) {
  const Oracle oracle(make_oracle_scene(std::span<const MeshData>(&scene.mesh, 1)));
  const Comparison c = oracle.compare(rays, hits, mode);
  EXPECT_EQ(c.failures, 0u) << "seed " << seed << ": " << c.summary();
  for (const std::string& report : c.reports) ADD_FAILURE() << "seed " << seed << ": " << report;
  // The scene and rays are made so that both outcomes are common.
  EXPECT_GT(c.oracle_hits, rays.size() / 2) << c.summary();
  EXPECT_LT(c.oracle_hits, rays.size()) << c.summary();
  EXPECT_LE(c.excused, rays.size() / 100) << c.summary();
  return c;
}

constexpr uint32_t kSeed = 7151;
constexpr int kSoup = 300;
constexpr int kRays = 3000;

TEST(TraceCli, ClosestHitsMatchBruteForceAndStatsDescribeTheRun) {
  TempDir dir;
  const Scene scene = make_scene(kSeed, kSoup);
  const std::vector<Ray> rays = make_rays(kSeed, scene, kRays);
  write_inputs(dir, scene, rays);
  const RunResult run =
      run_trace(dir, dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " + dir.path("out.bin") +
                         " --rebuilds 3 --stats " + dir.path("stats.json"));
  ASSERT_EQ(run.exit_code, 0) << "seed " << kSeed << "\n" << run.err;
  const std::vector<Hit> hits = read_hits(dir.path("out.bin"), rays.size());
  ASSERT_EQ(hits.size(), rays.size());
  const Comparison c = expect_oracle_agrees(scene, rays, hits, TraceMode::kClosest, kSeed);

  std::ifstream stats_in(dir.path("stats.json"));
  ASSERT_TRUE(stats_in.good()) << run.err;
  const nlohmann::json stats = nlohmann::json::parse(stats_in);
  const size_t triangles = scene.triangles();
  EXPECT_EQ(stats.at("triangles").get<size_t>(), triangles);
  EXPECT_EQ(stats.at("rays").get<size_t>(), rays.size());
  EXPECT_EQ(stats.at("rebuilds").get<int>(), 3);
  EXPECT_EQ(stats.at("mode").get<std::string>(), "closest");
  EXPECT_EQ(stats.at("hits").get<uint64_t>(), c.engine_hits);
  EXPECT_NEAR(stats.at("hits").get<double>(), double(c.oracle_hits), double(c.excused));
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
  const std::vector<Ray> rays = make_rays(kSeed + 1, scene, kRays);
  write_inputs(dir, scene, rays);
  const RunResult run = run_trace(dir, dir.path("mesh.obj") + " " + dir.path("rays.bin") + " " +
                                           dir.path("out.bin") + " --mode any --quiet");
  ASSERT_EQ(run.exit_code, 0) << "seed " << kSeed + 1 << "\n" << run.err;
  EXPECT_TRUE(run.err.empty()) << "--quiet printed: " << run.err;
  const std::vector<Hit> hits = read_hits(dir.path("out.bin"), rays.size());
  ASSERT_EQ(hits.size(), rays.size());
  expect_oracle_agrees(scene, rays, hits, TraceMode::kAny, kSeed + 1);
}

TEST(TraceCli, EmptyMeshMissesEveryRayAndEmptyRaysGiveEmptyOut) {
  TempDir dir;
  write_file(dir.path("empty.obj"), "# nothing\n");
  std::vector<Ray> rays(5, Ray{{0, 0, 0}, 0, {1, 0, 0}, kInf});
  std::string bytes(rays.size() * sizeof(Ray), '\0');
  std::memcpy(bytes.data(), rays.data(), bytes.size());
  write_file(dir.path("rays.bin"), bytes);
  RunResult run = run_trace(
      dir, dir.path("empty.obj") + " " + dir.path("rays.bin") + " " + dir.path("out.bin"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const Hit& h : read_hits(dir.path("out.bin"), rays.size())) {
    EXPECT_EQ(h.prim, kInvalidId);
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

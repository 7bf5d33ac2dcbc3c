// Reads the output of `pathkd-bench --quick` (bench_quick_run) and checks what
// the smoke test promises: results.json with the required fields, the
// three charts, and pathkd agreeing with the brute-force oracle on every ray.
// No timing is asserted.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

std::filesystem::path g_out;

nlohmann::json load_results() {
  std::ifstream f(g_out / "results.json");
  EXPECT_TRUE(f.good()) << "no " << (g_out / "results.json");
  return nlohmann::json::parse(f);
}

TEST(BenchQuick, ChartsExist) {
  for (const char* name : {"chart_frontier.png", "chart_accuracy.png", "chart_build_scaling.png"}) {
    std::filesystem::path p = g_out / name;
    ASSERT_TRUE(std::filesystem::exists(p)) << p;
    EXPECT_GT(std::filesystem::file_size(p), 1000u) << p;
  }
}

TEST(BenchQuick, RecordsHaveTheRequiredFields) {
  nlohmann::json doc = load_results();
  ASSERT_TRUE(doc["records"].is_array());
  ASSERT_FALSE(doc["records"].empty());
  for (const auto& r : doc["records"])
    for (const char* key : {"scene", "triangles", "system", "config", "build_ms_median",
                            "build_ms_p90", "build_ms_cold", "primary_ms", "primary_mrays",
                            "incoherent_ms", "mismatch_rate", "oracle_mismatch_rate"})
      EXPECT_TRUE(r.contains(key)) << key << " missing in " << r["scene"] << " " << r["config"];
}

// bench_quick_run asks for a short warm-up (--warmup 0.3): it ran, on both systems.
TEST(BenchQuick, WarmUpRanBeforeTheFirstScene) {
  nlohmann::json doc = load_results();
  ASSERT_TRUE(doc["meta"].contains("warmup_s"));
  EXPECT_DOUBLE_EQ(doc["meta"]["warmup_s"].get<double>(), 0.3);
  // At least one round: an Embree rebuild, and pathkd's kd and BVH rebuilds.
  EXPECT_GE(doc["meta"]["warmup_builds"].get<unsigned>(), 3u);
}

TEST(BenchQuick, BothSystemsOnEveryScene) {
  nlohmann::json doc = load_results();
  std::map<std::string, std::set<std::string>> systems;
  for (const auto& r : doc["records"]) systems[r["scene"]].insert(r["system"].get<std::string>());
  ASSERT_GE(systems.size(), 4u);  // the generated scenes at least
  for (const auto& [scene, s] : systems) {
    EXPECT_TRUE(s.count("pathkd")) << scene;
    EXPECT_TRUE(s.count("embree")) << scene;
  }
}

// The refit rows have a yardstick that refits too: Embree's geometry REFIT
// row, timed rebuilds included, on every scene, and its summary in results.md.
TEST(BenchQuick, EmbreeRefitRowOnEveryScene) {
  nlohmann::json doc = load_results();
  std::map<std::string, int> refit_rows;
  for (const auto& r : doc["records"]) {
    refit_rows[r["scene"]] += 0;
    if (r["system"] != "embree" || !r["params"].value("refit", false)) continue;
    EXPECT_GT(r["build_ms_median"].get<double>(), 0.0) << r["scene"];
    refit_rows[r["scene"]] += 1;
  }
  ASSERT_FALSE(refit_rows.empty());
  for (const auto& [scene, n] : refit_rows) EXPECT_EQ(n, 1) << scene;
  std::ifstream md(g_out / "results.md");
  std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("against Embree LOW+DYNAMIC geometry REFIT"), std::string::npos);
}

TEST(BenchQuick, PathkdAgreesWithTheOracleOnEveryRay) {
  nlohmann::json doc = load_results();
  int checked = 0;
  for (const auto& r : doc["records"]) {
    if (r["system"] != "pathkd") continue;
    EXPECT_GT(r["oracle_rays"].get<uint64_t>(), 0u);
    EXPECT_EQ(r["oracle_mismatch_rays"].get<uint64_t>(), 0u)
        << r["scene"] << " " << r["config"] << ": closest " << r["oracle_mismatch_closest"]
        << ", any " << r["oracle_mismatch_any"]
        << "; first: " << r["oracle_mismatch_examples"].dump();
    ++checked;
  }
  EXPECT_GT(checked, 0);
  for (const auto& s : doc["skipped"])
    EXPECT_FALSE(s.contains("system")) << "a configuration failed: " << s.dump();
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  if (argc != 2) {
    std::fprintf(stderr, "usage: bench_quick_check OUT_DIR\n");
    return 2;
  }
  g_out = argv[1];
  return RUN_ALL_TESTS();
}

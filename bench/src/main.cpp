// pathkd-bench: pathkd against Embree 3 in one process, on the same threads,
// scenes and rays; build and trace times, tree figures and accuracy against
// Embree ROBUST and the double-precision brute-force oracle (tests/oracle).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "compare.hpp"
#include "embree_runner.hpp"
#include "measure.hpp"
#include "oracle.hpp"
#include "pathkd/engine.hpp"
#include "pathkd_runner.hpp"
#include "rays.hpp"
#include "report.hpp"
#include "scenes.hpp"
#include "schedule.hpp"
#include "warmup.hpp"

namespace pathkd::bench {
namespace {

/// Command-line options; defaults are the full run.
struct Options {
  bool quick = false;
  std::vector<std::string> scenes;
  std::string out = "bench-out";
  std::string data = PATHKD_BENCH_SHARED_DATA;
  unsigned threads = 2;
  uint32_t rebuilds = 10;
  uint32_t trace_reps = 3;
  uint32_t image = 1024;
  uint32_t incoherent = 1u << 20;
  uint32_t oracle_rays = 10000;
  double trace_budget_s = 8;
  double time_limit_s = 720;
  uint32_t sweep_reps = 1;
  double warmup_s = 2;
  bool sweep = true;
  bool charts = true;
};

void log(const std::string& line) { std::cerr << "[pathkd-bench] " << line << std::endl; }

std::string utc_now() {
  std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The first differing rays, with both answers, for whoever debugs them.
nlohmann::json examples_json(const MismatchCount& m, const RayHits& hits,
                             std::span<const Ray> primary, std::span<const Ray> incoherent,
                             std::span<const uint32_t> sources, const RayHits* reference,
                             const OracleHits* oracle) {
  nlohmann::json out = nlohmann::json::array();
  auto hit_json = [](const Hit& h) {
    return nlohmann::json{{"t", h.t}, {"prim", is_hit(h) ? int64_t(h.prim) : -1}};
  };
  for (const auto& ex : m.examples) {
    const Ray& r = ex.incoherent ? incoherent[ex.index] : primary[ex.index];
    const Hit& closest =
        ex.incoherent ? hits.incoherent_closest[ex.index] : hits.primary_closest[ex.index];
    const Hit& any = ex.incoherent ? hits.incoherent_any[ex.index] : hits.primary_any[ex.index];
    nlohmann::json e = {{"batch", ex.incoherent ? "incoherent" : "primary"},
                        {"index", ex.index},
                        {"org", {r.org[0], r.org[1], r.org[2]}},
                        {"dir", {r.dir[0], r.dir[1], r.dir[2]}},
                        {"tmin", r.tmin},
                        {"closest", hit_json(closest)},
                        {"any_hit", is_hit(any)}};
    if (ex.incoherent) e["source_triangle"] = sources[ex.index];
    if (reference) {
      const auto& rc = ex.incoherent ? reference->incoherent_closest : reference->primary_closest;
      e["reference_closest"] = hit_json(rc[ex.index]);
    }
    if (oracle) {
      const auto& idx = ex.incoherent ? oracle->incoherent_index : oracle->primary_index;
      const auto& truth = ex.incoherent ? oracle->incoherent : oracle->primary;
      auto it = std::lower_bound(idx.begin(), idx.end(), ex.index);
      if (it != idx.end() && *it == ex.index) {
        const OracleHit& o = truth[it - idx.begin()];
        e["oracle"] = {{"t", o.hit() ? o.t : -1.0}, {"prim", o.hit() ? int64_t(o.tri) : -1}};
      }
    }
    out.push_back(e);
  }
  return out;
}

/// The BVH at its defaults, rebuilt every frame, or refitted.
BuildConfig bvh_config(bool refit) {
  BuildConfig c;
  c.structure = Structure::kBvh;
  c.refit = refit;
  return c;
}

/// The pathkd configurations: the kd default (the recommended row), the BVH rebuilt and
/// refitted (rows every scene gets), then the sweep: the BVH's packet widths, and the kd-tree's
/// knobs one at a time.
constexpr size_t kRequiredPathkdRows = 3;
std::vector<BuildConfig> pathkd_configs(bool sweep) {
  std::vector<BuildConfig> out{BuildConfig{}, bvh_config(false), bvh_config(true)};
  if (!sweep) return out;
  // Both structures' traces one ray per work-item (before packets), 16 per work-item, and
  // with every batch traced in the given order (never sorted).
  for (bool bvh : {false, true}) {
    for (uint32_t lanes : {1u, 16u}) {
      BuildConfig c = bvh ? bvh_config(false) : BuildConfig{};
      c.rays_per_work_item = lanes;
      out.push_back(c);
    }
    BuildConfig c = bvh ? bvh_config(false) : BuildConfig{};
    c.ray_order = RayOrder::kAsGiven;
    out.push_back(c);
  }
  for (uint32_t bits : {30u, 45u}) {
    BuildConfig c;
    c.max_code_bits = bits;
    out.push_back(c);
  }
  for (uint32_t leaves : {4u, 64u}) {
    BuildConfig c;
    c.max_leaves_per_triangle = leaves;
    out.push_back(c);
  }
  for (uint32_t size : {2u, 8u, 32u}) {  // 8: the kd default before 16
    BuildConfig c;
    c.max_leaf_size = size;
    out.push_back(c);
  }
  BuildConfig c;
  c.radix_bits = 11;
  out.push_back(c);
  return out;
}

struct EmbreePlan {
  EmbreeConfig config;
  RecordRole role;
  /// Timed rebuilds are skipped: the accuracy reference (its builder is the
  /// MEDIUM row's) and the packet row (its builder is LOW+DYNAMIC's).
  bool cold_build_only = false;
};

/// Embree's refitting BVH, the yardstick of pathkd's refit rows.
constexpr const char* kEmbreeRefitName = "LOW+DYNAMIC geometry REFIT";
EmbreePlan refit_plan(EmbreePlan plan) {
  plan.config.refit = true;
  return plan;
}

std::vector<EmbreePlan> embree_plans(unsigned threads) {
  auto make = [&](const char* name, RTCBuildQuality q, RTCSceneFlags f, bool packets,
                  RecordRole role, bool cold_only) {
    EmbreeConfig c;
    c.name = name;
    c.quality = q;
    c.flags = f;
    c.packets16 = packets;
    c.threads = threads;
    return EmbreePlan{c, role, cold_only};
  };
  return {
      make("MEDIUM+ROBUST (reference)", RTC_BUILD_QUALITY_MEDIUM, RTC_SCENE_FLAG_ROBUST, false,
           {.reference = true}, true),
      make("LOW+DYNAMIC", RTC_BUILD_QUALITY_LOW, RTC_SCENE_FLAG_DYNAMIC, false, {.yardstick = true},
           false),
      make("MEDIUM", RTC_BUILD_QUALITY_MEDIUM, RTC_SCENE_FLAG_NONE, false, {}, false),
      make("HIGH", RTC_BUILD_QUALITY_HIGH, RTC_SCENE_FLAG_NONE, false, {}, false),
      make("LOW+DYNAMIC packet16", RTC_BUILD_QUALITY_LOW, RTC_SCENE_FLAG_DYNAMIC, true, {}, true),
      refit_plan(
          make(kEmbreeRefitName, RTC_BUILD_QUALITY_LOW, RTC_SCENE_FLAG_DYNAMIC, false, {}, false)),
  };
}

int run(const Options& opt, const std::string& command_line) {
  auto started = std::chrono::steady_clock::now();
  std::filesystem::create_directories(opt.out);
  const uint32_t image = opt.image;

  std::vector<const SceneSpec*> scenes;
  if (opt.scenes.empty()) {
    for (const SceneSpec& s : scene_catalog())
      if (opt.quick ? s.quick : s.full) scenes.push_back(&s);
  } else {
    for (const std::string& name : opt.scenes) {
      const SceneSpec* s = find_scene(name);
      if (!s) {
        std::string known;
        for (const SceneSpec& k : scene_catalog()) known += " " + k.name;
        log("unknown scene '" + name + "'; known:" + known);
        return 2;
      }
      scenes.push_back(s);
    }
  }

  // PoCL's CPU device gets the same thread count as Embree and the oracle.
  setenv("POCL_MAX_PTHREAD_COUNT", std::to_string(opt.threads).c_str(), 0);
  EmbreeDevice embree(opt.threads);
  std::unique_ptr<Engine> engine;
  std::string engine_error;
  try {
    engine = std::make_unique<Engine>();
    log("pathkd device: " + engine->device().name);
  } catch (const std::exception& e) {
    engine_error = e.what();
    log("pathkd engine unavailable, its records are skipped: " + engine_error);
  }

  char host[256] = {};
  gethostname(host, sizeof host - 1);
  nlohmann::json meta = {
      {"date", utc_now()},
      {"host", host},
      {"cpu", cpu_model()},
      {"hardware_threads", std::thread::hardware_concurrency()},
      {"threads", opt.threads},
      {"quick", opt.quick},
      {"command", command_line},
      {"embree_version", RTC_VERSION_STRING},
      {"embree_native_ray16",
       rtcGetDeviceProperty(embree.handle(), RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED) != 0},
      {"pathkd_device", engine ? engine->device().name : "unavailable: " + engine_error},
      {"primary_image", {image, image}},
      {"incoherent_rays", opt.incoherent},
      {"incoherent_tmin_scale", kIncoherentTminScale},
      {"oracle_rays", opt.oracle_rays},
      {"oracle_rays_by_scene", nlohmann::json::object()},
      {"distance_tolerance_scale", kDistanceToleranceScale},
      {"rebuilds", opt.rebuilds},
      {"trace_reps", opt.trace_reps},
      {"trace_budget_s", opt.trace_budget_s},
      {"time_limit_s", opt.time_limit_s},
      {"sweep_trace_reps", opt.sweep_reps},
      {"scene_seconds", nlohmann::json::object()},
  };
  std::vector<nlohmann::json> records;
  nlohmann::json skipped = nlohmann::json::array();
  std::vector<double> weights;
  for (const SceneSpec* s : scenes) weights.push_back(1.0 + s->approx_triangles / 1e6);
  Schedule schedule(opt.time_limit_s, weights, opt.trace_budget_s);
  Protocol protocol;
  protocol.rebuilds = opt.rebuilds;
  protocol.trace_reps = opt.trace_reps;
  protocol.batch_budget_s = [&] { return schedule.batch_budget_s(); };
  protocol.batch_done = [&] { schedule.batch_done(); };
  protocol.rebuilds_for = [&](uint32_t wanted, double cold_ms) {
    return schedule.rebuilds(wanted, cold_ms);
  };
  Protocol sweep_protocol = protocol;
  sweep_protocol.trace_reps = opt.sweep_reps;
  const std::vector<EmbreePlan> plans = embree_plans(opt.threads);
  const std::vector<BuildConfig> configs = pathkd_configs(opt.sweep);
  meta["warmup_s"] = opt.warmup_s;
  // The yardstick and pathkd's default kd-tree and BVH (the first two configurations).
  meta["warmup_builds"] =
      warm_up(embree, plans[1].config, engine.get(),
              std::span<const BuildConfig>(configs.data(), 2), opt.warmup_s, log);

  for (const SceneSpec* spec : scenes) {
    auto scene_start = std::chrono::steady_clock::now();
    // Every Embree plan, the yardstick again after pathkd's required rows, every pathkd row.
    schedule.start_scene(4 * (plans.size() + 1 + (engine ? configs.size() : 0)));
    log(spec->name + ": loading (" + spec->description + ")");
    LoadedScene loaded;
    try {
      loaded = load_scene(*spec, opt.data);
    } catch (const std::exception& e) {
      loaded.skipped = std::string("load failed: ") + e.what();
    }
    if (!loaded.mesh) {
      log(spec->name + ": skipped: " + loaded.skipped);
      skipped.push_back({{"scene", spec->name}, {"reason", loaded.skipped}});
      continue;
    }
    const TriangleMesh& mesh = *loaded.mesh;
    Bounds bounds = bounds_of(mesh);
    SceneInfo info{spec->name, spec->description, mesh.triangle_count(), mesh.vertex_count(),
                   bounds.diagonal()};
    const double tol = kDistanceToleranceScale * info.diagonal;

    // The camera frames the scene, or the object a scene with far corners surrounds.
    std::vector<Ray> primary =
        primary_rays(frame_scene(loaded.view.value_or(bounds)), image, image);
    std::vector<uint32_t> sources;
    std::vector<Ray> incoherent = incoherent_rays(mesh, bounds, opt.incoherent, 1234, &sources);
    log(spec->name + ": " + std::to_string(info.triangles) + " triangles, " +
        std::to_string(primary.size()) + " primary + " + std::to_string(incoherent.size()) +
        " incoherent rays");

    // The oracle's subsample: half primary, half incoherent, evenly strided;
    // fewer rays when a probe says that --oracle-rays would not fit the
    // scene's time share (a quarter of it).
    OracleHits oracle;
    {
      auto t0 = std::chrono::steady_clock::now();
      auto solve = [&](uint32_t count) {
        oracle.primary_index = even_subsample(primary.size(), count / 2);
        oracle.incoherent_index = even_subsample(incoherent.size(), count - count / 2);
        std::vector<Ray> sample;
        for (uint32_t k : oracle.primary_index) sample.push_back(primary[k]);
        for (uint32_t k : oracle.incoherent_index) sample.push_back(incoherent[k]);
        std::vector<OracleHit> truth =
            test::closest_hits(mesh.positions, mesh.indices, sample, opt.threads);
        oracle.primary.assign(truth.begin(), truth.begin() + oracle.primary_index.size());
        oracle.incoherent.assign(truth.begin() + oracle.primary_index.size(), truth.end());
      };
      uint32_t count = opt.oracle_rays;
      double share = schedule.scene_share_s();
      constexpr uint32_t kProbe = 256;
      if (share > 0 && count > 2 * kProbe) {
        solve(kProbe);
        double per_ray = seconds_since(t0) / kProbe;
        auto fits = static_cast<uint32_t>(0.25 * share / per_ray);
        count = std::clamp(fits, kProbe, count);
      }
      if (oracle.primary.size() + oracle.incoherent.size() != count) solve(count);
      meta["oracle_rays_by_scene"][spec->name] = count;
      log(spec->name + ": oracle on " + std::to_string(count) + " rays took " +
          std::to_string(seconds_since(t0)) + " s");
    }

    std::vector<nlohmann::json> scene_records;
    std::optional<RayHits> reference;
    auto run_one = [&](Runner& runner, const RecordRole& role, const Protocol& proto) {
      std::string label = spec->name + ": " + runner.system() + " " + runner.config();
      try {
        Measurement m = measure(runner, mesh, primary, incoherent, oracle.primary_index,
                                oracle.incoherent_index, proto,
                                [&](const std::string& s) { log(label + ": " + s); });
        MismatchCount vs_ref =
            reference ? compare_hits(m.hits, *reference, tol, primary, incoherent, sources)
                      : MismatchCount{};
        MismatchCount vs_oracle =
            compare_with_oracle(m.hits, oracle, tol, primary, incoherent, sources);
        nlohmann::json record = make_record(info, runner, m, vs_ref, vs_oracle, role);
        if (role.yardstick_after) record["config"] = runner.config() + " (again, after pathkd)";
        record["trace_reps"] = proto.trace_reps;
        record["mismatch_examples"] = examples_json(vs_ref, m.hits, primary, incoherent, sources,
                                                    reference ? &*reference : nullptr, &oracle);
        record["oracle_mismatch_examples"] =
            examples_json(vs_oracle, m.hits, primary, incoherent, sources, nullptr, &oracle);
        if (role.reference) reference = std::move(m.hits);
        scene_records.push_back(std::move(record));
        log(label + ": differing rays vs ROBUST " + std::to_string(vs_ref.rays_differing) + "/" +
            std::to_string(vs_ref.rays) + " (" + std::to_string(vs_ref.self_hits) + " self-hits, " +
            std::to_string(vs_ref.boundary) + " at tmin/tmax), vs oracle " +
            std::to_string(vs_oracle.rays_differing) + "/" + std::to_string(vs_oracle.rays) + " (" +
            std::to_string(vs_oracle.self_hits) + " self-hits, " +
            std::to_string(vs_oracle.boundary) + " at tmin/tmax)");
      } catch (const std::exception& e) {
        log(label + ": failed: " + e.what());
        skipped.push_back({{"scene", spec->name},
                           {"system", runner.system()},
                           {"config", runner.config()},
                           {"reason", e.what()}});
      }
    };
    Protocol cold_only = protocol;
    cold_only.rebuilds = 0;
    auto run_embree = [&](const EmbreePlan& plan, RecordRole role) {
      EmbreeRunner runner(embree, mesh, plan.config);
      run_one(runner, role, plan.cold_build_only ? cold_only : protocol);
    };
    auto run_pathkd = [&](size_t c) {
      PathkdRunner runner(*engine, mesh, configs[c]);
      if (c >= kRequiredPathkdRows && schedule.scene_over_share()) {
        // Sweep points are optional; the run's time limit is not.
        log(spec->name + ": pathkd " + runner.config() + ": skipped, scene's time share used");
        skipped.push_back({{"scene", spec->name},
                           {"system", "pathkd"},
                           {"config", runner.config()},
                           {"reason", "time limit: the scene's share of --time-limit was used"}});
        for (int b = 0; b < 4; ++b) schedule.batch_done();
        return;
      }
      run_one(runner, {.recommended = c == 0}, c < kRequiredPathkdRows ? protocol : sweep_protocol);
    };
    // Required rows first (the reference, the yardstick, pathkd's default
    // rows, the yardstick again to bracket them), then the other Embree rows,
    // then pathkd's sweep, which may be cut short.
    run_embree(plans[0], plans[0].role);
    run_embree(plans[1], plans[1].role);
    if (engine) {
      for (size_t c = 0; c < kRequiredPathkdRows; ++c) run_pathkd(c);
      run_embree(plans[1], {.yardstick_after = true});
    }
    for (size_t p = 2; p < plans.size(); ++p) run_embree(plans[p], plans[p].role);
    if (engine)
      for (size_t c = kRequiredPathkdRows; c < configs.size(); ++c) run_pathkd(c);
    meta["scene_seconds"][spec->name] = seconds_since(scene_start);
    print_scene_table(std::cout, scene_records, spec->name);
    records.insert(records.end(), scene_records.begin(), scene_records.end());
    meta["elapsed_s"] = seconds_since(started);
    write_results_json(opt.out, meta, records, skipped);
    log(spec->name + ": done in " + std::to_string(seconds_since(scene_start)) + " s");
  }

  meta["elapsed_s"] = seconds_since(started);
  write_results_json(opt.out, meta, records, skipped);
  std::string summary =
      summary_markdown(records, config_name(BuildConfig{})) + "\n" +
      summary_markdown(records, config_name(bvh_config(false))) + "\n" +
      summary_markdown(records, config_name(bvh_config(true))) + "\n" +
      refit_summary_markdown(records, config_name(bvh_config(true)), kEmbreeRefitName);
  {
    std::ofstream md(std::filesystem::path(opt.out) / "results.md");
    md << "pathkd-bench, " << meta["date"].get<std::string>() << ", "
       << meta["cpu"].get<std::string>() << ", " << opt.threads << " threads"
       << (opt.quick ? ", --quick" : "") << "\n\n"
       << summary << "\n### All configurations\n"
       << records_markdown(records);
  }
  std::cout << "\n== Summary: pathkd (kd, BVH, BVH refitted) against Embree LOW+DYNAMIC (time "
               "ratios, below 1 = pathkd faster)\n"
            << summary;
  for (const auto& s : skipped) std::cout << "skipped: " << s.dump() << "\n";
  std::cout.flush();

  if (opt.charts) {
    std::string cmd = std::string("'") + PATHKD_BENCH_PYTHON + "' '" + PATHKD_BENCH_PLOT_SCRIPT +
                      "' '" + (std::filesystem::path(opt.out) / "results.json").string() + "' '" +
                      opt.out + "'";
    log("charts: " + cmd);
    if (std::system(cmd.c_str()) != 0) {
      log("chart script failed");
      return 1;
    }
  }
  log("finished in " + std::to_string(seconds_since(started)) + " s");
  return 0;
}

}  // namespace
}  // namespace pathkd::bench

int main(int argc, char** argv) {
  pathkd::bench::Options opt;
  CLI::App app{"pathkd-bench: pathkd against Embree 3 on the same threads, scenes and rays"};
  app.add_flag("--quick", opt.quick, "small scenes and few rays (the CTest smoke test)");
  app.add_option("--scenes", opt.scenes, "comma-separated scene names (default: all of the mode)")
      ->delimiter(',');
  app.add_option("--out", opt.out, "output folder for results.json, results.md and charts");
  app.add_option("--data", opt.data, "folder of the shared meshes")->capture_default_str();
  app.add_option("--threads", opt.threads, "threads for Embree, PoCL and the oracle")
      ->capture_default_str();
  app.add_option("--rebuilds", opt.rebuilds, "timed rebuilds after the cold build (>= 10)");
  app.add_option("--trace-reps", opt.trace_reps, "timed traces per ray batch after a warm-up");
  app.add_option("--image", opt.image, "primary rays: image width = height");
  app.add_option("--incoherent", opt.incoherent, "incoherent ray count");
  app.add_option("--oracle-rays", opt.oracle_rays, "rays checked by the brute-force oracle");
  app.add_option(
         "--trace-budget", opt.trace_budget_s,
         "most seconds per ray batch (warm-up + timed traces) before it is subsampled; 0: none")
      ->capture_default_str();
  app.add_option("--time-limit", opt.time_limit_s,
                 "seconds for the whole run: shares per scene and batch; 0: none")
      ->capture_default_str();
  app.add_option("--sweep-reps", opt.sweep_reps, "timed traces per batch for pathkd sweep points")
      ->capture_default_str();
  app.add_option("--warmup", opt.warmup_s,
                 "seconds of untimed rebuilds on both systems before the first scene (0: none)")
      ->capture_default_str();
  bool no_sweep = false, no_charts = false;
  app.add_flag("--no-sweep", no_sweep, "pathkd default configuration only");
  app.add_flag("--no-charts", no_charts, "skip plot_results.py");
  CLI11_PARSE(app, argc, argv);
  opt.sweep = !no_sweep;
  opt.charts = !no_charts;
  if (opt.quick) {
    if (app.count("--image") == 0) opt.image = 128;
    if (app.count("--incoherent") == 0) opt.incoherent = 16384;
    // Exact accuracy on all rays, no time limits; a smoke test, not a measurement.
    if (app.count("--trace-budget") == 0) opt.trace_budget_s = 0;
    if (app.count("--time-limit") == 0) opt.time_limit_s = 0;
    if (app.count("--rebuilds") == 0) opt.rebuilds = 3;
    if (app.count("--trace-reps") == 0) opt.trace_reps = 1;
    if (app.count("--warmup") == 0) opt.warmup_s = 0;
  }
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line += (i ? " " : "") + std::string(argv[i]);
  try {
    return pathkd::bench::run(opt, command_line);
  } catch (const std::exception& e) {
    std::cerr << "[pathkd-bench] fatal: " << e.what() << std::endl;
    return 1;
  }
}

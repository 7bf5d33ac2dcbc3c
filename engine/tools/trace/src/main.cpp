// pathkd-trace: MESH + RAYS -> OUT through the engine, with optional stats.
// The fixed file formats (see usage.hpp) let any outside tool check the engine.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "pathkd/engine.hpp"
#include "pathkd/mesh_io.hpp"
#include "pathkd/stats.hpp"
#include "ray_file.hpp"
#include "trace_stats.hpp"
#include "usage.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

struct Options {
  std::string mesh;
  std::string rays;
  std::string out;
  std::string mode = "closest";
  std::string structure = "kd";
  bool refit = false;
  int packet = 8;
  std::string ray_order = "auto";
  int leaf_size = 0;   // 0: the engine's default
  int code_bits = 0;   // 0: the engine's default
  int radix_bits = 0;  // 0: the engine's default
  int rebuilds = 1;
  int trace_reps = 1;
  std::string stats;
  std::string device;
  bool quiet = false;
};

// Rays traced per engine call: bounds host and device memory for any RAYS
// size and lets long runs report progress, while keeping calls large enough
// that launch overhead does not show.
constexpr size_t kRaysPerBatch = size_t{1} << 18;
// Least time between two progress lines during tracing.
constexpr double kProgressIntervalMs = 2000;

class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet) {}
  template <typename... Args>
  void say(const char* format, Args... args) const {
    if (quiet_) return;
    std::fprintf(stderr, "pathkd-trace: ");
    std::fprintf(stderr, format, args...);
    std::fprintf(stderr, "\n");
  }

 private:
  bool quiet_;
};

int run(const Options& options) {
  using namespace pathkd;
  const Progress progress(options.quiet);
  trace::TraceRun report;
  report.mesh_path = options.mesh;
  report.mode = options.mode == "any" ? TraceMode::kAny : TraceMode::kClosest;

  // Cheap checks on every input first, so that a bad RAYS or OUT path fails
  // before the mesh is loaded and the tree built.
  for (const std::string* input : {&options.mesh, &options.rays}) {
    std::error_code ec;
    if (*input == options.out || std::filesystem::equivalent(*input, options.out, ec)) {
      throw Error(ErrorCode::kInvalidArgument,
                  "OUT " + options.out + " is the same file as input " + *input);
    }
  }
  trace::RayReader rays(options.rays);
  trace::HitWriter out(options.out);

  const Clock::time_point load_start = Clock::now();
  LoadedMesh loaded = load_mesh_with_info(options.mesh);
  report.load_ms = ms_since(load_start);
  report.mesh_info = loaded.info;
  report.vertices = loaded.mesh.positions.size() / 3;
  const uint64_t triangles = loaded.mesh.indices.size() / 3;
  progress.say(
      "loaded %s: %llu triangles, %llu vertices (%s%s) in %.1f ms", options.mesh.c_str(),
      static_cast<unsigned long long>(triangles), static_cast<unsigned long long>(report.vertices),
      mesh_format_name(loaded.info.format), loaded.info.gzipped ? ", gzip" : "", report.load_ms);
  if (loaded.info.split_faces > 0) {
    progress.say("%llu polygons with more than 3 vertices split into fans",
                 static_cast<unsigned long long>(loaded.info.split_faces));
  }
  if (loaded.info.skipped_primitives > 0) {
    // Not an error (they hold no triangles), but a user should know.
    std::fprintf(stderr, "pathkd-trace: note: %llu point or line primitives skipped\n",
                 static_cast<unsigned long long>(loaded.info.skipped_primitives));
  }

  Engine engine(EngineOptions{options.device});
  report.device = engine.device();
  progress.say("device: %s (%s)", report.device.name.c_str(), report.device.platform.c_str());

  std::vector<MeshData> meshes;
  meshes.push_back(std::move(loaded.mesh));
  BuildConfig config;
  config.structure = options.structure == "bvh" ? Structure::kBvh : Structure::kKd;
  config.refit = options.refit;
  config.rays_per_work_item = uint32_t(options.packet);
  config.ray_order = options.ray_order == "sorted"  ? RayOrder::kSorted
                     : options.ray_order == "given" ? RayOrder::kAsGiven
                                                    : RayOrder::kAuto;
  if (options.leaf_size > 0) config.max_leaf_size = uint32_t(options.leaf_size);
  if (options.code_bits > 0) config.max_code_bits = uint32_t(options.code_bits);
  if (options.radix_bits > 0) config.radix_bits = uint32_t(options.radix_bits);
  Scene scene(engine, meshes, config);
  std::shared_ptr<const Frame> frame;
  progress.say("building the tree (%d time%s)", options.rebuilds, options.rebuilds > 1 ? "s" : "");
  for (int i = 0; i < options.rebuilds; ++i) {
    const Clock::time_point start = Clock::now();
    frame = scene.build();
    report.build_call_ms.push_back(ms_since(start));
    report.build_ms.push_back(frame->stats().build_ms);
    report.refitted_frames += frame->stats().refitted ? 1 : 0;
    for (const auto& [name, ms] : frame->stage_ms()) report.stage_ms[name].push_back(ms);
    if (options.rebuilds > 1) {
      progress.say("build %d/%d: %.2f ms", i + 1, options.rebuilds, frame->stats().build_ms);
    }
  }
  report.tree = frame->stats();
  progress.say(
      "tree: %u nodes, %u leaves, depth %u, %.2f references per triangle, "
      "build median %.2f ms",
      report.tree.nodes, report.tree.leaves, report.tree.max_depth, report.tree.refs_per_triangle(),
      pathkd::median(report.build_ms));

  std::vector<Ray> batch;
  std::vector<Hit> hits;
  Clock::time_point last_progress = Clock::now();
  while (rays.read(batch, kRaysPerBatch)) {
    hits.resize(batch.size());
    // Each repetition traces the same rays into the same hits (a build is
    // deterministic); the median repetition counts.
    std::vector<double> rep_ms;
    for (int rep = 0; rep < options.trace_reps; ++rep) {
      const Clock::time_point start = Clock::now();
      frame->trace(batch, report.mode, hits);
      rep_ms.push_back(ms_since(start));
    }
    report.trace_ms += pathkd::median(rep_ms);
    report.rays += batch.size();
    report.hits +=
        std::count_if(hits.begin(), hits.end(), [](const Hit& h) { return h.prim != kInvalidId; });
    out.write(hits);
    if (ms_since(last_progress) >= kProgressIntervalMs) {
      last_progress = Clock::now();
      if (rays.size_known()) {
        progress.say("traced %llu of %llu rays", static_cast<unsigned long long>(report.rays),
                     static_cast<unsigned long long>(rays.ray_count()));
      } else {
        progress.say("traced %llu rays", static_cast<unsigned long long>(report.rays));
      }
    }
  }
  out.commit();
  progress.say("traced %llu rays in %.1f ms (%.2f Mrays/s), %llu hits",
               static_cast<unsigned long long>(report.rays), report.trace_ms,
               report.trace_ms > 0 ? report.rays / (report.trace_ms * 1e3) : 0.0,
               static_cast<unsigned long long>(report.hits));

  if (!options.stats.empty()) {
    trace::write_stats(options.stats, trace::stats_json(report));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  CLI::App app{pathkd::trace::kDescription, "pathkd-trace"};
  app.add_option("MESH", options.mesh, "mesh file (.obj .ply .ply.gz .off .gltf .glb)")->required();
  app.add_option("RAYS", options.rays, "rays: float32 ox oy oz tmin dx dy dz tmax per ray")
      ->required();
  app.add_option("OUT", options.out, "hits: float32 t, uint32 index, float32 u, v per ray")
      ->required();
  app.add_option("--mode", options.mode, "closest hit, or any hit (occlusion)")
      ->check(CLI::IsMember({"closest", "any"}))
      ->capture_default_str();
  app.add_option("--structure", options.structure, "kd-tree (the paper's) or 4-wide BVH")
      ->check(CLI::IsMember({"kd", "bvh"}))
      ->capture_default_str();
  app.add_flag("--refit", options.refit,
               "BVH: refit the previous frame's boxes instead of rebuilding (rebuild policy: "
               "BuildConfig::refit_max_frames, refit_max_area_growth)");
  app.add_option("--packet", options.packet,
                 "rays a work-item traces together as one packet (1, 8 or 16)")
      ->check(CLI::IsMember({1, 8, 16}))
      ->capture_default_str();
  app.add_option("--ray-order", options.ray_order,
                 "trace order: sorted by octant and origin when incoherent (auto), always "
                 "(sorted), or as in RAYS (given); OUT is in RAYS order either way")
      ->check(CLI::IsMember({"auto", "sorted", "given"}))
      ->capture_default_str();
  app.add_option("--leaf-size", options.leaf_size,
                 "largest subtree (triangles by centroid) collapsed into one leaf (default 16 for "
                 "kd, 8 for bvh)")
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--code-bits", options.code_bits, "Morton code bits at most (default 63)")
      ->check(CLI::Range(1, 63));
  app.add_option("--radix-bits", options.radix_bits, "radix sort digit bits (default 8)")
      ->check(CLI::Range(1, 12));
  app.add_option("--trace-reps", options.trace_reps,
                 "trace every batch of rays N times; trace_ms and Mrays/s are the medians")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--rebuilds", options.rebuilds,
                 "build the tree N times from scratch (the per-frame path) before tracing")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--stats", options.stats, "write build and trace figures as JSON to FILE.json");
  app.add_option("--device", options.device,
                 "OpenCL device: gpu, cpu, P:D or a name substring (default $PATHKD_DEVICE)");
  app.add_flag("-q,--quiet", options.quiet, "no progress on stderr");
  app.footer(pathkd::trace::kFormatsHelp);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    return run(options);
  } catch (const pathkd::Error& e) {
    std::fprintf(stderr, "pathkd-trace: error (%s): %s\n", pathkd::error_code_name(e.code()),
                 e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pathkd-trace: error: %s\n", e.what());
  }
  return 1;
}

// pathkd_soak: a load test with faults against one pathkd-server child process on
// loopback. Well-behaved clients each stream frames and traces of their own scene,
// pipelined two frames deep; every reply must arrive, in order, and every Hits must
// equal the same frame traced in this process. Meanwhile fault threads connect and
// vanish mid-message, stop reading their replies, send oversize prefixes and
// malformed bodies, and exceed the memory budget. At the end the server must be the
// same process (never restarted), its resident memory within --rss-growth of its
// level after warm-up, and it must exit 0 on SIGTERM. Exit status 0 only when every
// check passed; the figures are printed (and written with --json).
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "pathkd/client/connection.hpp"
#include "pathkd/client/server_process.hpp"
#include "pathkd/engine.hpp"
#include "test_support.hpp"

namespace {

using namespace pathkd;
using client::Connection;
using client::FrameUpdate;
using wire::ErrorCode;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string server = PATHKD_SERVER_EXE;
  uint32_t clients = 4;
  uint64_t frames = 60;
  uint32_t rays = 256;
  uint32_t fault_threads = 2;
  uint64_t budget_mb = 48;
  double rss_growth = 0.10;
  std::string json;
};

// The scene every good client streams: a rippling sphere over a grid that slides.
struct Reference {
  std::vector<MeshData> meshes = test::test_scene(16, 24);
  std::vector<Ray> rays;
  std::vector<std::vector<float>> positions;  // per frame, mesh 0
  std::vector<std::vector<Hit>> hits;         // per frame, closest hits
  std::vector<uint8_t> slides;                // per frame: whether mesh 1 moves

  Reference(uint64_t frames, uint32_t ray_count) : rays(test::random_rays(ray_count, 21)) {
    Scene scene(test::engine(), meshes);
    positions.resize(frames + 1);
    hits.resize(frames + 1);
    slides.resize(frames + 1);
    hits[0] = scene.build()->trace(rays, TraceMode::kClosest);
    for (uint64_t f = 1; f <= frames; ++f) {
      positions[f] = test::ripple(meshes[0], f);
      slides[f] = f % 3 == 0;
      scene.set_positions(0, positions[f]);
      if (slides[f]) scene.set_transform(1, test::slide(f));
      hits[f] = scene.build()->trace(rays, TraceMode::kClosest);
    }
  }
  FrameUpdate update(uint64_t f) const {
    FrameUpdate u;
    u.positions.push_back({0, positions[f]});
    if (slides[f]) u.transforms.push_back({1, test::slide(f)});
    return u;
  }
};

bool same_hits(std::span<const Hit> a, std::span<const Hit> b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool same = a[i].prim == b[i].prim && a[i].mesh == b[i].mesh &&
                      ((std::isinf(a[i].t) && std::isinf(b[i].t)) ||
                       (a[i].t == b[i].t && a[i].u == b[i].u && a[i].v == b[i].v));
    if (!same) return false;
  }
  return true;
}

struct GoodResult {
  uint64_t replies = 0, lost = 0, wrong = 0, misordered = 0;
  std::string error;
};

std::atomic<uint64_t> g_min_progress{0};

GoodResult run_good(const std::string& endpoint, const Reference& ref, uint64_t frames,
                    uint32_t index, std::vector<std::atomic<uint64_t>>& progress) {
  GoodResult r;
  uint64_t expected = 0;
  try {
    client::ConnectOptions options;
    options.receive_timeout_ms = 120000;
    Connection c = Connection::connect(endpoint, options);
    c.hello("soak-good-" + std::to_string(index));
    const auto created = c.create_scene(ref.meshes);
    r.replies += 2;
    const uint64_t scene = created.scene_id;
    if (!same_hits(c.trace(scene, ref.rays).hits(), ref.hits[0])) ++r.wrong;
    ++r.replies;
    struct Sent {
      uint64_t frame, update_id, trace_id;
    };
    std::vector<Sent> in_flight;
    uint64_t next = 1, last_traced = 0;
    expected = 3 + 2 * frames;
    while (next <= frames || !in_flight.empty()) {
      if (next <= frames && in_flight.size() < 2) {
        const FrameUpdate u = ref.update(next);
        const uint64_t uid = c.send_update_frame(scene, next, u);
        const uint64_t tid = c.send_trace(scene, ref.rays, TraceMode::kClosest, next);
        in_flight.push_back({next, uid, tid});
        ++next;
        continue;
      }
      const Sent s = in_flight.front();
      in_flight.erase(in_flight.begin());
      auto built = c.read_reply();
      auto hits = c.read_reply();
      r.replies += 2;
      if (built.request_id != s.update_id || hits.request_id != s.trace_id) ++r.misordered;
      if (built.is_error() || hits.is_error()) {
        ++r.wrong;
        continue;
      }
      if (built.get<client::FrameBuilt>().frame != s.frame) ++r.wrong;
      const auto& h = hits.get<client::Hits>();
      if (h.frame() < s.frame || h.frame() < last_traced || h.frame() > frames) {
        ++r.misordered;
      } else if (!same_hits(h.hits(), ref.hits[h.frame()])) {
        ++r.wrong;
      }
      last_traced = h.frame();
      progress[index].store(s.frame);
    }
    c.drop_scene(scene);
    ++r.replies;
    ++expected;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  if (r.replies < expected) r.lost = expected - r.replies;
  return r;
}

// What each fault did, and the outcomes that were not the documented ones.
struct FaultTally {
  std::mutex mutex;
  std::map<std::string, uint64_t> done;
  std::map<std::string, uint64_t> unexpected;
  std::vector<std::string> notes;
  void count(const std::string& kind, bool as_documented, const std::string& why = "") {
    std::lock_guard lock(mutex);
    ++done[kind];
    if (!as_documented) {
      ++unexpected[kind];
      if (notes.size() < 10) notes.push_back(kind + ": " + why);
    }
  }
};

uint32_t error_code(const client::Reply& r) {
  return r.is_error() ? std::get<client::ErrorReply>(r.body).code : 0;
}

void run_faults(const std::string& endpoint, uint32_t seed, const std::atomic<bool>& stop,
                FaultTally& tally, const client::RequestBuffer& big_scene,
                const client::RequestBuffer& big_trace) {
  std::mt19937 rng(seed);
  client::ConnectOptions options;
  options.receive_timeout_ms = 30000;
  const auto small = test::test_scene(6, 8);
  const auto rays = test::random_rays(5000, seed);
  // The kinds in turn, each thread from its own start, so that every kind runs.
  for (uint32_t turn = seed; !stop.load(); ++turn) {
    const uint32_t kind = turn % 6;
    try {
      Connection c = Connection::connect(endpoint, options);
      switch (kind) {
        case 0: {  // vanishes halfway through a CreateScene
          c.hello("soak-vanish");
          const auto msg = client::encode_create_scene(c.next_request_id(), small);
          c.send_raw({msg.data(), msg.size() / 2}, 0);
          c.close();
          tally.count("vanish mid-message", true);
          break;
        }
        case 1: {  // stops reading: 20 traces of 5,000 rays, never read, then gone
          c.hello("soak-no-read");
          const auto scene = c.create_scene(small).scene_id;
          for (int i = 0; i < 20; ++i) c.send_trace(scene, rays);
          std::this_thread::sleep_for(std::chrono::milliseconds(1500));
          c.close();
          tally.count("stop reading", true);
          break;
        }
        case 2: {  // oversize length prefix: BadFrame, then the server closes
          c.hello("soak-oversize");
          const uint8_t prefix[8] = {0xF0, 0xFF, 0xFF, 0x7F, 0, 0, 0, 0};
          c.send_raw(prefix);
          const auto r = c.read_reply();
          bool closed = false;
          try {
            c.read_reply();
          } catch (const client::ConnectionError&) {
            closed = true;
          }
          tally.count("oversize prefix", error_code(r) == uint32_t(ErrorCode::BadFrame) && closed,
                      "code " + std::to_string(error_code(r)));
          break;
        }
        case 3: {  // garbage body: MalformedMessage, the connection stays usable
          c.hello("soak-malformed");
          std::vector<uint8_t> bytes(68);
          for (auto& b : bytes) b = uint8_t(rng());
          wire::write_prefix(bytes.data(), 64);
          c.send_raw(bytes);
          const auto r = c.read_reply();
          const bool usable = c.stats().connections_open > 0;
          tally.count("malformed body",
                      error_code(r) == uint32_t(ErrorCode::MalformedMessage) && usable,
                      "code " + std::to_string(error_code(r)));
          break;
        }
        case 4: {  // a scene over the memory budget: LimitExceeded, the connection stays
          c.hello("soak-budget");
          c.send_raw({big_scene.data(), big_scene.size()});
          const auto r = c.read_reply();
          tally.count("scene over budget", error_code(r) == uint32_t(ErrorCode::LimitExceeded),
                      "code " + std::to_string(error_code(r)));
          break;
        }
        case 5: {                // a message over the budget: dropped unread, LimitExceeded
          if (rng() % 4 != 0) {  // 58 MB a time: only now and then
            c.close();
            tally.count("connect and close", true);
            break;
          }
          c.hello("soak-big-message");
          c.send_raw({big_trace.data(), big_trace.size()});
          const auto r = c.read_reply();
          tally.count("message over budget", error_code(r) == uint32_t(ErrorCode::LimitExceeded),
                      "code " + std::to_string(error_code(r)));
          break;
        }
      }
    } catch (const std::exception& e) {
      // A fault client may be cut off by the server (write timeout): that is the
      // documented outcome for the one that stops reading; any other is not.
      tally.count("exception", kind == 1, std::to_string(kind) + ": " + e.what());
    }
  }
}

uint64_t rss_bytes(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"pathkd_soak: load with faults against a pathkd-server child on loopback"};
  app.add_option("--server", o.server, "pathkd-server executable")->capture_default_str();
  app.add_option("--clients", o.clients, "well-behaved clients")->capture_default_str();
  app.add_option("--frames", o.frames, "frames per well-behaved client")->capture_default_str();
  app.add_option("--rays", o.rays, "rays per trace")->capture_default_str();
  app.add_option("--fault-threads", o.fault_threads, "threads of misbehaving clients")
      ->capture_default_str();
  app.add_option("--budget-mb", o.budget_mb, "the server's --max-memory-bytes, in MiB")
      ->capture_default_str();
  app.add_option("--rss-growth", o.rss_growth, "allowed growth of resident memory after warm-up")
      ->capture_default_str();
  app.add_option("--json", o.json, "write the figures as JSON");
  CLI11_PARSE(app, argc, argv);

  std::cout << "computing the reference: " << o.frames << " frames in process" << std::endl;
  const Reference ref(o.frames, o.rays);
  // Over the default 48 MiB budget: a scene of 259,920 triangles (66 MB estimated) and a
  // 1.8M-ray trace (58 MB of message); both are made once.
  const auto big_scene = client::encode_create_scene(2, test::test_scene(360, 360));
  const auto big_trace = client::encode_trace(2, 1, test::random_rays(1800000, 5));

#if defined(__SANITIZE_ADDRESS__)
#define PATHKD_SOAK_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PATHKD_SOAK_ASAN 1
#endif
#endif
#ifdef PATHKD_SOAK_ASAN
  // ASan's quarantine keeps freed memory resident (up to 256 MB): the resident-memory check
  // would measure the quarantine filling, not the server. Keep it small for the child.
  const char* asan = std::getenv("ASAN_OPTIONS");
  const std::string options = std::string(asan ? asan : "") + ":quarantine_size_mb=4";
  setenv("ASAN_OPTIONS", options.c_str(), 1);
#endif
  client::ServerProcess server(
      o.server, {"--log-level", "error", "--max-memory-bytes", std::to_string(o.budget_mb << 20),
                 "--write-timeout", "1", "--max-connections", "64", "--drain-grace", "0"});
  const pid_t pid = server.pid();
  const auto start = Clock::now();
  std::vector<std::atomic<uint64_t>> progress(o.clients);
  std::vector<GoodResult> good(o.clients);
  std::vector<std::thread> threads;
  for (uint32_t k = 0; k < o.clients; ++k) {
    threads.emplace_back(
        [&, k] { good[k] = run_good(server.endpoint(), ref, o.frames, k, progress); });
  }
  std::atomic<bool> stop_faults{false};
  FaultTally tally;
  std::vector<std::thread> faults;
  for (uint32_t k = 0; k < o.fault_threads; ++k) {
    faults.emplace_back([&, k] {
      run_faults(server.endpoint(), 1000 + k, stop_faults, tally, big_scene, big_trace);
    });
  }
  // Warm-up: every good client past a fifth of its frames and each kind of fault done
  // once (the server's buffers and caches at their working size).
  uint64_t rss_warm = 0, rss_peak = 0;
  std::thread sampler([&] {
    const uint64_t warm_frame = std::max<uint64_t>(1, o.frames / 5);
    for (;;) {
      uint64_t least = o.frames;
      for (auto& p : progress) least = std::min(least, p.load());
      size_t kinds = 0;
      {
        std::lock_guard lock(tally.mutex);
        kinds = tally.done.size();
      }
      const uint64_t rss = rss_bytes(pid);
      rss_peak = std::max(rss_peak, rss);
      if (rss_warm == 0 && least >= warm_frame && (kinds >= 6 || o.fault_threads == 0)) {
        rss_warm = rss;
      }
      bool all_done = true;
      for (auto& p : progress) all_done &= p.load() >= o.frames;
      if (all_done || stop_faults.load()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  for (auto& t : threads) t.join();
  stop_faults = true;
  for (auto& t : faults) t.join();
  sampler.join();
  const double run_s = std::chrono::duration<double>(Clock::now() - start).count();

  // After the run: wait for every connection but ours to close, then sample.
  Connection probe = Connection::connect(server.endpoint());
  probe.hello("soak-probe");
  client::StatsReply stats = probe.stats();
  for (int i = 0; i < 100 && (stats.connections_open > 1 || stats.scenes_open > 0); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stats = probe.stats();
  }
  const uint64_t rss_end = rss_bytes(pid);
  probe.close();
  int status = 0;
  const bool same_process = waitpid(pid, &status, WNOHANG) == 0 && stats.uptime_s >= run_s;
  const int exit_status = server.stop();

  uint64_t replies = 0, lost = 0, wrong = 0, misordered = 0;
  std::vector<std::string> errors;
  for (uint32_t k = 0; k < o.clients; ++k) {
    replies += good[k].replies;
    lost += good[k].lost;
    wrong += good[k].wrong;
    misordered += good[k].misordered;
    if (!good[k].error.empty())
      errors.push_back("client " + std::to_string(k) + ": " + good[k].error);
  }
  uint64_t faults_done = 0, faults_unexpected = 0;
  for (const auto& [kind, n] : tally.done) faults_done += n;
  for (const auto& [kind, n] : tally.unexpected) faults_unexpected += n;
  const double growth = rss_warm ? double(rss_end) / double(rss_warm) - 1.0 : 0.0;
  const bool ok = lost == 0 && wrong == 0 && misordered == 0 && errors.empty() &&
                  faults_unexpected == 0 && same_process && WIFEXITED(exit_status) &&
                  WEXITSTATUS(exit_status) == 0 && rss_warm > 0 && growth <= o.rss_growth;

  nlohmann::json j = {{"clients", o.clients},
                      {"frames", o.frames},
                      {"rays", o.rays},
                      {"run_s", run_s},
                      {"replies", replies},
                      {"lost", lost},
                      {"wrong", wrong},
                      {"misordered", misordered},
                      {"errors", errors},
                      {"faults", tally.done},
                      {"faults_unexpected", tally.unexpected},
                      {"fault_notes", tally.notes},
                      {"faults_total", faults_done},
                      {"server_connections_accepted", stats.connections_accepted},
                      {"server_errors_sent", stats.errors},
                      {"rss_warm_mb", rss_warm / 1048576.0},
                      {"rss_peak_mb", rss_peak / 1048576.0},
                      {"rss_end_mb", rss_end / 1048576.0},
                      {"rss_growth", growth},
                      {"same_process", same_process},
                      {"exit_status", WIFEXITED(exit_status) ? WEXITSTATUS(exit_status) : -1},
                      {"ok", ok}};
  std::cout << j.dump(2) << std::endl;
  if (!o.json.empty()) std::ofstream(o.json) << j.dump(2) << "\n";
  std::cout << (ok ? "soak passed" : "soak FAILED") << std::endl;
  return ok ? 0 : 1;
}

#include "replay_summary.hpp"

#include <algorithm>
#include <cstdio>

#include "pathkd/stats.hpp"

namespace pathkd::replay {

Summary summarize(const std::vector<ClientResult>& results) {
  Summary s;
  s.clients = static_cast<uint32_t>(results.size());
  std::vector<double> build, frame, query;
  std::vector<double> build_wait, frame_transfer, trace_wait, trace, query_transfer;
  uint64_t rays = 0, hits = 0, rebuilt = 0, rebuilt_frames = 0;
  double fps_sum = 0;
  s.fps_min_client = results.empty() ? 0 : 1e300;
  for (size_t i = 0; i < results.size(); ++i) {
    const ClientResult& r = results[i];
    s.frames += r.frames;
    s.elapsed_s = std::max(s.elapsed_s, r.elapsed_s);
    const double fps = r.elapsed_s > 0 ? r.frames / r.elapsed_s : 0;
    fps_sum += fps;
    s.fps_min_client = std::min(s.fps_min_client, fps);
    build.insert(build.end(), r.build_ms.begin(), r.build_ms.end());
    frame.insert(frame.end(), r.frame_ms.begin(), r.frame_ms.end());
    query.insert(query.end(), r.query_ms.begin(), r.query_ms.end());
    build_wait.insert(build_wait.end(), r.build_wait_ms.begin(), r.build_wait_ms.end());
    trace_wait.insert(trace_wait.end(), r.trace_wait_ms.begin(), r.trace_wait_ms.end());
    trace.insert(trace.end(), r.trace_ms.begin(), r.trace_ms.end());
    for (size_t f = 0; f < r.frame_ms.size() && f < r.build_wait_ms.size(); ++f) {
      frame_transfer.push_back(r.frame_ms[f] - r.build_wait_ms[f] - r.build_ms[f]);
    }
    for (size_t f = 0; f < r.query_ms.size() && f < r.trace_ms.size(); ++f) {
      query_transfer.push_back(r.query_ms[f] - r.trace_wait_ms[f] - r.trace_ms[f]);
    }
    rays += r.rays;
    hits += r.hits;
    for (uint32_t t : r.rebuilt_triangles) {
      rebuilt += t;
      s.rebuilt_triangles_max = std::max(s.rebuilt_triangles_max, t);
    }
    rebuilt_frames += r.rebuilt_triangles.size();
    s.misordered += r.misordered;
    s.error_replies += r.error_replies;
    s.hits_digests.push_back(r.hits_digest);
    if (!r.error.empty()) s.errors.push_back("client " + std::to_string(i) + ": " + r.error);
  }
  s.fps = results.empty() ? 0 : fps_sum / results.size();
  s.build_ms_p50 = percentile(build, 50);
  s.build_ms_p99 = percentile(build, 99);
  s.frame_latency_ms_p50 = percentile(frame, 50);
  s.frame_latency_ms_p95 = percentile(frame, 95);
  s.frame_latency_ms_p99 = percentile(frame, 99);
  s.query_latency_ms_p50 = percentile(query, 50);
  s.query_latency_ms_p95 = percentile(query, 95);
  s.query_latency_ms_p99 = percentile(query, 99);
  s.build_wait_ms_p50 = percentile(build_wait, 50);
  s.frame_transfer_ms_p50 = percentile(frame_transfer, 50);
  s.trace_wait_ms_p50 = percentile(trace_wait, 50);
  s.trace_ms_p50 = percentile(trace, 50);
  s.query_transfer_ms_p50 = percentile(query_transfer, 50);
  s.rays_per_second = s.elapsed_s > 0 ? rays / s.elapsed_s : 0;
  s.hit_fraction = rays ? double(hits) / rays : 0;
  s.rebuilt_triangles_mean = rebuilt_frames ? double(rebuilt) / rebuilt_frames : 0;
  if (!results.empty()) {
    s.refs_per_triangle = results[0].last_tree.refs_per_triangle();
    s.tree_max_depth = results[0].last_tree.max_depth;
    s.rebuilt_triangles = results[0].rebuilt_triangles;
    s.instance_meshes = results[0].instances;
  }
  return s;
}

void print_summary(const Summary& s, std::ostream& out) {
  char line[512];
  out << "pathkd-replay summary\n";
  out << "  scene            " << s.scene << (s.animation.empty() ? "" : " / " + s.animation)
      << ", " << s.triangles << " triangles (" << s.deformed_meshes << " deformed, "
      << s.rigid_meshes << " rigid, " << s.static_meshes << " static meshes; " << s.instance_meshes
      << " sent as instances)\n";
  std::snprintf(line, sizeof line, "  clients          %u, %u rays per frame\n", s.clients,
                s.rays_per_frame);
  out << line;
  std::snprintf(line, sizeof line, "  frames           %llu in %.2f s\n",
                static_cast<unsigned long long>(s.frames), s.elapsed_s);
  out << line;
  std::snprintf(line, sizeof line, "  fps              %.1f per client (slowest %.1f)\n", s.fps,
                s.fps_min_client);
  out << line;
  std::snprintf(line, sizeof line, "  build_ms         p50 %.2f  p99 %.2f\n", s.build_ms_p50,
                s.build_ms_p99);
  out << line;
  std::snprintf(line, sizeof line, "  frame_latency_ms p50 %.2f  p95 %.2f  p99 %.2f\n",
                s.frame_latency_ms_p50, s.frame_latency_ms_p95, s.frame_latency_ms_p99);
  out << line;
  std::snprintf(line, sizeof line, "  query_latency_ms p50 %.2f  p95 %.2f  p99 %.2f\n",
                s.query_latency_ms_p50, s.query_latency_ms_p95, s.query_latency_ms_p99);
  out << line;
  std::snprintf(line, sizeof line,
                "  stages_ms p50    update: wait %.2f  build %.2f  transfer %.2f;"
                "  trace: wait %.2f  trace %.2f  transfer %.2f\n",
                s.build_wait_ms_p50, s.build_ms_p50, s.frame_transfer_ms_p50, s.trace_wait_ms_p50,
                s.trace_ms_p50, s.query_transfer_ms_p50);
  out << line;
  std::snprintf(line, sizeof line, "  rays_per_second  %.3g (hit fraction %.3f)\n",
                s.rays_per_second, s.hit_fraction);
  out << line;
  std::snprintf(line, sizeof line, "  tree             %.2f references per triangle, depth %u\n",
                s.refs_per_triangle, s.tree_max_depth);
  out << line;
  std::snprintf(line, sizeof line, "  rebuilt          %.0f triangles per frame (largest %u)\n",
                s.rebuilt_triangles_mean, s.rebuilt_triangles_max);
  out << line;
  std::snprintf(line, sizeof line, "  replies          %llu misordered, %llu errors\n",
                static_cast<unsigned long long>(s.misordered),
                static_cast<unsigned long long>(s.error_replies));
  out << line;
  for (const std::string& e : s.errors) out << "  stopped early    " << e << "\n";
}

nlohmann::json summary_json(const Summary& s) {
  return {
      {"scene", s.scene},
      {"animation", s.animation},
      {"triangles", s.triangles},
      {"deformed_meshes", s.deformed_meshes},
      {"rigid_meshes", s.rigid_meshes},
      {"static_meshes", s.static_meshes},
      {"instance_meshes", s.instance_meshes},
      {"clients", s.clients},
      {"rays_per_frame", s.rays_per_frame},
      {"frames", s.frames},
      {"elapsed_s", s.elapsed_s},
      {"fps", s.fps},
      {"fps_min_client", s.fps_min_client},
      {"build_ms_p50", s.build_ms_p50},
      {"build_ms_p99", s.build_ms_p99},
      {"frame_latency_ms_p50", s.frame_latency_ms_p50},
      {"frame_latency_ms_p95", s.frame_latency_ms_p95},
      {"frame_latency_ms_p99", s.frame_latency_ms_p99},
      {"query_latency_ms_p50", s.query_latency_ms_p50},
      {"query_latency_ms_p95", s.query_latency_ms_p95},
      {"query_latency_ms_p99", s.query_latency_ms_p99},
      {"build_wait_ms_p50", s.build_wait_ms_p50},
      {"frame_transfer_ms_p50", s.frame_transfer_ms_p50},
      {"trace_wait_ms_p50", s.trace_wait_ms_p50},
      {"trace_ms_p50", s.trace_ms_p50},
      {"query_transfer_ms_p50", s.query_transfer_ms_p50},
      {"rays_per_second", s.rays_per_second},
      {"hit_fraction", s.hit_fraction},
      {"refs_per_triangle", s.refs_per_triangle},
      {"tree_max_depth", s.tree_max_depth},
      {"rebuilt_triangles_mean", s.rebuilt_triangles_mean},
      {"rebuilt_triangles_max", s.rebuilt_triangles_max},
      {"rebuilt_triangles", s.rebuilt_triangles},
      {"misordered", s.misordered},
      {"error_replies", s.error_replies},
      {"errors", s.errors},
      {"hits_digests", s.hits_digests},
  };
}

}  // namespace pathkd::replay

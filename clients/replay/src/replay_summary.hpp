// The end-of-run figures of a replay, printed and written as JSON.
#pragma once

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "replay_client.hpp"

namespace pathkd::replay {

/// Figures over all clients of a run.
struct Summary {
  std::string scene;      ///< file name or "procedural"
  std::string animation;  ///< clip name ("" for the rest pose)
  uint64_t triangles = 0;
  uint32_t deformed_meshes = 0;  ///< meshes sent as positions each frame
  uint32_t rigid_meshes = 0;     ///< meshes sent as transforms each frame
  uint32_t static_meshes = 0;    ///< meshes never sent again after CreateScene
  uint32_t instance_meshes = 0;  ///< of the rigid and static ones, those sent as instances
  uint32_t clients = 0;
  uint32_t rays_per_frame = 0;
  uint64_t frames = 0;        ///< frames built, all clients
  double elapsed_s = 0;       ///< the longest client's run
  double fps = 0;             ///< frames per second per client (mean over clients)
  double fps_min_client = 0;  ///< the slowest client's frames per second
  double build_ms_p50 = 0, build_ms_p99 = 0;
  double frame_latency_ms_p50 = 0, frame_latency_ms_p95 = 0, frame_latency_ms_p99 = 0;
  double query_latency_ms_p50 = 0, query_latency_ms_p95 = 0, query_latency_ms_p99 = 0;
  /// Where a frame's time goes, medians over every frame: the server's own figures
  /// (FrameBuilt.wait_ms, Hits.wait_ms, Hits.trace_ms; build_ms above) and what the client
  /// saw beyond them (transfer: a latency minus the server's wait and work, i.e. sending,
  /// parsing and the reply's way back).
  double build_wait_ms_p50 = 0, frame_transfer_ms_p50 = 0;
  double trace_wait_ms_p50 = 0, trace_ms_p50 = 0, query_transfer_ms_p50 = 0;
  double rays_per_second = 0;    ///< rays traced per second, all clients
  double hit_fraction = 0;       ///< share of rays that hit
  double refs_per_triangle = 0;  ///< leaf references per triangle, last frame of client 0
  uint32_t tree_max_depth = 0;   ///< kd-tree depth, last frame of client 0
  /// Triangles each frame's build rebuilt or refitted (FrameBuilt.stats.rebuilt_triangles),
  /// mean and largest over every frame of every client: all of them for a scene of
  /// deforming meshes, only the deforming ones in a two-level scene.
  double rebuilt_triangles_mean = 0;
  uint32_t rebuilt_triangles_max = 0;
  std::vector<uint32_t> rebuilt_triangles;  ///< per frame, client 0
  uint64_t misordered = 0;                  ///< replies out of order or for the wrong frame
  uint64_t error_replies = 0;
  std::vector<std::string> errors;     ///< clients that stopped early, and why
  std::vector<uint64_t> hits_digests;  ///< each client's ClientResult::hits_digest
};

Summary summarize(const std::vector<ClientResult>& results);

/// The human-readable summary.
void print_summary(const Summary& s, std::ostream& out);

/// The summary as JSON (keys as the Summary fields).
nlohmann::json summary_json(const Summary& s);

}  // namespace pathkd::replay

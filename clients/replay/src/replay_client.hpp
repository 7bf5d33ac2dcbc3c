// One replaying connection: creates a scene from an animated model, then each
// frame evaluates the animation, sends the deformed positions (rigid meshes as
// transforms only, static meshes nothing) and a ray batch traced at that frame,
// and times the replies.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/model.hpp"
#include "pathkd/client/replies.hpp"
#include "pathkd/client/requests.hpp"

namespace pathkd::replay {

/// What a replay does; one per run, shared by its clients.
struct ReplayConfig {
  std::string host = "127.0.0.1";
  uint16_t port = 7878;
  uint32_t width = 256;  ///< primary rays per frame: width x height (0: none)
  uint32_t height = 256;
  uint32_t random_rays = 0;           ///< random rays per frame through the scene bounds
  double fps = 0;                     ///< frames per second per client; 0: as fast as possible
  uint64_t frames = 0;                ///< frames per client after the first (0: no limit)
  double seconds = 0;                 ///< run time (0: no limit)
  uint32_t pipeline = 2;              ///< frames in flight when running as fast as possible
  bool any_hit = false;               ///< trace in any-hit mode instead of closest hit
  client::SceneOptions scene;         ///< structure (kd or BVH) and refit of every scene
  std::optional<uint32_t> animation;  ///< clip; nullopt: the rest pose
};

/// Figures of the last second, summed over clients (the progress line).
struct Progress {
  std::mutex mutex;
  uint64_t frames = 0;
  double build_ms_sum = 0;
  double frame_ms_sum = 0;
  double query_ms_sum = 0;
  uint64_t rebuilt_triangles_sum = 0;  ///< FrameBuilt.stats.rebuilt_triangles
  uint64_t total_frames = 0;
};

/// What one client measured.
struct ClientResult {
  uint64_t frames = 0;           ///< frames built after the first
  uint64_t rays = 0;             ///< rays traced
  uint64_t hits = 0;             ///< rays that hit (closest) or were occluded (any)
  uint64_t misordered = 0;       ///< replies out of order or for the wrong frame
  uint64_t error_replies = 0;    ///< Error replies
  double elapsed_s = 0;          ///< from the first UpdateFrame to the last reply
  double create_ms = 0;          ///< CreateScene round trip (first build included)
  TreeStats last_tree;           ///< the last FrameBuilt's tree figures
  std::vector<double> build_ms;  ///< FrameBuilt.build_ms, server-observed
  std::vector<double> frame_ms;  ///< UpdateFrame sent -> FrameBuilt received
  std::vector<double> query_ms;  ///< TraceRays sent -> Hits received
  /// Server-observed stages of each frame: FrameBuilt.wait_ms (queued before the build),
  /// Hits.wait_ms (queued before the trace, waiting for the build) and Hits.trace_ms.
  std::vector<double> build_wait_ms, trace_wait_ms, trace_ms;
  /// FrameBuilt.stats.rebuilt_triangles per frame: what the frame's build rebuilt or
  /// refitted (all triangles unless the scene is two-level).
  std::vector<uint32_t> rebuilt_triangles;
  uint32_t instances = 0;  ///< meshes sent as instances of an earlier one (replay_meshes)
  std::string error;       ///< why the client stopped early, if it did
  /// hits_digest over every Hits reply in order (the frame traced and its hits or
  /// occlusion bytes): equal digests mean equal answers (the tests compare it with
  /// the same frames traced in process).
  uint64_t hits_digest = kDigestSeed;
  static constexpr uint64_t kDigestSeed = 0xcbf29ce484222325ull;  // FNV-1a's offset basis
};

/// Folds one Hits reply into a digest (FNV-1a over the frame number and the bytes).
uint64_t hits_digest(uint64_t digest, uint64_t frame, std::span<const uint8_t> bytes);

/// The ray batch client `client` traces each frame: primary rays of a camera framing
/// the first pose, then the random rays.
std::vector<Ray> replay_rays(const anim::Animator& animator, const ReplayConfig& config,
                             uint32_t client);

/// The scene's meshes for a server of `limits`: repeated rigid and static drawings of one
/// mesh as instances of the first (Animator::mesh_data(true)) when the server takes that
/// many instances, else every mesh with its own geometry (an older server knows none).
std::vector<MeshData> replay_meshes(const anim::Animator& animator, const client::Limits& limits);

/// The animation time of frame `frame` (1, 2, ...) for a paced run (config.fps > 0),
/// wrapped to the clip's duration.
double paced_time(const anim::Animator& animator, const ReplayConfig& config, uint64_t frame);

/// Runs one client to the end of the configured frames or seconds, or until
/// `stop` is set. Never throws: failures end up in ClientResult::error.
ClientResult run_replay_client(const anim::Model& model, const ReplayConfig& config,
                               uint32_t client_index, Progress& progress,
                               const std::atomic<bool>& stop);

}  // namespace pathkd::replay

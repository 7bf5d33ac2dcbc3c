#include "replay_client.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <thread>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/camera.hpp"
#include "pathkd/client/connection.hpp"

namespace pathkd::replay {
namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct InFlight {
  uint64_t frame = 0;
  uint64_t update_id = 0;
  uint64_t trace_id = 0;
  Clock::time_point update_sent;
  Clock::time_point trace_sent;
};

}  // namespace

uint64_t hits_digest(uint64_t digest, uint64_t frame, std::span<const uint8_t> bytes) {
  auto fold = [&](uint8_t b) { digest = (digest ^ b) * 0x100000001b3ull; };
  for (int i = 0; i < 8; ++i) fold(uint8_t(frame >> (8 * i)));
  for (uint8_t b : bytes) fold(b);
  return digest;
}

std::vector<MeshData> replay_meshes(const anim::Animator& animator, const client::Limits& limits) {
  if (limits.max_instances_per_scene > 0) {
    std::vector<MeshData> meshes = animator.mesh_data(true);
    uint32_t instances = 0;
    for (const MeshData& m : meshes) instances += m.instance_of != kNotInstance;
    if (instances <= limits.max_instances_per_scene) return meshes;
  }
  return animator.mesh_data(false);
}

double paced_time(const anim::Animator& animator, const ReplayConfig& c, uint64_t frame) {
  double t = double(frame) / c.fps;
  if (animator.duration() > 0) t = std::fmod(t, animator.duration());
  return t;
}

// The ray batch: primary rays of a camera framing the first pose, then random rays.
std::vector<Ray> replay_rays(const anim::Animator& animator, const ReplayConfig& c,
                             uint32_t client) {
  const anim::Bounds bounds = animator.bounds();
  std::vector<Ray> rays;
  if (c.width > 0 && c.height > 0)
    rays = anim::primary_rays(anim::frame_bounds(bounds), c.width, c.height);
  if (c.random_rays > 0) {
    const std::vector<Ray> r =
        anim::random_rays(bounds, c.random_rays, 0x9e3779b97f4a7c15ull + client);
    rays.insert(rays.end(), r.begin(), r.end());
  }
  return rays;
}

ClientResult run_replay_client(const anim::Model& model, const ReplayConfig& c,
                               uint32_t client_index, Progress& progress,
                               const std::atomic<bool>& stop) {
  ClientResult result;
  try {
    client::Connection conn(c.host, c.port);
    const client::Welcome welcome = conn.hello("pathkd-replay/" + std::to_string(client_index));
    anim::Animator animator(model, c.animation);
    const double duration = animator.duration();
    const std::vector<MeshData> meshes = replay_meshes(animator, welcome.limits);
    for (const MeshData& m : meshes) result.instances += m.instance_of != kNotInstance;
    const std::vector<Ray> rays = replay_rays(animator, c, client_index);
    const TraceMode mode = c.any_hit ? TraceMode::kAny : TraceMode::kClosest;
    const auto created_at = Clock::now();
    const uint64_t scene = conn.create_scene(meshes, 0, c.scene).scene_id;
    result.create_ms = ms_between(created_at, Clock::now());

    std::deque<InFlight> in_flight;
    uint64_t next_frame = 1;
    uint64_t last_traced_frame = 0;
    // Paced runs read each frame's replies before the next (no reply waits
    // behind a sleep, so latencies are exact); free runs keep `pipeline` frames
    // in flight.
    const size_t depth = c.fps > 0 ? 1 : std::max<uint32_t>(c.pipeline, 1);
    const auto start = Clock::now();
    const auto elapsed_s = [&] {
      return std::chrono::duration<double>(Clock::now() - start).count();
    };
    auto more_frames = [&] {
      if (stop.load(std::memory_order_relaxed)) return false;
      if (c.frames > 0 && next_frame > c.frames) return false;
      if (c.seconds > 0 && elapsed_s() >= c.seconds) return false;
      return true;
    };
    client::FrameUpdate update;
    for (;;) {
      if (in_flight.size() < depth && more_frames()) {
        if (c.fps > 0) {
          std::this_thread::sleep_until(
              start + std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double>((next_frame - 1) / c.fps)));
        }
        // Animation time: the frame's slot when paced, the wall clock otherwise.
        double t = c.fps > 0 ? paced_time(animator, c, next_frame) : elapsed_s();
        if (c.fps <= 0 && duration > 0) t = std::fmod(t, duration);
        animator.evaluate(t);
        update.positions.clear();
        update.transforms.clear();
        // Static meshes are never sent: the server refuses an update of one.
        for (size_t i = 0; i < animator.instance_count(); ++i) {
          if (animator.motion(i) == Motion::kRigid) {
            update.transforms.push_back({static_cast<uint32_t>(i), animator.transform(i)});
          } else if (animator.motion(i) == Motion::kDeforming) {
            update.positions.push_back({static_cast<uint32_t>(i), animator.positions(i)});
          }
        }
        InFlight f;
        f.frame = next_frame++;
        f.update_sent = Clock::now();
        f.update_id = conn.send_update_frame(scene, f.frame, update);
        f.trace_sent = Clock::now();
        f.trace_id = conn.send_trace(scene, rays, mode, f.frame);
        in_flight.push_back(f);
        continue;
      }
      if (in_flight.empty()) break;
      const InFlight f = in_flight.front();
      in_flight.pop_front();
      client::Reply built = conn.read_reply();
      const auto built_at = Clock::now();
      client::Reply hits = conn.read_reply();
      const auto hits_at = Clock::now();
      if (built.is_error() || hits.is_error()) {
        ++result.error_replies;
        built.throw_if_error();
        hits.throw_if_error();
      }
      const client::FrameBuilt& fb = built.get<client::FrameBuilt>();
      const client::Hits& h = hits.get<client::Hits>();
      // Replies come in request order, each for its own frame or later.
      if (built.request_id != f.update_id || hits.request_id != f.trace_id || fb.frame != f.frame ||
          h.frame() < f.frame || h.frame() < last_traced_frame || h.size() != rays.size()) {
        ++result.misordered;
      }
      last_traced_frame = h.frame();
      if (mode == TraceMode::kAny) {
        for (uint8_t o : h.occluded()) result.hits += o != 0;
        result.hits_digest = hits_digest(result.hits_digest, h.frame(), h.occluded());
      } else {
        for (const Hit& hit : h.hits()) result.hits += hit.prim != kInvalidId;
        result.hits_digest =
            hits_digest(result.hits_digest, h.frame(),
                        {reinterpret_cast<const uint8_t*>(h.hits().data()), h.hits().size_bytes()});
      }
      ++result.frames;
      result.rays += rays.size();
      const double frame_ms = ms_between(f.update_sent, built_at);
      const double query_ms = ms_between(f.trace_sent, hits_at);
      result.build_ms.push_back(fb.build_ms);
      result.last_tree = fb.stats;
      result.rebuilt_triangles.push_back(fb.stats.rebuilt_triangles);
      result.frame_ms.push_back(frame_ms);
      result.query_ms.push_back(query_ms);
      result.build_wait_ms.push_back(fb.wait_ms);
      result.trace_wait_ms.push_back(h.wait_ms());
      result.trace_ms.push_back(h.trace_ms());
      std::lock_guard lock(progress.mutex);
      ++progress.frames;
      ++progress.total_frames;
      progress.build_ms_sum += fb.build_ms;
      progress.frame_ms_sum += frame_ms;
      progress.query_ms_sum += query_ms;
      progress.rebuilt_triangles_sum += fb.stats.rebuilt_triangles;
    }
    result.elapsed_s = elapsed_s();
    conn.drop_scene(scene);
  } catch (const std::exception& e) {
    result.error = e.what();
  }
  if (result.elapsed_s == 0 && !result.frame_ms.empty()) {
    double sum = 0;
    for (double ms : result.frame_ms) sum += ms;
    result.elapsed_s = sum / 1000;  // stopped early: a lower bound of the time spent
  }
  return result;
}

}  // namespace pathkd::replay

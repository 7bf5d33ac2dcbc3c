#include "request_handler.hpp"

#include <chrono>
#include <cstring>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "pathkd/wire/buffer_pool.hpp"
#include "pathkd/wire/envelope.hpp"
#include "pathkd/wire/struct_vector_builder.hpp"
#include "wire_validation.hpp"

namespace pathkd::server {

namespace {

using wire::ErrorCode;
using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point t0, Clock::time_point t1) {
  return std::chrono::duration<double, std::milli>(t1 - t0).count();
}

double ms_since(Clock::time_point t0) { return ms_between(t0, Clock::now()); }

// Compares in time independent of where the strings differ.
bool same_token(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= (unsigned char)(a[i] ^ b[i]);
  return diff == 0;
}

Failure not_found(uint64_t scene) {
  return {ErrorCode::NotFound, fmt::format("scene {} not found on this connection", scene),
          int64_t(scene)};
}

// `what` needs `bytes` more than the budget has left; element: the budget.
Failure over_budget(const MemoryBudget& budget, uint64_t bytes, const std::string& what) {
  return {ErrorCode::LimitExceeded,
          fmt::format("{} needs {} bytes, beyond the server's memory budget of {} bytes "
                      "(--max-memory-bytes; {} bytes in use)",
                      what, bytes, budget.limit(), budget.in_use()),
          int64_t(budget.limit())};
}

// An allocation failed (std::bad_alloc): a limit reached, not a broken device.
Failure out_of_memory(const std::string& what) {
  return {ErrorCode::LimitExceeded, fmt::format("out of memory {}", what), -1};
}

Failure shutting_down() {
  return {ErrorCode::ShuttingDown, "the server is shutting down: the request was read but not run",
          -1};
}

// A received message and its charge on the memory budget, released together.
struct OwnedMessage {
  wire::MessageBuffer message;
  MemoryBudget::Lease lease;
};

}  // namespace

RequestHandler::RequestHandler(ServiceContext& context, std::string peer, ReplySink sink)
    : context_(context), peer_(std::move(peer)), sink_(std::move(sink)) {}

RequestHandler::~RequestHandler() { drop_all_scenes(); }

bool RequestHandler::begin_request(uint64_t request_id, uint64_t& seq) {
  std::lock_guard lock(mutex_);
  seq = next_seq_++;
  open_ids_.emplace(seq, request_id);
  return !refusing_;
}

size_t RequestHandler::unanswered() const {
  std::lock_guard lock(mutex_);
  return size_t(next_seq_ - next_to_send_);
}

void RequestHandler::complete(uint64_t seq, ReplyBuffer reply, bool close_after) {
  std::lock_guard lock(mutex_);
  // A sequence number answered already (ShuttingDown by refuse_pending) keeps that answer.
  if (shut_ || seq < next_to_send_ || done_.count(seq)) return;
  open_ids_.erase(seq);
  MemoryBudget::Lease lease = context_.budget.force_reserve(reply.size());
  done_.emplace(seq, Done{std::move(reply), close_after, std::move(lease)});
  flush_locked();
}

void RequestHandler::flush_locked() {
  // The sink is called under the lock so replies leave in request order; it
  // only queues the buffer on the connection (which charges it from then on).
  for (auto it = done_.find(next_to_send_); it != done_.end(); it = done_.find(next_to_send_)) {
    sink_(std::move(it->second.reply), it->second.close_after);
    done_.erase(it);
    ++next_to_send_;
  }
}

void RequestHandler::refuse_pending() {
  std::lock_guard lock(mutex_);
  refusing_ = true;
  if (shut_) return;
  for (const auto& [seq, id] : open_ids_) {
    context_.stats.error_sent(uint32_t(ErrorCode::ShuttingDown));
    ReplyBuffer reply = make_error(id, shutting_down());
    MemoryBudget::Lease lease = context_.budget.force_reserve(reply.size());
    done_.emplace(seq, Done{std::move(reply), false, std::move(lease)});
  }
  open_ids_.clear();
  flush_locked();
}

void RequestHandler::fail(uint64_t seq, uint64_t request_id, const Failure& failure,
                          bool close_after) {
  context_.stats.error_sent(uint32_t(failure.code));
  spdlog::debug("{}: request {} failed: {} ({})", peer_, request_id, failure.message,
                wire::EnumNameErrorCode(failure.code));
  complete(seq, make_error(request_id, failure), close_after);
}

void RequestHandler::shutdown() {
  {
    std::lock_guard lock(mutex_);
    shut_ = true;
    done_.clear();
    open_ids_.clear();
    sink_ = nullptr;
  }
  drop_all_scenes();
}

void RequestHandler::drop_all_scenes() {
  for (size_t i = 0; i < scenes_.size(); ++i) context_.stats.scene_closed();
  scenes_.clear();
}

std::shared_ptr<SceneState> RequestHandler::find_scene(uint64_t id) {
  auto it = scenes_.find(id);
  if (it == scenes_.end()) return nullptr;
  if (it->second->creation_failed()) {
    scenes_.erase(it);
    context_.stats.scene_closed();
    return nullptr;
  }
  return it->second;
}

void RequestHandler::handle_bad_prefix(wire::PrefixError error, uint32_t length) {
  uint64_t seq = 0;
  begin_request(0, seq);
  closing_ = true;
  const std::string message =
      error == wire::PrefixError::kTooLarge
          ? fmt::format("length prefix {} exceeds the limit of {} bytes", length,
                        context_.config.limits.max_message_bytes)
          : fmt::format("length prefix {} is below the smallest message ({} bytes)", length,
                        wire::kMinMessageBytes);
  spdlog::warn("{}: {}; closing", peer_, message);
  fail(seq, 0, {ErrorCode::BadFrame, message, int64_t(length)}, true);
}

void RequestHandler::handle_skipped(wire::SkipReason reason, uint32_t length,
                                    std::span<const uint8_t> head) {
  const uint64_t id = wire::peek_request_id(head).value_or(0);
  uint64_t seq = 0;
  if (!begin_request(id, seq)) return fail(seq, id, shutting_down());
  if (!greeted_) {
    closing_ = true;
    return fail(seq, id, {ErrorCode::HelloRequired, "the first message must be Hello"}, true);
  }
  if (reason == wire::SkipReason::kOutOfMemory) {
    return fail(seq, id, out_of_memory(fmt::format("receiving a message of {} bytes", length)));
  }
  spdlog::warn("{}: dropped a message of {} bytes: over the memory budget", peer_, length);
  fail(seq, id,
       over_budget(context_.budget, uint64_t(length) + wire::kPrefixBytes,
                   fmt::format("a message of {} bytes", length)));
}

void RequestHandler::handle(wire::MessageBuffer message) {
  const uint64_t bytes = message.size();
  handle(std::move(message), context_.budget.force_reserve(bytes));
}

void RequestHandler::handle(wire::MessageBuffer message, MemoryBudget::Lease lease) {
  uint64_t seq = 0;
  if (closing_) {
    // Input after a closing reply is not read; the session stops before this.
    begin_request(0, seq);
    complete(seq, make_error(0, {ErrorCode::ShuttingDown, "connection is closing"}), true);
    return;
  }
  const wire::Envelope* envelope = wire::verify_envelope(message);
  if (!envelope) {
    begin_request(0, seq);
    fail(seq, 0,
         {ErrorCode::MalformedMessage,
          fmt::format("message of {} bytes failed FlatBuffers verification (expected a "
                      "size-prefixed Envelope buffer with file identifier PKD1)",
                      message.body().size())});
    return;
  }
  const uint64_t id = envelope->request_id();
  const wire::Message type = envelope->message_type();
  if (!begin_request(id, seq)) return fail(seq, id, shutting_down());
  if (!greeted_ && type != wire::Message::Hello) {
    closing_ = true;
    fail(seq, id, {ErrorCode::HelloRequired, "the first message must be Hello"}, true);
    return;
  }
  // The tasks below keep the message (and so its charge) alive until they answer.
  auto held = std::make_shared<OwnedMessage>(OwnedMessage{std::move(message), std::move(lease)});
  std::shared_ptr<const wire::MessageBuffer> owner(held, &held->message);
  switch (type) {
    case wire::Message::Hello:
      return on_hello(seq, id, *envelope->message_as_Hello());
    case wire::Message::CreateScene:
      return on_create_scene(seq, id, *envelope->message_as_CreateScene(), owner);
    case wire::Message::UpdateFrame:
      return on_update_frame(seq, id, *envelope->message_as_UpdateFrame(), owner);
    case wire::Message::TraceRays:
      return on_trace(seq, id, *envelope->message_as_TraceRays(), owner);
    case wire::Message::Stats:
      return on_stats(seq, id);
    case wire::Message::DropScene:
      return on_drop_scene(seq, id, *envelope->message_as_DropScene());
    default:
      break;
  }
  // Replies sent as requests, NONE, and types from a newer schema (the
  // verifier accepts unknown union types, leaving them to us).
  const char* name =
      uint8_t(type) <= uint8_t(wire::Message::MAX) ? wire::EnumNameMessage(type) : "";
  fail(seq, id,
       {ErrorCode::UnknownMessage,
        fmt::format("message type {} ({}) is not a request", uint32_t(type),
                    *name ? name : "unknown"),
        int64_t(type)});
}

void RequestHandler::on_hello(uint64_t seq, uint64_t id, const wire::Hello& m) {
  if (greeted_) {
    fail(seq, id, {ErrorCode::InvalidArgument, "Hello was already received on this connection"});
    return;
  }
  if (m.protocol_version() != wire::kProtocolVersion) {
    closing_ = true;
    fail(seq, id,
         {ErrorCode::ProtocolMismatch,
          fmt::format("protocol version {} is not supported (server speaks {})",
                      m.protocol_version(), wire::kProtocolVersion),
          int64_t(m.protocol_version())},
         true);
    return;
  }
  const std::string name = m.client_name() ? m.client_name()->str() : "";
  if (!context_.config.auth_token.empty()) {
    const std::string_view token =
        m.auth_token() ? std::string_view(m.auth_token()->c_str(), m.auth_token()->size()) : "";
    if (!same_token(token, context_.config.auth_token)) {
      closing_ = true;
      spdlog::warn("{}: refused Hello from '{}': wrong or missing auth token", peer_, name);
      fail(seq, id, {ErrorCode::Unauthorized, "wrong or missing auth token"}, true);
      return;
    }
  }
  greeted_ = true;
  spdlog::info("{}: hello from '{}'", peer_, name);
  complete(seq, make_welcome(id, context_.device, context_.config.limits));
}

void RequestHandler::on_create_scene(uint64_t seq, uint64_t id, const wire::CreateScene& m,
                                     std::shared_ptr<const wire::MessageBuffer> owner) {
  // Failed creations still in the table do not count against the limit.
  for (auto it = scenes_.begin(); it != scenes_.end();) {
    if (it->second->creation_failed()) {
      it = scenes_.erase(it);
      context_.stats.scene_closed();
    } else {
      ++it;
    }
  }
  const auto& limits = context_.config.limits;
  if (scenes_.size() >= limits.max_scenes_per_connection) {
    fail(seq, id,
         {ErrorCode::LimitExceeded,
          fmt::format("this connection already holds {} scenes, the limit", scenes_.size()),
          int64_t(limits.max_scenes_per_connection)});
    return;
  }
  if (m.structure() != wire::Structure::Kd && m.structure() != wire::Structure::Bvh) {
    fail(seq, id,
         {ErrorCode::InvalidArgument,
          fmt::format("structure {} is unknown (Kd = 0, Bvh = 1)", uint32_t(m.structure())),
          int64_t(m.structure())});
    return;
  }
  if (m.refit() && m.structure() != wire::Structure::Bvh) {
    fail(seq, id, {ErrorCode::InvalidArgument, "refit applies to the Bvh structure only", -1});
    return;
  }
  BuildConfig config;
  config.structure = m.structure() == wire::Structure::Bvh ? Structure::kBvh : Structure::kKd;
  config.refit = m.refit();
  // Views into the message, which the build task keeps alive: the engine
  // validates each mesh and copies it once, straight into device memory.
  std::vector<MeshView> meshes;
  if (auto failure = mesh_views(m, limits, meshes)) {
    fail(seq, id, *failure);
    return;
  }
  // What the scene stores: an instance has no triangles or vertices of its own.
  uint32_t triangles = 0;
  uint64_t vertices = 0;
  uint32_t instances = 0;
  for (const MeshView& mesh : meshes) {
    triangles += uint32_t(mesh.indices.size() / 3);
    vertices += mesh.positions.size() / 3;
    instances += mesh.instance_of != kNotInstance;
  }
  // Charged before anything is built; the first build's figures replace the estimate.
  const uint64_t estimate = scene_estimate_bytes(triangles, vertices, instances);
  auto footprint = context_.budget.try_reserve(estimate);
  if (!footprint) {
    fail(seq, id,
         over_budget(
             context_.budget, estimate,
             instances == 0
                 ? fmt::format("a scene of {} triangles and {} vertices", triangles, vertices)
                 : fmt::format("a scene of {} triangles, {} vertices and {} instances", triangles,
                               vertices, instances)));
    return;
  }
  const uint64_t scene_id = context_.next_scene_id++;
  const uint64_t first_frame = m.frame();
  auto scene = std::make_shared<SceneState>(scene_id, first_frame, mesh_rules(meshes), triangles,
                                            context_.builds);
  scene->footprint() = std::move(*footprint);
  scenes_.emplace(scene_id, scene);
  context_.stats.scene_opened();
  auto self = shared_from_this();
  scene->post_build([this, self, seq, id, scene = scene.get(), first_frame, config,
                     meshes = std::move(meshes), owner = std::move(owner)] {
    const auto t0 = Clock::now();
    try {
      // Refuses NaN/Inf coordinates and indices out of range, naming them, as the
      // Error reply then does (failure_from).
      scene->scene() =
          std::make_unique<Scene>(context_.engine, std::span<const MeshView>(meshes), config);
      auto frame = scene->scene()->build();
      const double ms = ms_since(t0);
      context_.stats.frame_built(frame->stats().build_ms, false);
      const TreeStats stats = frame->stats();
      scene->footprint().force_resize(scene_charge_bytes(stats, scene->vertex_total()));
      scene->publish(first_frame, std::move(frame));
      spdlog::info("{}: scene {} created: {} meshes ({} instances), {} triangles stored", peer_,
                   scene->id(), scene->mesh_count(), scene->instance_count(),
                   scene->triangle_count());
      spdlog::debug("{}: scene {} frame {} built in {:.2f} ms", peer_, scene->id(), first_frame,
                    ms);
      complete(seq, make_scene_created(id, scene->id(), first_frame, stats));
    } catch (const pathkd::Error& e) {
      scene->scene().reset();
      scene->abandon(first_frame, true);
      fail(seq, id, failure_from(e));
    } catch (const std::bad_alloc&) {
      scene->scene().reset();
      scene->abandon(first_frame, true);
      fail(seq, id, out_of_memory("creating the scene"));
    } catch (const std::exception& e) {
      scene->scene().reset();
      scene->abandon(first_frame, true);
      fail(seq, id, {ErrorCode::DeviceError, e.what()});
    }
  });
}

void RequestHandler::on_update_frame(uint64_t seq, uint64_t id, const wire::UpdateFrame& m,
                                     std::shared_ptr<const wire::MessageBuffer> owner) {
  auto scene = find_scene(m.scene_id());
  if (!scene) return fail(seq, id, not_found(m.scene_id()));
  // Everything the update names is checked here, before a frame number is taken or any of
  // it reaches the engine: a refused update leaves the scene as it was.
  if (auto failure = check_update(m, scene->mesh_rules())) return fail(seq, id, *failure);
  uint64_t last = 0;
  if (!scene->claim_frame(m.frame(), last)) {
    return fail(seq, id,
                {ErrorCode::InvalidArgument,
                 fmt::format("frame {} does not follow frame {} of scene {}", m.frame(), last,
                             m.scene_id()),
                 int64_t(m.frame())});
  }
  auto self = shared_from_this();
  const auto received = Clock::now();
  scene->post_build(
      [this, self, seq, id, scene = scene.get(), msg = &m, owner = std::move(owner), received] {
        const uint64_t number = msg->frame();
        const auto t0 = Clock::now();
        const double wait_ms = ms_between(received, t0);
        try {
          Scene* engine_scene = scene->scene().get();
          if (!engine_scene)
            throw pathkd::Error(pathkd::ErrorCode::kNotFound, "scene failed to build");
          if (const auto* list = msg->positions()) {
            for (const wire::MeshPositions* p : *list) {
              engine_scene->set_positions(p->mesh(), as_span(p->positions()));
            }
          }
          if (const auto* list = msg->transforms()) {
            for (const wire::MeshTransform* t : *list) {
              Transform transform;
              std::memcpy(transform.data(), t->transform()->data(), sizeof(transform));
              engine_scene->set_transform(t->mesh(), transform);
            }
          }
          auto frame = engine_scene->build();
          const double ms = ms_since(t0);
          const bool over = ms > context_.config.frame_budget_ms;
          context_.stats.frame_built(frame->stats().build_ms, over);
          if (over) {
            spdlog::warn("{}: scene {} frame {} over budget: {:.2f} ms (budget {:.2f} ms)", peer_,
                         scene->id(), number, ms, context_.config.frame_budget_ms);
          }
          const TreeStats stats = frame->stats();
          scene->footprint().force_resize(scene_charge_bytes(stats, scene->vertex_total()));
          scene->publish(number, std::move(frame));
          complete(seq, make_frame_built(id, scene->id(), number, ms, wait_ms, stats));
        } catch (const pathkd::Error& e) {
          scene->abandon(number, false);
          fail(seq, id, failure_from(e));
        } catch (const std::bad_alloc&) {
          scene->abandon(number, false);
          fail(seq, id, out_of_memory(fmt::format("building frame {}", number)));
        } catch (const std::exception& e) {
          scene->abandon(number, false);
          fail(seq, id, {ErrorCode::DeviceError, e.what()});
        }
      });
}

void RequestHandler::on_trace(uint64_t seq, uint64_t id, const wire::TraceRays& m,
                              std::shared_ptr<const wire::MessageBuffer> owner) {
  const uint64_t scene_id = m.scene_id();
  auto scene = find_scene(scene_id);
  if (!scene) return fail(seq, id, not_found(scene_id));
  if (auto failure = check_ray_count(m, context_.config.limits)) return fail(seq, id, *failure);
  if (m.mode() != wire::TraceMode::Closest && m.mode() != wire::TraceMode::Any) {
    return fail(seq, id,
                {ErrorCode::InvalidArgument,
                 fmt::format("trace mode {} is unknown", uint32_t(m.mode())), int64_t(m.mode())});
  }
  auto self = shared_from_this();
  const auto received = Clock::now();
  auto handler = [this, self, seq, id, scene_id, msg = &m, owner = std::move(owner), received](
                     std::shared_ptr<const Frame> frame, uint64_t number) mutable {
    if (!frame) {
      fail(seq, id,
           {ErrorCode::FrameUnavailable,
            fmt::format("frame {} of scene {} will not be built: its build failed",
                        msg->min_frame(), scene_id),
            int64_t(msg->min_frame())});
      return;
    }
    context_.traces.post(
        [this, self, seq, id, scene_id, msg, owner = std::move(owner), frame = std::move(frame),
         number, received] { run_trace(seq, id, scene_id, *msg, frame, number, received); });
  };
  uint64_t latest = 0;
  if (scene->acquire(m.min_frame(), std::move(handler), latest) ==
      SceneState::Acquire::kUnavailable) {
    fail(seq, id,
         {ErrorCode::FrameUnavailable,
          fmt::format("frame {} of scene {} was never requested (latest frame: {})", m.min_frame(),
                      scene_id, latest),
          int64_t(m.min_frame())});
  }
}

void RequestHandler::run_trace(uint64_t seq, uint64_t id, uint64_t scene, const wire::TraceRays& m,
                               const std::shared_ptr<const Frame>& frame, uint64_t frame_number,
                               Clock::time_point received) {
  const double wait_ms = ms_between(received, Clock::now());
  const auto floats = as_span(m.rays());
  const std::span<const Ray> rays(reinterpret_cast<const Ray*>(floats.data()),
                                  floats.size() / wire::kFloatsPerRay);
  if (auto failure = check_rays(rays)) return fail(seq, id, *failure);
  const TraceMode mode = wire::to_engine(m.mode());
  // The reply's bytes, charged before they are allocated (complete() charges the
  // finished buffer in turn).
  const uint64_t reply_bytes =
      uint64_t(rays.size()) * (mode == TraceMode::kClosest ? sizeof(Hit) : 1) + 256;
  auto reply_lease = context_.budget.try_reserve(reply_bytes);
  if (!reply_lease) {
    return fail(seq, id,
                over_budget(context_.budget, reply_bytes,
                            fmt::format("the reply to {} rays", rays.size())));
  }
  try {
    // The engine writes its hits straight into the reply: no copy of a
    // million-ray result.
    wire::StructVectorBuilder fbb(rays.size() * sizeof(Hit) + 256,
                                  &wire::PoolAllocator::instance());
    flatbuffers::Offset<flatbuffers::Vector<const wire::Hit*>> hits;
    flatbuffers::Offset<flatbuffers::Vector<uint8_t>> occluded;
    const auto t0 = Clock::now();
    if (mode == TraceMode::kClosest) {
      wire::Hit* out = nullptr;
      hits = fbb.reserve_structs<wire::Hit>(rays.size(), &out);
      frame->trace(rays, mode, std::span<Hit>(reinterpret_cast<Hit*>(out), rays.size()));
    } else {
      uint8_t* out = nullptr;
      occluded = fbb.CreateUninitializedVector<uint8_t>(rays.size(), &out);
      frame->occluded(rays, std::span<uint8_t>(out, rays.size()));
    }
    const double trace_ms = ms_since(t0);
    context_.stats.rays_traced(rays.size(), trace_ms);
    auto msg =
        wire::CreateHits(fbb, scene, frame_number, m.mode(), hits, occluded, wait_ms, trace_ms);
    complete(seq, wire::finish_envelope(fbb, id, wire::Message::Hits, msg.Union()));
  } catch (const pathkd::Error& e) {
    fail(seq, id, failure_from(e));
  } catch (const std::bad_alloc&) {
    fail(seq, id, out_of_memory(fmt::format("tracing {} rays", rays.size())));
  } catch (const std::exception& e) {
    fail(seq, id, {ErrorCode::DeviceError, e.what()});
  }
}

void RequestHandler::on_stats(uint64_t seq, uint64_t id) {
  complete(seq, make_stats_reply(id, context_.stats.snapshot()));
}

void RequestHandler::on_drop_scene(uint64_t seq, uint64_t id, const wire::DropScene& m) {
  auto it = scenes_.find(m.scene_id());
  if (it == scenes_.end()) return fail(seq, id, not_found(m.scene_id()));
  // Builds and traces already queued hold their own reference and still
  // answer; later requests naming the scene get NotFound.
  scenes_.erase(it);
  context_.stats.scene_closed();
  spdlog::info("{}: scene {} dropped", peer_, m.scene_id());
  complete(seq, make_scene_dropped(id, m.scene_id()));
}

}  // namespace pathkd::server

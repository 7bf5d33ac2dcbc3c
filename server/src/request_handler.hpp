// One connection's requests: verification, limits, validation and dispatch to
// the engine workers. It knows no sockets: messages go in, reply buffers come
// out through a sink, in request order, so it is tested with bytes alone.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>

#include "failure.hpp"
#include "memory_budget.hpp"
#include "pathkd/wire/framing.hpp"
#include "reply_builder.hpp"
#include "scene_state.hpp"
#include "service_context.hpp"

namespace pathkd::server {

/// Turns one connection's messages into ordered replies.
class RequestHandler : public std::enable_shared_from_this<RequestHandler> {
 public:
  /// Receives every reply, in request order, from any thread. close_after:
  /// the connection closes once this reply is written.
  using ReplySink = std::function<void(ReplyBuffer reply, bool close_after)>;

  RequestHandler(ServiceContext& context, std::string peer, ReplySink sink);
  ~RequestHandler();
  RequestHandler(const RequestHandler&) = delete;
  RequestHandler& operator=(const RequestHandler&) = delete;

  /// Handles one complete message (4-byte prefix and body). Calls for one
  /// connection come from one thread at a time, in arrival order. `lease` is the
  /// message's charge on the memory budget, held until the request is answered.
  void handle(wire::MessageBuffer message, MemoryBudget::Lease lease);
  /// The same, charging the message's bytes to the budget now.
  void handle(wire::MessageBuffer message);
  /// The decoder dropped a well-framed body unread (over the memory budget, or its
  /// allocation failed): LimitExceeded, addressed to the request id read from `head`.
  void handle_skipped(wire::SkipReason reason, uint32_t length, std::span<const uint8_t> head);
  /// The decoder refused a length prefix: Error, then close.
  void handle_bad_prefix(wire::PrefixError error, uint32_t length);
  /// Requests whose replies have not reached the sink yet.
  size_t unanswered() const;
  /// A reply that closes the connection is queued: read nothing more.
  bool closing() const { return closing_; }
  /// Server shutdown: every request read and not yet answered is answered now with
  /// Error (ShuttingDown), and so is every later one; replies of work still running
  /// are then dropped. Safe from any thread; call it once no engine work runs.
  void refuse_pending();
  /// The connection is gone: its scenes are dropped and replies discarded.
  void shutdown();

 private:
  /// The next sequence number, for request `request_id`; false when the handler is
  /// refusing (refuse_pending), in which case the caller answers ShuttingDown.
  bool begin_request(uint64_t request_id, uint64_t& seq);
  void complete(uint64_t seq, ReplyBuffer reply, bool close_after = false);
  /// Hands the replies that are next in order to the sink; mutex_ held.
  void flush_locked();
  void fail(uint64_t seq, uint64_t request_id, const Failure& failure, bool close_after = false);
  /// The connection's scene `id`, or null (a failed creation counts as absent).
  std::shared_ptr<SceneState> find_scene(uint64_t id);
  void drop_all_scenes();

  void on_hello(uint64_t seq, uint64_t id, const wire::Hello& m);
  void on_create_scene(uint64_t seq, uint64_t id, const wire::CreateScene& m,
                       std::shared_ptr<const wire::MessageBuffer> owner);
  void on_update_frame(uint64_t seq, uint64_t id, const wire::UpdateFrame& m,
                       std::shared_ptr<const wire::MessageBuffer> owner);
  void on_trace(uint64_t seq, uint64_t id, const wire::TraceRays& m,
                std::shared_ptr<const wire::MessageBuffer> owner);
  void on_stats(uint64_t seq, uint64_t id);
  void on_drop_scene(uint64_t seq, uint64_t id, const wire::DropScene& m);
  /// Runs on a trace worker once the frame is known; `received`: when on_trace had the request.
  void run_trace(uint64_t seq, uint64_t id, uint64_t scene, const wire::TraceRays& m,
                 const std::shared_ptr<const Frame>& frame, uint64_t frame_number,
                 std::chrono::steady_clock::time_point received);

  ServiceContext& context_;
  const std::string peer_;

  // Touched only by handle()/shutdown(), which the connection serializes.
  bool greeted_ = false;
  bool closing_ = false;
  std::map<uint64_t, std::shared_ptr<SceneState>> scenes_;

  struct Done {
    ReplyBuffer reply;
    bool close_after = false;
    MemoryBudget::Lease lease;  // the reply's bytes while it waits here
  };

  mutable std::mutex mutex_;  // the reorder buffer below
  ReplySink sink_;
  uint64_t next_seq_ = 0;
  uint64_t next_to_send_ = 0;
  std::map<uint64_t, Done> done_;          // finished out of order
  std::map<uint64_t, uint64_t> open_ids_;  // request id of each unanswered sequence number
  bool refusing_ = false;
  bool shut_ = false;
};

}  // namespace pathkd::server

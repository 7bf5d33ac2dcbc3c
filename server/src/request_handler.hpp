// One connection's requests: verification, limits, validation and dispatch to
// the engine workers. It knows no sockets: messages go in, reply buffers come
// out through a sink, in request order, so it is tested with bytes alone.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "failure.hpp"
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
  /// connection come from one thread at a time, in arrival order.
  void handle(wire::MessageBuffer message);
  /// The decoder refused a length prefix: Error, then close.
  void handle_bad_prefix(wire::PrefixError error, uint32_t length);
  /// Requests whose replies have not reached the sink yet.
  size_t unanswered() const;
  /// A reply that closes the connection is queued: read nothing more.
  bool closing() const { return closing_; }
  /// The connection is gone: its scenes are dropped and replies discarded.
  void shutdown();

 private:
  uint64_t begin_request();
  void complete(uint64_t seq, ReplyBuffer reply, bool close_after = false);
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
  /// Runs on a trace worker once the frame is known.
  void run_trace(uint64_t seq, uint64_t id, uint64_t scene, const wire::TraceRays& m,
                 const std::shared_ptr<const Frame>& frame, uint64_t frame_number);

  ServiceContext& context_;
  const std::string peer_;

  // Touched only by handle()/shutdown(), which the connection serializes.
  bool greeted_ = false;
  bool closing_ = false;
  std::map<uint64_t, std::shared_ptr<SceneState>> scenes_;

  mutable std::mutex mutex_;  // the reorder buffer below
  ReplySink sink_;
  uint64_t next_seq_ = 0;
  uint64_t next_to_send_ = 0;
  std::map<uint64_t, std::pair<ReplyBuffer, bool>> done_;  // finished out of order
  bool shut_ = false;
};

}  // namespace pathkd::server

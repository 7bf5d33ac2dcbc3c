// A client connection to pathkd-server, blocking or pipelined.
//
// Blocking: hello(), create_scene(), update_frame(), trace() ... send one
// request and return its reply, throwing ServerError for an Error reply.
// Pipelined: send_*() return the request id at once; read_reply() returns
// the replies one by one, in the order sent (Error replies as values). Keep
// fewer than Welcome.limits.max_pipelined_requests unanswered, or the server
// stops reading until replies are read.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "pathkd/client/replies.hpp"
#include "pathkd/client/requests.hpp"

namespace pathkd::client {

/// How a Connection connects and waits.
struct ConnectOptions {
  /// Largest reply accepted.
  uint32_t max_message_bytes = wire::kMaxMessageBytesCeiling;
  /// A read waiting longer than this fails with ConnectionError; 0 waits forever.
  int receive_timeout_ms = 0;
};

/// One connection to pathkd-server; not thread-safe (one thread at a time).
class Connection {
 public:
  /// Connects to host:port over TCP (Nagle off). Throws ConnectionError.
  Connection(const std::string& host, uint16_t port, ConnectOptions options = {});
  /// Connects to "host:port".
  static Connection connect(std::string_view endpoint, ConnectOptions options = {});
  ~Connection();
  Connection(Connection&&) noexcept;
  Connection& operator=(Connection&&) noexcept;

  // Blocking calls; each needs every earlier pipelined reply read first.
  Welcome hello(std::string_view client_name, std::string_view auth_token = {});
  SceneCreated create_scene(std::span<const MeshData> meshes, uint64_t first_frame = 0,
                            const SceneOptions& options = {});
  FrameBuilt update_frame(uint64_t scene, uint64_t frame, const FrameUpdate& update);
  Hits trace(uint64_t scene, std::span<const Ray> rays, TraceMode mode = TraceMode::kClosest,
             uint64_t min_frame = 0);
  StatsReply stats();
  void drop_scene(uint64_t scene);

  // Pipelined calls: each returns the request id its reply will carry.
  uint64_t send_hello(std::string_view client_name, std::string_view auth_token = {});
  uint64_t send_create_scene(std::span<const MeshData> meshes, uint64_t first_frame = 0,
                             const SceneOptions& options = {});
  uint64_t send_update_frame(uint64_t scene, uint64_t frame, const FrameUpdate& update);
  uint64_t send_trace(uint64_t scene, std::span<const Ray> rays,
                      TraceMode mode = TraceMode::kClosest, uint64_t min_frame = 0);
  uint64_t send_stats();
  uint64_t send_drop_scene(uint64_t scene);
  /// Writes bytes as they are (tests of malformed input); `replies` is how
  /// many replies they are expected to produce.
  void send_raw(std::span<const uint8_t> bytes, size_t replies = 1);
  /// The next reply. Throws ConnectionError when the connection fails.
  Reply read_reply();
  /// Requests sent whose replies were not read yet.
  size_t outstanding() const;
  /// The next request id send_*() will use.
  uint64_t next_request_id() const;
  /// Closes the socket.
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pathkd::client

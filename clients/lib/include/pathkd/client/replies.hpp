// The server's replies as plain C++ values, decoded from verified messages.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <variant>

#include "pathkd/types.hpp"
#include "pathkd/wire/framing.hpp"
#include "pathkd/wire/pathkd_generated.h"  // wire::ErrorCode, to compare ServerError::code()
#include "pathkd/wire/values.hpp"

namespace pathkd::client {

/// An Error reply: the server's code (pathkd::wire::ErrorCode) and message.
class ServerError : public std::runtime_error {
 public:
  ServerError(uint32_t code, std::string message, uint64_t request_id, int64_t element);
  /// The wire error code, e.g. 1 for InvalidArgument.
  uint32_t code() const { return code_; }
  /// The code's name, e.g. "InvalidArgument".
  const char* code_name() const;
  /// The server's message alone (what() adds the code name).
  const std::string& server_message() const { return server_message_; }
  uint64_t request_id() const { return request_id_; }
  /// The offending element's index, or -1.
  int64_t element() const { return element_; }

 private:
  uint32_t code_;
  std::string server_message_;
  uint64_t request_id_;
  int64_t element_;
};

/// The connection failed: refused, closed, timed out, or a reply was malformed.
class ConnectionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Welcome.limits: what the server accepts (all zero when the server sent none).
using Limits = wire::ServiceLimits;

/// Reply to Hello.
struct Welcome {
  uint32_t protocol_version = 0;
  std::string server_version;
  std::string device;
  Limits limits;
};

/// Reply to CreateScene, after the first build.
struct SceneCreated {
  uint64_t scene_id = 0;
  uint64_t frame = 0;
  TreeStats stats;
};

/// Reply to UpdateFrame.
struct FrameBuilt {
  uint64_t scene_id = 0;
  uint64_t frame = 0;
  double build_ms = 0;  ///< server-observed update and build time
  TreeStats stats;
  /// Server-observed: from the server's receipt of the request to the build's start
  /// (queued behind the scene's earlier frames and other scenes' builds); 0 from a
  /// server that does not report it.
  double wait_ms = 0;
};

/// A TraceRays reply. The hits are read in place from the received message
/// (a million-ray reply is not copied again).
class Hits {
 public:
  Hits() = default;
  /// `message` must hold a verified Hits envelope.
  explicit Hits(wire::MessageBuffer message);
  uint64_t scene_id() const { return scene_id_; }
  /// The frame traced.
  uint64_t frame() const { return frame_; }
  TraceMode mode() const { return mode_; }
  /// Closest mode: one hit per ray (empty in Any mode).
  std::span<const Hit> hits() const { return hits_; }
  /// Any mode: 1 where the ray hit something (empty in Closest mode).
  std::span<const uint8_t> occluded() const { return occluded_; }
  /// Rays answered.
  size_t size() const { return mode_ == TraceMode::kAny ? occluded_.size() : hits_.size(); }
  /// Server-observed: from the server's receipt of the request to the trace's start
  /// (waiting for min_frame's build and for a trace thread); 0 from a server that does not
  /// report it.
  double wait_ms() const { return wait_ms_; }
  /// Server-observed: the engine's trace of the batch.
  double trace_ms() const { return trace_ms_; }

 private:
  wire::MessageBuffer message_;
  uint64_t scene_id_ = 0;
  uint64_t frame_ = 0;
  TraceMode mode_ = TraceMode::kClosest;
  double wait_ms_ = 0, trace_ms_ = 0;
  std::span<const Hit> hits_;
  std::span<const uint8_t> occluded_;
};

/// Reply to Stats: server-wide counters since start.
using StatsReply = wire::StatsSnapshot;

/// Reply to DropScene.
struct SceneDropped {
  uint64_t scene_id = 0;
};

/// An Error reply read in pipelined use.
struct ErrorReply {
  uint32_t code = 0;
  std::string message;
  int64_t element = -1;
};

/// One reply, in the order the requests were sent.
struct Reply {
  uint64_t request_id = 0;
  std::variant<Welcome, SceneCreated, FrameBuilt, Hits, StatsReply, SceneDropped, ErrorReply> body;

  bool is_error() const { return std::holds_alternative<ErrorReply>(body); }
  /// The reply as T; throws ServerError for an Error reply, ConnectionError
  /// for another type.
  template <class T>
  T& get() {
    throw_if_error();
    if (T* value = std::get_if<T>(&body)) return *value;
    throw ConnectionError("reply to request " + std::to_string(request_id) +
                          " is not of the expected type");
  }
  /// Throws ServerError when this is an Error reply.
  void throw_if_error() const;
};

/// Verifies and decodes one received message; ConnectionError when it fails
/// verification or is not a reply.
Reply decode_reply(wire::MessageBuffer message);

/// Name of a wire error code ("InvalidArgument", ...), or "" for unknown codes.
const char* error_code_name(uint32_t code);

}  // namespace pathkd::client

// The plain C++ values of the wire's Limits, StatsReply and TreeStats tables,
// and the one conversion each way for each. The server fills them and the
// client library reads them back, so both sides share these structs; values.cpp
// pins every field list against the schema's (a field added on either side
// fails the build until both conversions carry it).
#pragma once

#include <cstdint>
#include <map>

#include <flatbuffers/flatbuffers.h>

#include "pathkd/types.hpp"
#include "pathkd/wire/framing.hpp"
#include "pathkd/wire/pathkd_generated.h"

namespace pathkd::wire {

/// Limits a client sees in Welcome; the server checks each before the work it bounds.
struct ServiceLimits {
  /// Largest length prefix accepted; checked before anything is allocated.
  uint32_t max_message_bytes = kDefaultMaxMessageBytes;
  /// Rays in one TraceRays (8M rays are 256 MiB of request).
  uint32_t max_rays_per_batch = 1u << 23;
  /// Triangles of one scene, all meshes together (engine ceiling: kMaxTriangles).
  uint32_t max_triangles_per_scene = 1u << 23;
  /// Meshes of one scene.
  uint32_t max_meshes_per_scene = 4096;
  /// Scenes one connection may hold at once.
  uint32_t max_scenes_per_connection = 16;
  /// Unanswered requests after which the server stops reading a connection.
  uint32_t max_pipelined_requests = 256;
  /// The server-wide memory budget over scenes, queued requests and replies (0: not told,
  /// an older server; the server itself always fills it).
  uint64_t max_memory_bytes = 0;
  /// Instances of one scene (meshes with instance_of >= 0; engine ceiling: kMaxInstances).
  /// 0 from an older server, which knows no instances.
  uint32_t max_instances_per_scene = kMaxInstances;
};

/// Server-wide counters since start (StatsReply).
struct StatsSnapshot {
  double uptime_s = 0;
  uint64_t connections_accepted = 0;
  uint64_t connections_open = 0;
  uint64_t scenes_open = 0;
  uint64_t frames_built = 0;
  uint64_t frames_over_budget = 0;  ///< builds slower than --frame-budget-ms
  double build_ms_p50 = 0;          ///< over the last 4096 builds
  double build_ms_p99 = 0;
  uint64_t rays_traced = 0;
  double trace_ms_total = 0;            ///< engine trace time, all batches
  double rays_per_second = 0;           ///< rays_traced / trace time
  std::map<uint32_t, uint64_t> errors;  ///< wire error code -> Error replies sent
  uint64_t memory_bytes_in_use = 0;     ///< charged against the memory budget now
  uint64_t memory_budget_bytes = 0;     ///< the budget (Limits.max_memory_bytes)
};

flatbuffers::Offset<Limits> make_limits(flatbuffers::FlatBufferBuilder& fbb,
                                        const ServiceLimits& limits);
/// Absent limits read as all zero.
ServiceLimits read_limits(const Limits* limits);

flatbuffers::Offset<StatsReply> make_stats_reply(flatbuffers::FlatBufferBuilder& fbb,
                                                 const StatsSnapshot& stats);
StatsSnapshot read_stats_reply(const StatsReply& stats);

/// Engine figures to the wire.
flatbuffers::Offset<TreeStats> make_tree_stats(flatbuffers::FlatBufferBuilder& fbb,
                                               const pathkd::TreeStats& stats);
/// Wire figures to the engine's struct (absent fields are zero).
pathkd::TreeStats read_tree_stats(const TreeStats* stats);

}  // namespace pathkd::wire

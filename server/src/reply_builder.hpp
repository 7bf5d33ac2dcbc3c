// Builders of the server's reply messages. Each returns the finished
// size-prefixed buffer, ready for the socket as is.
#pragma once

#include <cstdint>
#include <string>

#include <flatbuffers/flatbuffers.h>

#include "failure.hpp"
#include "pathkd/engine.hpp"
#include "server_config.hpp"
#include "service_stats.hpp"

namespace pathkd::server {

using ReplyBuffer = flatbuffers::DetachedBuffer;

ReplyBuffer make_error(uint64_t request_id, const Failure& failure);
ReplyBuffer make_welcome(uint64_t request_id, const std::string& device,
                         const ServiceLimits& limits);
ReplyBuffer make_scene_created(uint64_t request_id, uint64_t scene, uint64_t frame,
                               const TreeStats& stats);
/// build_ms: the update and build; wait_ms: from the request's receipt to the build's start.
ReplyBuffer make_frame_built(uint64_t request_id, uint64_t scene, uint64_t frame, double build_ms,
                             double wait_ms, const TreeStats& stats);
ReplyBuffer make_stats_reply(uint64_t request_id, const StatsSnapshot& stats);
ReplyBuffer make_scene_dropped(uint64_t request_id, uint64_t scene);

}  // namespace pathkd::server

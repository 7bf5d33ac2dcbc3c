#include "reply_builder.hpp"

#include "pathkd/wire/envelope.hpp"

#ifndef PATHKD_VERSION
#error "PATHKD_VERSION must be defined by the build"
#endif

namespace pathkd::server {

ReplyBuffer finish_reply(flatbuffers::FlatBufferBuilder& fbb, uint64_t request_id,
                         wire::Message type, flatbuffers::Offset<void> message) {
  auto envelope = wire::CreateEnvelope(fbb, request_id, type, message);
  wire::FinishSizePrefixedEnvelopeBuffer(fbb, envelope);
  return fbb.Release();
}

ReplyBuffer make_error(uint64_t request_id, const Failure& failure) {
  flatbuffers::FlatBufferBuilder fbb(256 + failure.message.size());
  auto msg = wire::CreateErrorDirect(fbb, failure.code, failure.message.c_str(), failure.element);
  return finish_reply(fbb, request_id, wire::Message::Error, msg.Union());
}

ReplyBuffer make_welcome(uint64_t request_id, const std::string& device, const ServiceLimits& l) {
  flatbuffers::FlatBufferBuilder fbb(512);
  auto limits = wire::CreateLimits(fbb, l.max_message_bytes, l.max_rays_per_batch,
                                   l.max_triangles_per_scene, l.max_meshes_per_scene,
                                   l.max_scenes_per_connection, l.max_pipelined_requests);
  auto msg = wire::CreateWelcomeDirect(fbb, wire::kProtocolVersion, PATHKD_VERSION, device.c_str(),
                                       limits);
  return finish_reply(fbb, request_id, wire::Message::Welcome, msg.Union());
}

ReplyBuffer make_scene_created(uint64_t request_id, uint64_t scene, uint64_t frame,
                               const TreeStats& stats) {
  flatbuffers::FlatBufferBuilder fbb(256);
  auto s = wire::make_tree_stats(fbb, stats);
  auto msg = wire::CreateSceneCreated(fbb, scene, frame, s);
  return finish_reply(fbb, request_id, wire::Message::SceneCreated, msg.Union());
}

ReplyBuffer make_frame_built(uint64_t request_id, uint64_t scene, uint64_t frame, double build_ms,
                             const TreeStats& stats) {
  flatbuffers::FlatBufferBuilder fbb(256);
  auto s = wire::make_tree_stats(fbb, stats);
  auto msg = wire::CreateFrameBuilt(fbb, scene, frame, build_ms, s);
  return finish_reply(fbb, request_id, wire::Message::FrameBuilt, msg.Union());
}

ReplyBuffer make_stats_reply(uint64_t request_id, const StatsSnapshot& s) {
  flatbuffers::FlatBufferBuilder fbb(512);
  std::vector<flatbuffers::Offset<wire::ErrorCount>> errors;
  for (const auto& [code, count] : s.errors) {
    errors.push_back(wire::CreateErrorCount(fbb, wire::ErrorCode(code), count));
  }
  auto msg = wire::CreateStatsReplyDirect(
      fbb, s.uptime_s, s.connections_accepted, s.connections_open, s.scenes_open, s.frames_built,
      s.build_ms_p50, s.build_ms_p99, s.rays_traced, s.trace_ms_total, s.rays_per_second, &errors,
      s.frames_over_budget);
  return finish_reply(fbb, request_id, wire::Message::StatsReply, msg.Union());
}

ReplyBuffer make_scene_dropped(uint64_t request_id, uint64_t scene) {
  flatbuffers::FlatBufferBuilder fbb(64);
  auto msg = wire::CreateSceneDropped(fbb, scene);
  return finish_reply(fbb, request_id, wire::Message::SceneDropped, msg.Union());
}

}  // namespace pathkd::server

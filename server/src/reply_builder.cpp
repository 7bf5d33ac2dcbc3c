#include "reply_builder.hpp"

#include "pathkd/wire/envelope.hpp"
#include "pathkd/wire/values.hpp"

#ifndef PATHKD_VERSION
#error "PATHKD_VERSION must be defined by the build"
#endif

namespace pathkd::server {

ReplyBuffer make_error(uint64_t request_id, const Failure& failure) {
  flatbuffers::FlatBufferBuilder fbb(256 + failure.message.size());
  auto msg = wire::CreateErrorDirect(fbb, failure.code, failure.message.c_str(), failure.element);
  return wire::finish_envelope(fbb, request_id, wire::Message::Error, msg.Union());
}

ReplyBuffer make_welcome(uint64_t request_id, const std::string& device, const ServiceLimits& l) {
  flatbuffers::FlatBufferBuilder fbb(512);
  auto limits = wire::make_limits(fbb, l);
  auto msg = wire::CreateWelcomeDirect(fbb, wire::kProtocolVersion, PATHKD_VERSION, device.c_str(),
                                       limits);
  return wire::finish_envelope(fbb, request_id, wire::Message::Welcome, msg.Union());
}

ReplyBuffer make_scene_created(uint64_t request_id, uint64_t scene, uint64_t frame,
                               const TreeStats& stats) {
  flatbuffers::FlatBufferBuilder fbb(256);
  auto s = wire::make_tree_stats(fbb, stats);
  auto msg = wire::CreateSceneCreated(fbb, scene, frame, s);
  return wire::finish_envelope(fbb, request_id, wire::Message::SceneCreated, msg.Union());
}

ReplyBuffer make_frame_built(uint64_t request_id, uint64_t scene, uint64_t frame, double build_ms,
                             double wait_ms, const TreeStats& stats) {
  flatbuffers::FlatBufferBuilder fbb(256);
  auto s = wire::make_tree_stats(fbb, stats);
  auto msg = wire::CreateFrameBuilt(fbb, scene, frame, build_ms, s, wait_ms);
  return wire::finish_envelope(fbb, request_id, wire::Message::FrameBuilt, msg.Union());
}

ReplyBuffer make_stats_reply(uint64_t request_id, const StatsSnapshot& s) {
  flatbuffers::FlatBufferBuilder fbb(512);
  auto msg = wire::make_stats_reply(fbb, s);
  return wire::finish_envelope(fbb, request_id, wire::Message::StatsReply, msg.Union());
}

ReplyBuffer make_scene_dropped(uint64_t request_id, uint64_t scene) {
  flatbuffers::FlatBufferBuilder fbb(64);
  auto msg = wire::CreateSceneDropped(fbb, scene);
  return wire::finish_envelope(fbb, request_id, wire::Message::SceneDropped, msg.Union());
}

}  // namespace pathkd::server

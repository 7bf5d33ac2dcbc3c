#include "pathkd/client/replies.hpp"

#include "pathkd/wire/envelope.hpp"

namespace pathkd::client {

const char* error_code_name(uint32_t code) {
  return wire::EnumNameErrorCode(wire::ErrorCode(code));
}

ServerError::ServerError(uint32_t code, std::string message, uint64_t request_id, int64_t element)
    : std::runtime_error(std::string(client::error_code_name(code)) + ": " + message),
      code_(code),
      server_message_(std::move(message)),
      request_id_(request_id),
      element_(element) {}

const char* ServerError::code_name() const { return client::error_code_name(code_); }

Hits::Hits(wire::MessageBuffer message) : message_(std::move(message)) {
  const wire::Hits* h = wire::GetSizePrefixedEnvelope(message_.data())->message_as_Hits();
  scene_id_ = h->scene_id();
  frame_ = h->frame();
  mode_ = wire::to_engine(h->mode());
  if (const auto* v = h->hits()) {
    // wire::Hit and pathkd::Hit share their layout (envelope.hpp asserts it).
    hits_ = {reinterpret_cast<const Hit*>(v->Data()), v->size()};
  }
  if (const auto* v = h->occluded()) occluded_ = {v->data(), v->size()};
}

void Reply::throw_if_error() const {
  if (const auto* e = std::get_if<ErrorReply>(&body)) {
    throw ServerError(e->code, e->message, request_id, e->element);
  }
}

Reply decode_reply(wire::MessageBuffer message) {
  const wire::Envelope* envelope = wire::verify_envelope(message);
  if (!envelope) throw ConnectionError("a reply failed FlatBuffers verification");
  Reply reply;
  reply.request_id = envelope->request_id();
  switch (envelope->message_type()) {
    case wire::Message::Welcome: {
      const auto* m = envelope->message_as_Welcome();
      Welcome w;
      w.protocol_version = m->protocol_version();
      if (m->server_version()) w.server_version = m->server_version()->str();
      if (m->device()) w.device = m->device()->str();
      if (const auto* l = m->limits()) {
        w.limits = {l->max_message_bytes(),         l->max_rays_per_batch(),
                    l->max_triangles_per_scene(),   l->max_meshes_per_scene(),
                    l->max_scenes_per_connection(), l->max_pipelined_requests()};
      }
      reply.body = std::move(w);
      break;
    }
    case wire::Message::SceneCreated: {
      const auto* m = envelope->message_as_SceneCreated();
      reply.body = SceneCreated{m->scene_id(), m->frame(), wire::read_tree_stats(m->stats())};
      break;
    }
    case wire::Message::FrameBuilt: {
      const auto* m = envelope->message_as_FrameBuilt();
      reply.body =
          FrameBuilt{m->scene_id(), m->frame(), m->build_ms(), wire::read_tree_stats(m->stats())};
      break;
    }
    case wire::Message::Hits:
      reply.body = Hits(std::move(message));
      break;
    case wire::Message::StatsReply: {
      const auto* m = envelope->message_as_StatsReply();
      StatsReply s;
      s.uptime_s = m->uptime_s();
      s.connections_accepted = m->connections_accepted();
      s.connections_open = m->connections_open();
      s.scenes_open = m->scenes_open();
      s.frames_built = m->frames_built();
      s.frames_over_budget = m->frames_over_budget();
      s.build_ms_p50 = m->build_ms_p50();
      s.build_ms_p99 = m->build_ms_p99();
      s.rays_traced = m->rays_traced();
      s.trace_ms_total = m->trace_ms_total();
      s.rays_per_second = m->rays_per_second();
      if (const auto* errors = m->errors()) {
        for (const wire::ErrorCount* e : *errors) s.errors[uint32_t(e->code())] = e->count();
      }
      reply.body = std::move(s);
      break;
    }
    case wire::Message::SceneDropped:
      reply.body = SceneDropped{envelope->message_as_SceneDropped()->scene_id()};
      break;
    case wire::Message::Error: {
      const auto* m = envelope->message_as_Error();
      reply.body =
          ErrorReply{uint32_t(m->code()), m->message() ? m->message()->str() : "", m->element()};
      break;
    }
    default:
      throw ConnectionError("the server sent message type " +
                            std::to_string(uint32_t(envelope->message_type())) +
                            ", which is not a reply");
  }
  return reply;
}

}  // namespace pathkd::client

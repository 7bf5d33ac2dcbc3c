#include "pathkd/client/replies.hpp"

#include "pathkd/wire/envelope.hpp"
#include "pathkd/wire/values.hpp"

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
  wait_ms_ = h->wait_ms();
  trace_ms_ = h->trace_ms();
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
      w.limits = wire::read_limits(m->limits());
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
      reply.body = FrameBuilt{m->scene_id(), m->frame(), m->build_ms(),
                              wire::read_tree_stats(m->stats()), m->wait_ms()};
      break;
    }
    case wire::Message::Hits:
      reply.body = Hits(std::move(message));
      break;
    case wire::Message::StatsReply:
      reply.body = wire::read_stats_reply(*envelope->message_as_StatsReply());
      break;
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

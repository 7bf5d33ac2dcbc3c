// libFuzzer target: bytes as a connection's input stream, through what the server
// does without a device: the frame decoder (with an admission check, as the memory
// budget sets one), the verifier, the request id of a dropped body, the wire checks
// against the limits (server/src/wire_validation.hpp) and the engine's own mesh
// validation; and the client library's decoding of the same bytes as replies.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "pathkd/client/replies.hpp"
#include "pathkd/engine.hpp"
#include "pathkd/wire/envelope.hpp"
#include "wire_validation.hpp"

namespace {

using namespace pathkd;

// Limits small enough that the fuzzer reaches them.
server::ServiceLimits fuzz_limits() {
  server::ServiceLimits limits;
  limits.max_message_bytes = 1u << 20;
  limits.max_rays_per_batch = 4096;
  limits.max_triangles_per_scene = 1u << 16;
  limits.max_meshes_per_scene = 64;
  limits.max_instances_per_scene = 8;
  return limits;
}

void request(const wire::MessageBuffer& message) {
  const wire::Envelope* envelope = wire::verify_envelope(message);
  if (!envelope) return;
  const auto limits = fuzz_limits();
  switch (envelope->message_type()) {
    case wire::Message::Hello: {
      const auto* hello = envelope->message_as_Hello();
      if (hello->client_name()) (void)hello->client_name()->str();
      if (hello->auth_token()) (void)hello->auth_token()->str();
      break;
    }
    case wire::Message::CreateScene: {
      std::vector<MeshView> meshes;
      if (server::mesh_views(*envelope->message_as_CreateScene(), limits, meshes)) break;
      for (uint32_t m = 0; m < meshes.size(); ++m) {
        try {
          validate_mesh(meshes[m], m);
        } catch (const Error&) {
        }
      }
      break;
    }
    case wire::Message::UpdateFrame: {
      // A scene of three meshes of 3, 4 and 8 vertices.
      const uint32_t counts[] = {3, 4, 8};
      (void)server::check_update(*envelope->message_as_UpdateFrame(), counts);
      // And a two-level scene: deforming, rigid, static, and a rigid instance of mesh 1
      // (mesh 1 and 3 are traced in their own space).
      const server::MeshRules rules[] = {{3, Motion::kDeforming, kNotInstance, false},
                                         {4, Motion::kRigid, kNotInstance, true},
                                         {8, Motion::kStatic, kNotInstance, false},
                                         {0, Motion::kRigid, 1, true}};
      (void)server::check_update(*envelope->message_as_UpdateFrame(), rules);
      break;
    }
    case wire::Message::TraceRays: {
      const auto* trace = envelope->message_as_TraceRays();
      if (server::check_ray_count(*trace, limits)) break;
      const auto floats = server::as_span(trace->rays());
      (void)server::check_rays(std::span<const Ray>(reinterpret_cast<const Ray*>(floats.data()),
                                                    floats.size() / wire::kFloatsPerRay));
      break;
    }
    default:
      break;
  }
}

void reply(wire::MessageBuffer message) {
  try {
    const client::Reply r = client::decode_reply(std::move(message));
    if (const auto* hits = std::get_if<client::Hits>(&r.body)) {
      for (const Hit& h : hits->hits()) (void)h.t;
      for (uint8_t o : hits->occluded()) (void)o;
    }
  } catch (const client::ConnectionError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The first byte sizes the chunks the stream arrives in.
  if (size == 0) return 0;
  const size_t chunk = 1 + data[0] % 64;
  std::span<const uint8_t> stream(data + 1, size - 1);
  wire::FrameDecoder decoder(fuzz_limits().max_message_bytes);
  decoder.set_admission([](uint32_t length) { return length <= 64 * 1024; });
  while (!stream.empty()) {
    const std::span<uint8_t> dst = decoder.next_buffer();
    if (dst.empty()) break;  // a refused prefix: the server closes here
    const size_t n = std::min({dst.size(), stream.size(), chunk});
    std::copy_n(stream.data(), n, dst.data());
    stream = stream.subspan(n);
    switch (decoder.commit(n)) {
      case wire::FrameDecoder::Status::kMessage: {
        wire::MessageBuffer message = decoder.take_message();
        request(message);
        reply(std::move(message));
        break;
      }
      case wire::FrameDecoder::Status::kSkipped:
        (void)wire::peek_request_id(decoder.skipped_head());
        break;
      case wire::FrameDecoder::Status::kBadPrefix:
      case wire::FrameDecoder::Status::kNeedMore:
        break;
    }
  }
  return 0;
}

#include "pathkd/client/requests.hpp"

#include <cstring>

#include "pathkd/wire/buffer_pool.hpp"
#include "pathkd/wire/envelope.hpp"

namespace pathkd::client {

namespace {

flatbuffers::Offset<flatbuffers::Vector<float>> floats(flatbuffers::FlatBufferBuilder& fbb,
                                                       std::span<const float> v) {
  return fbb.CreateVector(v.data(), v.size());
}

}  // namespace

RequestBuffer encode_hello(uint64_t request_id, std::string_view client_name,
                           std::string_view auth_token, uint32_t protocol_version) {
  flatbuffers::FlatBufferBuilder fbb(128 + client_name.size() + auth_token.size());
  auto name = fbb.CreateString(client_name.data(), client_name.size());
  flatbuffers::Offset<flatbuffers::String> token;
  if (!auth_token.empty()) token = fbb.CreateString(auth_token.data(), auth_token.size());
  auto msg = wire::CreateHello(fbb, protocol_version, name, token);
  return wire::finish_envelope(fbb, request_id, wire::Message::Hello, msg.Union());
}

RequestBuffer encode_create_scene(uint64_t request_id, std::span<const MeshData> meshes,
                                  uint64_t first_frame, const SceneOptions& options) {
  size_t bytes = 256;
  for (const auto& m : meshes) bytes += 4 * (m.indices.size() + m.positions.size()) + 128;
  // Large requests reuse mapped pages (BufferPool).
  flatbuffers::FlatBufferBuilder fbb(bytes, &wire::PoolAllocator::instance());
  std::vector<flatbuffers::Offset<wire::Mesh>> list;
  list.reserve(meshes.size());
  for (const auto& m : meshes) {
    auto indices = fbb.CreateVector(m.indices);
    auto positions = fbb.CreateVector(m.positions);
    flatbuffers::Offset<flatbuffers::Vector<float>> transform;
    if (m.transform != kIdentityTransform) transform = floats(fbb, m.transform);
    list.push_back(wire::CreateMesh(fbb, indices, positions, transform, wire::to_wire(m.motion),
                                    m.instance_of));
  }
  auto msg = wire::CreateCreateScene(fbb, fbb.CreateVector(list), first_frame,
                                     wire::Structure(options.structure), options.refit);
  return wire::finish_envelope(fbb, request_id, wire::Message::CreateScene, msg.Union());
}

RequestBuffer encode_update_frame(uint64_t request_id, uint64_t scene, uint64_t frame,
                                  const FrameUpdate& update) {
  size_t bytes = 256 + 64 * update.transforms.size();
  for (const auto& p : update.positions) bytes += 4 * p.positions.size() + 64;
  // Large requests reuse mapped pages (BufferPool).
  flatbuffers::FlatBufferBuilder fbb(bytes, &wire::PoolAllocator::instance());
  std::vector<flatbuffers::Offset<wire::MeshPositions>> positions;
  for (const auto& p : update.positions) {
    positions.push_back(wire::CreateMeshPositions(fbb, p.mesh, floats(fbb, p.positions)));
  }
  std::vector<flatbuffers::Offset<wire::MeshTransform>> transforms;
  for (const auto& t : update.transforms) {
    transforms.push_back(wire::CreateMeshTransform(fbb, t.mesh, floats(fbb, t.transform)));
  }
  auto msg = wire::CreateUpdateFrame(fbb, scene, frame,
                                     positions.empty() ? 0 : fbb.CreateVector(positions),
                                     transforms.empty() ? 0 : fbb.CreateVector(transforms));
  return wire::finish_envelope(fbb, request_id, wire::Message::UpdateFrame, msg.Union());
}

GatheredTrace encode_trace_gathered(uint64_t request_id, uint64_t scene, std::span<const Ray> rays,
                                    TraceMode mode, uint64_t min_frame) {
  // Room for everything up front: the builder never reallocates, so the
  // reserved ray array stays where `out` says.
  flatbuffers::FlatBufferBuilder fbb(rays.size_bytes() + 512, &wire::PoolAllocator::instance());
  float* out = nullptr;
  auto values = fbb.CreateUninitializedVector<float>(rays.size() * wire::kFloatsPerRay, &out);
  auto msg = wire::CreateTraceRays(fbb, scene, values, wire::to_wire(mode), min_frame);
  GatheredTrace result;
  result.buffer = wire::finish_envelope(fbb, request_id, wire::Message::TraceRays, msg.Union());
  result.rays_offset = size_t(reinterpret_cast<uint8_t*>(out) - result.buffer.data());
  return result;
}

RequestBuffer encode_trace(uint64_t request_id, uint64_t scene, std::span<const Ray> rays,
                           TraceMode mode, uint64_t min_frame) {
  GatheredTrace trace = encode_trace_gathered(request_id, scene, rays, mode, min_frame);
  // Ray is exactly 8 floats (envelope.hpp): one copy into the message.
  if (!rays.empty()) {
    std::memcpy(trace.buffer.data() + trace.rays_offset, rays.data(), rays.size_bytes());
  }
  return std::move(trace.buffer);
}

RequestBuffer encode_stats(uint64_t request_id) {
  flatbuffers::FlatBufferBuilder fbb(64);
  return wire::finish_envelope(fbb, request_id, wire::Message::Stats,
                               wire::CreateStats(fbb).Union());
}

RequestBuffer encode_drop_scene(uint64_t request_id, uint64_t scene) {
  flatbuffers::FlatBufferBuilder fbb(64);
  auto msg = wire::CreateDropScene(fbb, scene);
  return wire::finish_envelope(fbb, request_id, wire::Message::DropScene, msg.Union());
}

}  // namespace pathkd::client

// Encoders of the client's requests. Each returns the finished size-prefixed
// buffer, exactly the bytes to write to the socket.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <flatbuffers/flatbuffers.h>

#include "pathkd/types.hpp"
#include "pathkd/wire/framing.hpp"

namespace pathkd::client {

using RequestBuffer = flatbuffers::DetachedBuffer;

/// New positions of one mesh: 3 floats per vertex, the mesh's vertex count. Only a
/// deforming mesh that is not an instance takes them.
struct MeshPositions {
  uint32_t mesh = 0;
  std::span<const float> positions;
};

/// New transform of one (rigidly moving) mesh: a deforming or rigid mesh, or an instance
/// that is not static.
struct MeshTransform {
  uint32_t mesh = 0;
  Transform transform = kIdentityTransform;
};

/// What changed in a frame; meshes not named keep their positions and transform.
struct FrameUpdate {
  std::vector<MeshPositions> positions;
  std::vector<MeshTransform> transforms;
};

/// Hello; protocol_version other than 1 only to test the server's refusal.
RequestBuffer encode_hello(uint64_t request_id, std::string_view client_name,
                           std::string_view auth_token = {},
                           uint32_t protocol_version = wire::kProtocolVersion);
/// How a scene builds its frames (CreateScene.structure, CreateScene.refit).
struct SceneOptions {
  Structure structure = Structure::kKd;
  bool refit = false;  ///< BVH only: refit the previous frame's boxes instead of rebuilding
};

/// CreateScene; a mesh's transform is sent unless it is the identity, its motion and
/// instance_of as they are (MeshData's defaults are the wire's: a deforming mesh, no
/// instance). An instance leaves positions and indices empty.
RequestBuffer encode_create_scene(uint64_t request_id, std::span<const MeshData> meshes,
                                  uint64_t first_frame = 0, const SceneOptions& options = {});
/// UpdateFrame for frame number `frame`.
RequestBuffer encode_update_frame(uint64_t request_id, uint64_t scene, uint64_t frame,
                                  const FrameUpdate& update);
/// min_frame: trace that frame or a later one (0: the latest built).
RequestBuffer encode_trace(uint64_t request_id, uint64_t scene, std::span<const Ray> rays,
                           TraceMode mode = TraceMode::kClosest, uint64_t min_frame = 0);
/// A TraceRays request whose ray array is left unwritten: the caller sends
/// buffer[0, rays_offset), then the rays from its own memory, then
/// buffer[rays_offset + rays.size_bytes(), size). Saves copying a
/// million-ray batch into the message.
struct GatheredTrace {
  RequestBuffer buffer;
  size_t rays_offset = 0;
};
GatheredTrace encode_trace_gathered(uint64_t request_id, uint64_t scene, std::span<const Ray> rays,
                                    TraceMode mode = TraceMode::kClosest, uint64_t min_frame = 0);
/// Stats.
RequestBuffer encode_stats(uint64_t request_id);
/// DropScene.
RequestBuffer encode_drop_scene(uint64_t request_id, uint64_t scene);

}  // namespace pathkd::client

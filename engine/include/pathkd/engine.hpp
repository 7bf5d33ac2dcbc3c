// pathkd engine: public API.
//
// A scene of triangle meshes whose kd-tree is rebuilt from scratch on an OpenCL
// device every frame, following "Path Compression Based Construction of
// Acceleration Structures for Real-Time Ray Tracing: A Case Study on Kd-Tree"
// (../shared/paper/path-compression-kdtree.txt). This header includes no OpenCL,
// Asio or FlatBuffers: callers see plain C++ types only.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "pathkd/types.hpp"

namespace pathkd {

/// An OpenCL device as the engine sees it.
struct DeviceInfo {
  std::string platform;
  std::string name;
  bool is_gpu = false;
  /// Double precision (cl_khr_fp64): hit distances are then computed in double (see README,
  /// "Traversal and robustness").
  bool has_fp64 = false;
  /// CL_DEVICE_GLOBAL_MEM_SIZE: the device memory scenes are built in.
  uint64_t global_mem_bytes = 0;
};

/// Which device to use. Empty selects $PATHKD_DEVICE, or else the first GPU,
/// or else the first CPU device. Accepted forms: "gpu", "cpu", "P:D"
/// (platform and device numbers), or a substring of the device name.
struct EngineOptions {
  std::string device;
};

namespace detail {
struct Inspect;      // read access to a frame's device buffers (engine/inspect)
struct FrameAccess;  // the engine's own parts make and read frames (engine/src)
class TwoLevelScene;
}  // namespace detail

/// One OpenCL context, device and set of compiled programs. Programs are built
/// once, when the engine is made. Thread-safe.
class Engine {
 public:
  explicit Engine(const EngineOptions& options = {});
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  /// Every OpenCL device on every platform, in platform order.
  static std::vector<DeviceInfo> list_devices();
  /// The device this engine runs on.
  const DeviceInfo& device() const;

  struct Impl;

 private:
  friend class Scene;
  std::unique_ptr<Impl> impl_;
};

/// A built, immutable frame: its tree and its triangles on the device. Tracing
/// is thread-safe and unaffected by later builds of the scene.
class Frame {
 public:
  ~Frame();
  /// Figures of this frame's build.
  const TreeStats& stats() const;
  /// Milliseconds of each build stage, in order ("bounds", "morton", "sort", ...). Empty
  /// unless the environment has PATHKD_PROFILE=1, which also makes every stage wait for the
  /// device (slower builds, honest per-stage times).
  const std::vector<std::pair<std::string, double>>& stage_ms() const;
  /// Traces rays; hits.size() must equal rays.size().
  void trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) const;
  /// Traces rays and returns one hit per ray.
  std::vector<Hit> trace(std::span<const Ray> rays, TraceMode mode) const;
  /// Occlusion: occluded[i] = 1 when ray i hits anything in its window, else 0.
  /// occluded.size() must equal rays.size().
  void occluded(std::span<const Ray> rays, std::span<uint8_t> occluded) const;

  struct Impl;

 private:
  friend class Scene;
  friend struct detail::Inspect;
  friend struct detail::FrameAccess;
  explicit Frame(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// A scene: meshes whose topology is fixed and whose positions and transforms
/// change per frame. Validation happens in the constructor and the setters,
/// before any device work; a refused update leaves the scene as it was.
/// One thread at a time may call a Scene's methods.
class Scene {
 public:
  /// Validates and uploads the meshes; the views need to live only for the call.
  Scene(Engine& engine, std::span<const MeshView> meshes, const BuildConfig& config = {});
  Scene(Engine& engine, const std::vector<MeshData>& meshes, const BuildConfig& config = {});
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  uint32_t mesh_count() const;
  uint32_t triangle_count() const;
  /// Vertex count of mesh `mesh` (0 for an instance: it has no positions of its own).
  uint32_t vertex_count(uint32_t mesh) const;
  /// How mesh `mesh` may change (MeshView::motion).
  Motion motion(uint32_t mesh) const;
  /// The mesh whose geometry mesh `mesh` reuses, or kNotInstance.
  int32_t instance_of(uint32_t mesh) const;
  /// Instances in the scene (meshes with instance_of >= 0).
  uint32_t instance_count() const;
  /// Replaces mesh `mesh`'s positions (3 floats per vertex, count unchanged). Refused
  /// (InvalidArgument naming the mesh) for a rigid, static or instance mesh.
  void set_positions(uint32_t mesh, std::span<const float> positions);
  /// Replaces mesh `mesh`'s transform. Refused (InvalidArgument naming the mesh) for a
  /// static mesh.
  void set_transform(uint32_t mesh, const Transform& transform);
  /// Builds the frame's structure on the device for the current positions. A scene of
  /// deforming meshes only rebuilds one tree over all of them from scratch; a two-level scene
  /// (any rigid, static or instance mesh) rebuilds only what changed and a top level over its
  /// instances (README, "Two-level scenes").
  std::shared_ptr<const Frame> build();

  struct Impl;

 private:
  friend struct detail::Inspect;
  std::unique_ptr<Impl> impl_;                      // one tree over every mesh, or
  std::unique_ptr<detail::TwoLevelScene> layered_;  // a two-level scene
};

/// Checks one mesh as a Scene would; throws Error naming the first bad element.
/// `mesh` is the mesh's index, used in messages.
void validate_mesh(const MeshView& mesh, uint32_t mesh_index);

/// Whether a (finite) transform maps space onto a plane: one a two-level scene refuses for a
/// mesh traced in its own space (rigid, instanced or an instance), as rays cannot be carried
/// there. Invertible transforms, and those collapsing a mesh to a line or a point (never hit),
/// pass. Lets a caller refuse a whole update before applying any of it.
bool transform_flattens(const Transform& transform);

}  // namespace pathkd

// pathkd engine: public API.
//
// A scene of triangle meshes whose kd-tree is rebuilt from scratch on an OpenCL
// device every frame, following "Path Compression Based Construction of
// Acceleration Structures for Real-Time Ray Tracing: A Case Study on Kd-Tree"
// (../shared/paper/path-compression-kdtree.txt). This header includes no OpenCL,
// Asio or FlatBuffers: callers see plain C++ types only.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace pathkd {

/// Error categories, stable numbers (the server puts them on the wire).
enum class ErrorCode : uint32_t {
  kInvalidArgument = 1,  ///< malformed input: NaN/Inf, index out of range, count mismatch
  kLimitExceeded = 2,    ///< a documented size limit was exceeded
  kDeviceError = 3,      ///< an OpenCL call or a program build failed
  kNotFound = 4,         ///< no OpenCL device matched the request
  kIoError = 5,          ///< a file could not be read or written
  kParseError = 6,       ///< a file was read but its contents are malformed
};

/// Name of an error code, e.g. "invalid_argument".
const char* error_code_name(ErrorCode code);

/// The one exception type of the engine: a code, a message naming the offending
/// element, and that element's index where one applies (-1 otherwise).
class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message, int64_t element = -1)
      : std::runtime_error(message), code_(code), element_(element) {}
  ErrorCode code() const { return code_; }
  int64_t element() const { return element_; }

 private:
  ErrorCode code_;
  int64_t element_;
};

/// Triangles per scene, all meshes together. Bounded because a sorted key packs
/// the Morton code and the triangle's id into 64 bits (see README, "The grid").
inline constexpr uint32_t kMaxTriangles = 1u << 25;
/// Vertices per mesh.
inline constexpr uint32_t kMaxVertices = 1u << 26;
/// Largest accepted coordinate magnitude. The watertight test multiplies two
/// coordinates, which stays finite in float32 up to about 1e19.
inline constexpr float kMaxCoordinate = 1e18f;
/// Marks "no triangle" in a Hit.
inline constexpr uint32_t kInvalidId = 0xFFFFFFFFu;

/// Row-major 3x4 affine transform: p' = M[:, 0:3] * p + M[:, 3].
using Transform = std::array<float, 12>;
/// The identity transform.
inline constexpr Transform kIdentityTransform = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};

/// A ray: origin, tmin, direction, tmax. Exactly the 32-byte record of the
/// pathkd-trace RAYS file. Hits are accepted for tmin <= t <= tmax; the
/// direction need not be normalized (t is in units of the direction's length).
/// Rays are not refused: one with a NaN component, a zero direction or an
/// empty window (tmin > tmax, or NaN bounds) misses everything.
struct Ray {
  float org[3];
  float tmin;
  float dir[3];
  float tmax;
};
static_assert(sizeof(Ray) == 32);

/// A hit. On a miss: t = +inf, prim = mesh = kInvalidId. In any-hit mode only
/// prim and mesh are meaningful (prim is some hit triangle).
struct Hit {
  float t;        ///< distance along the ray, in units of |dir|
  uint32_t prim;  ///< triangle index within its mesh
  float u;        ///< barycentric weight of the triangle's second vertex
  float v;        ///< barycentric weight of the triangle's third vertex
  uint32_t mesh;  ///< index of the mesh within the scene
};

/// Closest hit or any hit (occlusion).
enum class TraceMode { kClosest, kAny };

/// One mesh: float32 xyz positions, uint32 triangle indices (3 per triangle),
/// and a transform the device applies to the positions before each build.
struct MeshData {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
  Transform transform = kIdentityTransform;
};

/// Knobs of the build pipeline. Defaults are what the README recommends.
struct BuildConfig {
  /// Morton code bits at most; fewer are used when the triangle id needs them
  /// (codes and ids share a 64-bit key) or an axis is flat or float-limited.
  uint32_t max_code_bits = 63;
  /// A triangle whose surface overlaps more leaves than this is not copied into
  /// them but kept on a short list tested by every ray (bounds references).
  uint32_t max_leaves_per_triangle = 16;
  /// A subtree holding at most this many triangles (by centroid) becomes one
  /// leaf. Runs of equal codes larger than this stay one leaf regardless.
  uint32_t max_leaf_size = 8;
  /// Radix sort digit width in bits (8 or 11 are sensible).
  uint32_t radix_bits = 8;
  /// Keep the sorted Morton keys in the Frame so download() returns them (tests).
  bool keep_keys = false;
};

/// Figures of one built frame.
struct TreeStats {
  uint32_t triangles = 0;
  uint32_t nodes = 0;                 ///< internal (split) nodes in the tree
  uint32_t leaves = 0;                ///< leaves in the tree
  uint32_t max_depth = 0;             ///< internal nodes on the longest root-to-leaf path
  uint64_t references = 0;            ///< leaf references, all leaves together
  uint32_t oversized = 0;             ///< triangles on the always-tested list
  uint32_t code_bits[3] = {0, 0, 0};  ///< Morton bits given to x, y, z
  uint64_t tree_bytes = 0;            ///< nodes + leaf table + references
  uint64_t triangle_bytes = 0;        ///< the Morton-ordered triangle copy traced against
  uint64_t peak_build_bytes = 0;      ///< device memory held at the peak of a build
  double build_ms = 0;                ///< wall time of the build, host-observed
  double refs_per_triangle() const {
    return triangles ? double(references + oversized) / triangles : 0.0;
  }
};

/// An OpenCL device as the engine sees it.
struct DeviceInfo {
  std::string platform;
  std::string name;
  bool is_gpu = false;
};

/// Which device to use. Empty selects $PATHKD_DEVICE, or else the first GPU,
/// or else the first CPU device. Accepted forms: "gpu", "cpu", "P:D"
/// (platform and device numbers), or a substring of the device name.
struct EngineOptions {
  std::string device;
};

/// The host-side copy of a built tree, for tests and tools (see tree_view.hpp).
struct HostTree;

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
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// A built, immutable frame: its tree and its triangles on the device. Tracing
/// is thread-safe and unaffected by later builds of the scene.
class Frame {
 public:
  ~Frame();
  /// Figures of this frame's build.
  const TreeStats& stats() const;
  /// Traces rays; hits.size() must equal rays.size().
  void trace(std::span<const Ray> rays, TraceMode mode, std::span<Hit> hits) const;
  /// Traces rays and returns one hit per ray.
  std::vector<Hit> trace(std::span<const Ray> rays, TraceMode mode) const;
  /// Copies the tree back to the host (tests and tools).
  HostTree download() const;

  struct Impl;
  explicit Frame(std::unique_ptr<Impl> impl);

 private:
  std::unique_ptr<Impl> impl_;
};

/// A scene: meshes whose topology is fixed and whose positions and transforms
/// change per frame. Validation happens in the constructor and the setters,
/// before any device work; a refused update leaves the scene as it was.
/// One thread at a time may call a Scene's methods.
class Scene {
 public:
  Scene(Engine& engine, std::vector<MeshData> meshes, const BuildConfig& config = {});
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  uint32_t mesh_count() const;
  uint32_t triangle_count() const;
  /// Vertex count of mesh `mesh`.
  uint32_t vertex_count(uint32_t mesh) const;
  /// Replaces mesh `mesh`'s positions (3 floats per vertex, count unchanged).
  void set_positions(uint32_t mesh, std::span<const float> positions);
  /// Replaces mesh `mesh`'s transform.
  void set_transform(uint32_t mesh, const Transform& transform);
  /// Builds the kd-tree from scratch on the device for the current positions.
  std::shared_ptr<const Frame> build();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Checks one mesh as a Scene would; throws Error naming the first bad element.
/// `mesh` is the mesh's index, used in messages.
void validate_mesh(const MeshData& mesh, uint32_t mesh_index);

}  // namespace pathkd

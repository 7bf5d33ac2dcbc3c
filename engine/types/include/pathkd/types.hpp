// pathkd's value types: rays, hits, meshes, build knobs, tree figures and the
// error type. Plain C++ with no dependency, shared by the engine, the wire
// conversions, the mesh readers, the animation library and the benchmark.
#pragma once

#include <array>
#include <cstdint>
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
constexpr const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kLimitExceeded:
      return "limit_exceeded";
    case ErrorCode::kDeviceError:
      return "device_error";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kIoError:
      return "io_error";
    case ErrorCode::kParseError:
      return "parse_error";
  }
  return "unknown";
}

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

/// How a mesh may change after its scene is made (two-level scenes, see the engine's README).
enum class Motion : uint8_t {
  kDeforming = 0,  ///< positions and transform may change every frame (the default)
  kRigid = 1,      ///< positions fixed at creation; the transform may change
  kStatic = 2,     ///< neither changes
};

/// Name of a motion: "deforming", "rigid" or "static".
constexpr const char* motion_name(Motion m) {
  return m == Motion::kRigid ? "rigid" : (m == Motion::kStatic ? "static" : "deforming");
}

/// Marks a mesh that is not an instance (MeshData::instance_of).
inline constexpr int32_t kNotInstance = -1;

/// One mesh: float32 xyz positions, uint32 triangle indices (3 per triangle),
/// and a transform the device applies to the positions before each build.
/// An instance (instance_of >= 0) names an earlier mesh of the same scene whose
/// geometry it reuses: it has no positions or indices of its own, only its
/// transform and motion, and hits on it name the instance's own mesh index.
struct MeshData {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
  Transform transform = kIdentityTransform;
  Motion motion = Motion::kDeforming;
  int32_t instance_of = kNotInstance;
};

/// A mesh by reference: the same fields as MeshData over memory the caller
/// keeps alive for the call (a wire buffer, a mapped file).
struct MeshView {
  std::span<const float> positions;
  std::span<const uint32_t> indices;
  Transform transform = kIdentityTransform;
  Motion motion = Motion::kDeforming;
  int32_t instance_of = kNotInstance;
  MeshView() = default;
  MeshView(std::span<const float> p, std::span<const uint32_t> i,
           const Transform& t = kIdentityTransform, Motion m = Motion::kDeforming,
           int32_t instance = kNotInstance)
      : positions(p), indices(i), transform(t), motion(m), instance_of(instance) {}
  MeshView(const MeshData& m)  // NOLINT(google-explicit-constructor): a view of its fields
      : positions(m.positions),
        indices(m.indices),
        transform(m.transform),
        motion(m.motion),
        instance_of(m.instance_of) {}
};

/// Instances per scene (meshes with instance_of >= 0), bounded like the mesh count.
inline constexpr uint32_t kMaxInstances = 65536;

/// Knobs of the build pipeline. Defaults are what the README recommends.
/// The order a batch's rays are traced in (their hits always come back in the batch's order).
enum class RayOrder : uint8_t {
  kAuto = 0,     ///< sorted when the batch is large and its neighbouring rays point apart
  kAsGiven = 1,  ///< the caller's order
  kSorted = 2,   ///< by direction octant, then by the Morton code of the origin
};

/// The acceleration structure a scene builds. Both come from the same Morton
/// keys, sort and path-compressed radix tree (the paper's construction).
enum class Structure : uint8_t {
  kKd = 0,   ///< the paper's kd-tree: split planes, straddling triangles referenced
  kBvh = 1,  ///< a 4-wide BVH: each triangle in one leaf, boxes bottom up
};

/// Name of a structure: "kd" or "bvh".
constexpr const char* structure_name(Structure s) { return s == Structure::kBvh ? "bvh" : "kd"; }

struct BuildConfig {
  /// Which structure to build.
  Structure structure = Structure::kKd;
  /// BVH only: when a frame's topology is unchanged (always, in a Scene), recompute the
  /// previous frame's boxes from the new positions instead of rebuilding. A full rebuild
  /// still happens every refit_max_frames frames, or when the boxes' summed surface area has
  /// grown by more than refit_max_area_growth times since the last rebuild.
  bool refit = false;
  /// Refits in a row before a full rebuild.
  uint32_t refit_max_frames = 16;
  /// Growth of the summed box surface area over the last rebuild's that forces a rebuild.
  float refit_max_area_growth = 1.5f;
  /// Morton code bits at most; fewer are used when the triangle id needs them
  /// (codes and ids share a 64-bit key) or an axis is flat or float-limited.
  uint32_t max_code_bits = 63;
  /// A triangle whose surface overlaps more leaves than this is not copied into
  /// them but kept on a short list tested by every ray (bounds references).
  uint32_t max_leaves_per_triangle = 16;  // kd only
  /// A subtree holding at most this many triangles (by centroid) becomes one
  /// leaf. Runs of equal codes larger than this stay one leaf regardless.
  /// 0: the structure's default (leaf_size_of).
  uint32_t max_leaf_size = 0;
  /// Radix sort digit width in bits (8 or 11 are sensible).
  uint32_t radix_bits = 8;
  /// Consecutive rays of a batch one work-item traces together as a packet, one per
  /// lane of the device's vectors (1, 8 or 16). Closest hits and occlusion are the
  /// same at every width, and so are a kd-tree's any hits (a BVH packet may report
  /// another triangle of the same ray); a packet whose rays point into different
  /// octants, or with a zero direction component, is traced one ray at a time.
  /// 8 was fastest on the 2-core AVX-512 machine (engine/README).
  uint32_t rays_per_work_item = 8;
  /// The order rays are traced in. Sorting an incoherent batch (bounce or shadow rays from
  /// random surface points) by octant and origin lets neighbouring rays share the nodes and
  /// triangles in cache; results are the same (as for packets: an any-hit may name another
  /// triangle of the same ray with the BVH). kAuto sorts batches of at least 4,096 rays whose
  /// sampled neighbours mostly point more than about 18 degrees apart, and traces them one ray
  /// per work-item (their packets would diverge).
  RayOrder ray_order = RayOrder::kAuto;
};

/// The leaf size a build uses: config.max_leaf_size, or the structure's default when it is
/// 0. kd: 16, as a kd leaf of 16 has about a fifth fewer references than one of 8 (the
/// dragon: 2.12 against 2.61 per triangle, BrainStem 2.69 against 3.28), which makes the
/// build about a fifth faster with no measurable loss in trace time. BVH: 8, as a BVH
/// leaf of 16 traced incoherent rays about a fifth slower and built no faster (the dragon,
/// engine/README).
inline uint32_t leaf_size_of(const BuildConfig& config) {
  if (config.max_leaf_size != 0) return config.max_leaf_size;
  return config.structure == Structure::kKd ? 16u : 8u;
}

/// Figures of one built frame.
struct TreeStats {
  uint32_t triangles = 0;
  uint32_t nodes = 0;                    ///< internal (split) nodes in the tree
  uint32_t leaves = 0;                   ///< leaves in the tree
  uint32_t max_depth = 0;                ///< internal nodes on the longest root-to-leaf path
  uint64_t references = 0;               ///< leaf references, all leaves together
  uint32_t oversized = 0;                ///< triangles on the always-tested list
  uint32_t code_bits[3] = {0, 0, 0};     ///< Morton bits given to x, y, z
  uint64_t tree_bytes = 0;               ///< nodes + leaf table + references
  uint64_t triangle_bytes = 0;           ///< the Morton-ordered triangle copy traced against
  uint64_t peak_build_bytes = 0;         ///< device memory held at the peak of a build
  double build_ms = 0;                   ///< wall time of the build, host-observed
  Structure structure = Structure::kKd;  ///< what was built
  bool refitted = false;  ///< BVH: boxes refitted from the previous frame, not rebuilt
  /// Triangles whose structure this frame rebuilt or refitted: all of them in a scene of
  /// deforming meshes only; in a two-level scene only the deforming ones that changed.
  uint32_t rebuilt_triangles = 0;
  uint32_t instances = 0;  ///< two-level scenes: meshes traced through the top level
  double refs_per_triangle() const {
    return triangles ? double(references + oversized) / triangles : 0.0;
  }
};

}  // namespace pathkd

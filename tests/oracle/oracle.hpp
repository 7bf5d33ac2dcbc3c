// The double-precision brute-force ray oracle: the one judge of the engine tests,
// pathkd-trace's tests and the benchmark (pathkd_oracle; it lives under tests/
// because it is test code, and bench/ links it so that the benchmark's accuracy
// figures come from the same judge).
//
// Every ray is tested against every triangle with one algorithm, Woop, Benthin
// and Wald's watertight test in double (watertight.hpp). Oracle classifies each
// (ray, triangle) pair as a definite hit, a definite miss, or ambiguous: the ray
// passes within a small margin of the triangle's boundary (an edge, the
// tmin/tmax window, or the triangle's plane when the ray is parallel to it, or
// the triangle is degenerate). Ambiguous pairs are where a float engine may
// legitimately decide either way; nothing else is excused. closest_hits is the
// same test without margins, fast enough for a million-triangle benchmark scene.
//
// The contract the engine promises (the closest hit equals the brute-force one:
// the same triangle, or one at the same distance within a stated tolerance; any
// hit agrees on hit or miss), with the tolerances of `Tolerance`:
// - closest hit: an engine hit X at t must be a real hit (X is a definite or
//   ambiguous hit, the point org + t*dir lies on X, tmin <= t <= tmax), and no
//   definite hit may lie closer than t - tol_t. This accepts exactly "the same
//   triangle as the oracle's, or one at the same distance within tol_t".
//   An engine miss is correct iff the oracle has no definite hit.
// - any hit: an engine hit must name a definite or ambiguous hit; a miss is
//   correct iff the oracle has no definite hit.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "pathkd/types.hpp"

namespace pathkd::test {

/// A double-precision 3-vector.
struct V3 {
  double x = 0, y = 0, z = 0;
  double operator[](int a) const { return a == 0 ? x : a == 1 ? y : z; }
  double& operator[](int a) { return a == 0 ? x : a == 1 ? y : z; }
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(V3 a) { return std::sqrt(dot(a, a)); }

/// An axis-aligned box in double; empty when lo > hi.
struct Box {
  V3 lo{INFINITY, INFINITY, INFINITY};
  V3 hi{-INFINITY, -INFINITY, -INFINITY};
  void grow(V3 p);
  bool empty() const { return lo.x > hi.x; }
  double diagonal() const { return empty() ? 0.0 : length(hi - lo); }
};

/// Triangle vertices in double.
using Tri = std::array<V3, 3>;

/// A scene as the oracle sees it: world-space triangles (transforms applied in
/// double) by global id, and the global id -> (mesh, prim) map.
struct OracleScene {
  std::vector<Tri> tris;
  std::vector<uint32_t> mesh_of;      ///< global id -> mesh index
  std::vector<uint32_t> prim_of;      ///< global id -> triangle index within its mesh
  std::vector<uint32_t> mesh_offset;  ///< first global id of each mesh, plus the total
  /// Per triangle: magnitude of the transform's terms (|M||p| + |t|) when its mesh has a
  /// non-identity transform, else 0; a float transform errs by about 1e-7 of this.
  std::vector<double> transform_magnitude;
  Box bounds;  ///< bounds of all vertices
  /// Global id of (mesh, prim), or kInvalidId when out of range.
  uint32_t global_id(uint32_t mesh, uint32_t prim) const;
};

/// Applies each mesh's transform in double: p' = M[:, 0:3] * p + M[:, 3].
OracleScene make_oracle_scene(std::span<const MeshData> meshes);
/// Applies a transform to one float point in double.
V3 apply_transform(const Transform& m, const float* p);

/// Tolerances of the contract, all relative to the scene's size.
struct Tolerance {
  /// Closest-hit distance tolerance, times the scene diagonal (scaled with the scene, never
  /// absolute).
  double t_rel = 1e-5;
  /// Edge margin in barycentric units: a ray this close to an edge may hit or miss.
  double bary_margin = 1e-5;
  /// Float-level spatial margin: times (distance from the ray origin to the triangle + the
  /// triangle's size + its transform magnitude). Edges, planes and t windows closer than this
  /// are ambiguous: a float engine works relative to the ray origin (Woop et al. 2013).
  double float_rel = 1e-6;
  /// Rays whose |cos| to a triangle's normal is below this are treated as parallel to it.
  double parallel_cos = 1e-6;
};

/// What the oracle says about one (ray, triangle) pair.
enum class PairStatus : uint8_t { kMiss, kHit, kAmbiguous };

/// The oracle's view of one (ray, triangle) pair.
struct PairResult {
  PairStatus status = PairStatus::kMiss;
  double t = INFINITY;    ///< plane intersection distance (meaningful unless parallel)
  double u = 0, v = 0;    ///< barycentric weights of vertices 1 and 2
  double t_unc = 0;       ///< uncertainty of t from float-level geometry error (grazing rays)
  bool parallel = false;  ///< ray parallel to the triangle, or the triangle degenerate
};

/// The oracle's closest-hit answer for a ray.
struct OracleHit {
  uint32_t tri = kInvalidId;  ///< closest definite hit (global id), kInvalidId if none
  double t = INFINITY;
  double u = 0, v = 0;
  uint32_t ambiguous = 0;  ///< number of ambiguous pairs
  bool hit() const { return tri != kInvalidId; }
};

/// Outcome of comparing the engine's hits with the oracle.
struct Comparison {
  uint64_t rays = 0;
  uint64_t oracle_hits = 0;  ///< rays with a definite oracle hit
  uint64_t engine_hits = 0;
  uint64_t excused = 0;  ///< engine and oracle differ, excused by an ambiguous pair
  uint64_t failures = 0;
  std::vector<std::string> reports;  ///< the first failures, each with its ray index
  /// One line: counts.
  std::string summary() const;
};

/// The brute-force oracle over one scene.
class Oracle {
 public:
  explicit Oracle(OracleScene scene, Tolerance tolerance = {});

  const OracleScene& scene() const { return scene_; }
  double diagonal() const { return diagonal_; }
  /// Classifies one pair.
  PairResult test(const Ray& ray, uint32_t tri) const;
  /// Closest definite hit over all triangles.
  OracleHit closest(const Ray& ray) const;
  /// What check() found besides agreement.
  struct CheckInfo {
    bool oracle_hit = false;  ///< the oracle has a definite hit
    bool excused =
        false;  ///< engine differs from the definite answer; an ambiguous pair explains it
  };
  /// Checks one engine hit against the contract; empty when it agrees, else why not.
  std::string check(const Ray& ray, const Hit& hit, TraceMode mode, CheckInfo* info) const;
  /// Checks every ray (multi-threaded); keeps the first `max_reports` failures.
  Comparison compare(std::span<const Ray> rays, std::span<const Hit> hits, TraceMode mode,
                     size_t max_reports = 8) const;

 private:
  struct Prepared {
    V3 a, b, c;
    V3 n;  // cross(b - a, c - a)
    double n_len;
    double h[3];  // heights from each vertex to its opposite edge
    bool degenerate;
    Box box;
    V3 centre;    // of the box
    double size;  // box diagonal
    double xf;    // transform magnitude
  };
  /// Per-ray data shared by all pair tests.
  struct RayCtx {
    V3 o, d;
    double d_len = 0;
    double margin = 0;      ///< bound on every pair's float-level spatial margin
    double s0 = 0, s1 = 0;  ///< ray segment inside the (expanded) scene box
    V3 inv_d;               ///< 1 / d per axis (inf for zero components)
    bool in_box = false;
  };
  RayCtx make_ctx(const Ray& ray) const;
  PairResult test_prepared(const Ray& ray, const RayCtx& ctx, const Prepared& p) const;
  /// Calls on_pair(id, result) for every pair that is not a definite miss.
  template <class F>
  void scan(const Ray& ray, const RayCtx& ctx, F&& on_pair) const;

  OracleScene scene_;
  Tolerance tol_;
  std::vector<Prepared> prepared_;
  double diagonal_ = 0;
  V3 centre_;
  double max_xf_ = 0;
};

/// The exact closest hit of every ray over every triangle of one mesh (positions
/// in world space, 3 indices a triangle), for the benchmark: the watertight test
/// without margins, so `ambiguous` stays 0 and tri is the triangle's index. A ray
/// through an edge shared by two triangles hits at least one of them; both
/// windings hit; a hit counts for tmin <= t <= tmax (the engine's rule); ties go
/// to the lowest index. Blocks of triangles are tested vectorized, rays split over
/// `threads` threads; the answers do not depend on the thread count.
std::vector<OracleHit> closest_hits(std::span<const float> positions,
                                    std::span<const uint32_t> indices, std::span<const Ray> rays,
                                    unsigned threads);

/// Describes a ray for failure messages (hex-exact floats).
std::string describe_ray(const Ray& ray);
/// Describes a hit for failure messages.
std::string describe_hit(const Hit& hit);

}  // namespace pathkd::test

// When two answers for the same ray count as different: a hit against
// a miss, or a different triangle more than a tolerance away along the ray.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "oracle.hpp"  // tests/oracle
#include "pathkd/types.hpp"

namespace pathkd::bench {

using test::OracleHit;

/// Share of the scene diagonal that two closest-hit distances may differ by
/// when the triangles differ (ties between coincident or adjacent triangles).
inline constexpr double kDistanceToleranceScale = 1e-5;

/// The hits of one system for the benchmark's four ray batches.
struct RayHits {
  std::vector<Hit> primary_closest;
  std::vector<Hit> primary_any;
  std::vector<Hit> incoherent_closest;
  std::vector<Hit> incoherent_any;
};

/// The oracle's closest hits for subsamples of the primary and incoherent rays.
struct OracleHits {
  std::vector<uint32_t> primary_index;  ///< into the primary rays
  std::vector<OracleHit> primary;
  std::vector<uint32_t> incoherent_index;  ///< into the incoherent rays
  std::vector<OracleHit> incoherent;
};

/// Rays compared and how many differ. A ray counts once in `rays_differing`
/// whether its closest hit, its any-hit or both differ. Rays that either side
/// left untraced are not compared.
struct MismatchCount {
  /// A differing ray: its batch and index there.
  struct Example {
    bool incoherent;
    uint32_t index;
  };
  static constexpr size_t kMaxExamples = 5;
  std::vector<Example> examples;  ///< the first few differing rays
  uint64_t rays = 0;
  uint64_t closest_differing = 0;
  uint64_t any_differing = 0;
  uint64_t rays_differing = 0;
  /// Differing incoherent rays where either answer is the triangle the ray
  /// starts on: a self-intersection just past tmin that float rounding of a
  /// grazing ray decides (counted in rays_differing too).
  uint64_t self_hits = 0;
  /// Hit against miss with the hit within the distance tolerance of tmin or
  /// tmax: not counted as differing.
  uint64_t boundary = 0;
  double rate() const { return rays ? double(rays_differing) / double(rays) : 0.0; }
};

/// Marks, in Hit::mesh, a ray left untraced because its batch was subsampled
/// to fit the time budget (measure.hpp); comparisons skip such rays.
inline constexpr uint32_t kNotTraced = 0xFFFFFFFEu;

inline bool is_hit(const Hit& h) { return h.prim != kInvalidId; }
inline bool is_traced(const Hit& h) { return h.mesh != kNotTraced; }

/// Closest hits differ: hit against miss, or other triangle (or mesh) with
/// |t_a - t_b| > t_tolerance. (compare_hits and compare_with_oracle also spare
/// a hit against a miss whose hit lies within t_tolerance of tmin or tmax: the
/// distance tolerance applied to the interval's ends; counted as `boundary`.)
bool closest_differs(const Hit& a, const Hit& b, double t_tolerance);
bool closest_differs(const Hit& a, const OracleHit& b, double t_tolerance);

/// Compares every ray of `hits` with `reference` (same rays, same order).
/// `sources` holds each incoherent ray's starting triangle (may be empty).
MismatchCount compare_hits(const RayHits& hits, const RayHits& reference, double t_tolerance,
                           std::span<const Ray> primary, std::span<const Ray> incoherent,
                           std::span<const uint32_t> sources = {});

/// Compares the oracle's subsample; any-hit is judged against the existence of
/// a closest hit (the same interval [tmin, tmax]).
MismatchCount compare_with_oracle(const RayHits& hits, const OracleHits& oracle, double t_tolerance,
                                  std::span<const Ray> primary, std::span<const Ray> incoherent,
                                  std::span<const uint32_t> sources = {});

}  // namespace pathkd::bench

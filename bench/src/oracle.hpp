// The judge of every system: closest hits by brute force over all triangles in
// double precision, with a watertight ray/triangle test.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mesh.hpp"
#include "pathkd/types.hpp"

namespace pathkd::bench {

/// The oracle's answer for one ray.
struct OracleHit {
  double t = 0;                ///< distance in units of |dir|; +inf on a miss
  uint32_t prim = kInvalidId;  ///< lowest-numbered triangle at the closest t
  bool hit() const { return prim != kInvalidId; }
};

/// Closest hit of every ray against every triangle, in double, split over
/// `threads` std::threads. The test is Woop, Benthin and Wald's watertight one
/// ("Watertight Ray/Triangle Intersection", JCGT 2013) evaluated in double
/// without contraction, so an edge shared by two triangles gives edge functions
/// of equal magnitude and a ray through the edge hits at least one of them.
/// Both windings hit; a hit counts for tmin <= t <= tmax, the engine's contract.
std::vector<OracleHit> oracle_closest(const TriangleMesh& mesh, std::span<const Ray> rays,
                                      unsigned threads);

}  // namespace pathkd::bench

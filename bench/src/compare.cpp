#include "compare.hpp"

#include <cmath>

namespace pathkd::bench {
namespace {

void count(MismatchCount& m, bool closest, bool any, bool incoherent, uint32_t index,
           bool self_hit) {
  if ((closest || any) && m.examples.size() < MismatchCount::kMaxExamples)
    m.examples.push_back({incoherent, index});
  m.self_hits += (closest || any) && self_hit;
  ++m.rays;
  m.closest_differing += closest;
  m.any_differing += any;
  m.rays_differing += closest || any;
}

/// A hit against a miss where the hit is within `tol` of the ray's interval ends.
bool at_boundary(bool a_hit, double a_t, bool b_hit, double b_t, const Ray& ray, double tol) {
  if (a_hit == b_hit) return false;
  double t = a_hit ? a_t : b_t;
  return std::abs(t - double(ray.tmin)) <= tol || std::abs(t - double(ray.tmax)) <= tol;
}

}  // namespace

bool closest_differs(const Hit& a, const Hit& b, double t_tolerance) {
  if (is_hit(a) != is_hit(b)) return true;
  if (!is_hit(a)) return false;
  if (a.prim == b.prim && a.mesh == b.mesh) return false;
  return std::abs(double(a.t) - double(b.t)) > t_tolerance;
}

bool closest_differs(const Hit& a, const OracleHit& b, double t_tolerance) {
  if (is_hit(a) != b.hit()) return true;
  if (!is_hit(a)) return false;
  if (a.prim == b.tri && a.mesh == 0) return false;
  return std::abs(double(a.t) - b.t) > t_tolerance;
}

namespace {

/// The reference's answers for one ray.
struct Reference {
  bool hit;       ///< its closest query hit
  double t;       ///< ... at this distance
  uint32_t prim;  ///< ... this triangle (kInvalidId on a miss)
  bool any_hit;   ///< its any-hit query hit
  bool differs;   ///< its closest answer differs from the system's (closest_differs)
};

/// Counts one ray of batch `incoherent` at `index`: the system's closest and
/// any-hit answers against the reference's. A hit against a miss at the ray's
/// interval ends is an ambiguity, counted apart and not as differing.
void compare_ray(MismatchCount& m, const Hit& closest, const Hit& any, const Reference& ref,
                 std::span<const Ray> rays, bool incoherent, uint32_t index,
                 std::span<const uint32_t> sources, double t_tolerance) {
  const bool self =
      incoherent && index < sources.size() &&
      (closest.prim == sources[index] || ref.prim == sources[index] || any.prim == sources[index]);
  bool differs = ref.differs;
  bool any_differs = is_hit(any) != ref.any_hit;
  if (differs && index < rays.size() &&
      at_boundary(is_hit(closest), closest.t, ref.hit, ref.t, rays[index], t_tolerance)) {
    ++m.boundary;
    differs = false;
    any_differs = false;  // the same ambiguity, seen by the any-hit query
  }
  count(m, differs, any_differs, incoherent, index, self);
}

}  // namespace

MismatchCount compare_hits(const RayHits& hits, const RayHits& reference, double t_tolerance,
                           std::span<const Ray> primary_rays, std::span<const Ray> incoherent_rays,
                           std::span<const uint32_t> sources) {
  MismatchCount m;
  auto batch = [&](const std::vector<Hit>& closest, const std::vector<Hit>& any,
                   const std::vector<Hit>& ref_closest, const std::vector<Hit>& ref_any,
                   bool incoherent) {
    for (size_t k = 0; k < closest.size(); ++k) {
      if (!is_traced(closest[k]) || !is_traced(ref_closest[k]) || !is_traced(any[k]) ||
          !is_traced(ref_any[k]))
        continue;
      const Reference ref{is_hit(ref_closest[k]), ref_closest[k].t, ref_closest[k].prim,
                          is_hit(ref_any[k]),
                          closest_differs(closest[k], ref_closest[k], t_tolerance)};
      compare_ray(m, closest[k], any[k], ref, incoherent ? incoherent_rays : primary_rays,
                  incoherent, static_cast<uint32_t>(k), sources, t_tolerance);
    }
  };
  batch(hits.primary_closest, hits.primary_any, reference.primary_closest, reference.primary_any,
        false);
  batch(hits.incoherent_closest, hits.incoherent_any, reference.incoherent_closest,
        reference.incoherent_any, true);
  return m;
}

MismatchCount compare_with_oracle(const RayHits& hits, const OracleHits& oracle, double t_tolerance,
                                  std::span<const Ray> primary_rays,
                                  std::span<const Ray> incoherent_rays,
                                  std::span<const uint32_t> sources) {
  MismatchCount m;
  auto batch = [&](const std::vector<Hit>& closest, const std::vector<Hit>& any,
                   const std::vector<uint32_t>& index, const std::vector<OracleHit>& truth,
                   bool incoherent) {
    for (size_t k = 0; k < index.size(); ++k) {
      const uint32_t i = index[k];
      if (!is_traced(closest[i]) || !is_traced(any[i])) continue;
      // The oracle answers closest hits; its any-hit answer is whether there is one.
      const Reference ref{truth[k].hit(), truth[k].t, truth[k].tri, truth[k].hit(),
                          closest_differs(closest[i], truth[k], t_tolerance)};
      compare_ray(m, closest[i], any[i], ref, incoherent ? incoherent_rays : primary_rays,
                  incoherent, i, sources, t_tolerance);
    }
  };
  batch(hits.primary_closest, hits.primary_any, oracle.primary_index, oracle.primary, false);
  batch(hits.incoherent_closest, hits.incoherent_any, oracle.incoherent_index, oracle.incoherent,
        true);
  return m;
}

}  // namespace pathkd::bench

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
      bool self = incoherent && k < sources.size() &&
                  (closest[k].prim == sources[k] || ref_closest[k].prim == sources[k] ||
                   any[k].prim == sources[k]);
      bool differs = closest_differs(closest[k], ref_closest[k], t_tolerance);
      bool any_differs = is_hit(any[k]) != is_hit(ref_any[k]);
      std::span<const Ray> rays = incoherent ? incoherent_rays : primary_rays;
      if (differs && k < rays.size() &&
          at_boundary(is_hit(closest[k]), closest[k].t, is_hit(ref_closest[k]), ref_closest[k].t,
                      rays[k], t_tolerance)) {
        ++m.boundary;
        differs = false;
        any_differs = false;  // the same ambiguity, seen by the any-hit query
      }
      count(m, differs, any_differs, incoherent, static_cast<uint32_t>(k), self);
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
      if (!is_traced(closest[index[k]]) || !is_traced(any[index[k]])) continue;
      uint32_t i = index[k];
      bool self = incoherent && i < sources.size() &&
                  (closest[i].prim == sources[i] || truth[k].tri == sources[i] ||
                   any[i].prim == sources[i]);
      bool differs = closest_differs(closest[i], truth[k], t_tolerance);
      bool any_differs = is_hit(any[i]) != truth[k].hit();
      std::span<const Ray> rays = incoherent ? incoherent_rays : primary_rays;
      if (differs && i < rays.size() &&
          at_boundary(is_hit(closest[i]), closest[i].t, truth[k].hit(), truth[k].t, rays[i],
                      t_tolerance)) {
        ++m.boundary;
        differs = false;
        any_differs = false;
      }
      count(m, differs, any_differs, incoherent, i, self);
    }
  };
  batch(hits.primary_closest, hits.primary_any, oracle.primary_index, oracle.primary, false);
  batch(hits.incoherent_closest, hits.incoherent_any, oracle.incoherent_index, oracle.incoherent,
        true);
  return m;
}

}  // namespace pathkd::bench

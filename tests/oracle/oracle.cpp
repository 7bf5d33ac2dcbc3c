// Double-precision brute-force oracle: see oracle.hpp for the contract. Built
// with -ffp-contract=off, like everything that uses watertight.hpp.
#include "oracle.hpp"

#include <algorithm>
#include <cfloat>
#include <cstdio>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "watertight.hpp"

namespace pathkd::test {

namespace {

V3 to_v3(const float* p) { return {p[0], p[1], p[2]}; }

/// Ray segment [t0, t1] inside `box` (slab test in double); false when empty.
bool clip_to_box(V3 o, V3 d, const Box& box, double& t0, double& t1) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < box.lo[a] || o[a] > box.hi[a]) return false;
      continue;
    }
    double inv = 1.0 / d[a];
    double ta = (box.lo[a] - o[a]) * inv;
    double tb = (box.hi[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

Box expanded(const Box& b, double m) {
  Box r = b;
  for (int a = 0; a < 3; ++a) {
    r.lo[a] -= m;
    r.hi[a] += m;
  }
  return r;
}

/// Closest point on segment pq to x.
V3 closest_on_segment(V3 x, V3 p, V3 q) {
  V3 e = q - p;
  double ee = dot(e, e);
  if (ee == 0.0) return p;
  double s = std::clamp(dot(x - p, e) / ee, 0.0, 1.0);
  return p + s * e;
}

/// Distance from x to the triangle (Ericson, Real-Time Collision Detection 5.1.5),
/// with a segment fallback for degenerate triangles.
double point_triangle_distance(V3 x, V3 a, V3 b, V3 c, bool degenerate) {
  if (degenerate) {
    double d0 = length(x - closest_on_segment(x, a, b));
    double d1 = length(x - closest_on_segment(x, b, c));
    double d2 = length(x - closest_on_segment(x, c, a));
    return std::min({d0, d1, d2});
  }
  V3 ab = b - a, ac = c - a, ap = x - a;
  double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return length(x - a);
  V3 bp = x - b;
  double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return length(x - b);
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return length(x - (a + (d1 / (d1 - d3)) * ab));
  V3 cp = x - c;
  double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return length(x - c);
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return length(x - (a + (d2 / (d2 - d6)) * ac));
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return length(x - (b + w * (c - b)));
  }
  double denom = 1.0 / (va + vb + vc);
  double v = vb * denom, w = vc * denom;
  return length(x - (a + v * ab + w * ac));
}

std::string hexf(float f) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g(%a)", double(f), double(f));
  return buf;
}

}  // namespace

void Box::grow(V3 p) {
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min(lo[a], p[a]);
    hi[a] = std::max(hi[a], p[a]);
  }
}

uint32_t OracleScene::global_id(uint32_t mesh, uint32_t prim) const {
  if (uint64_t(mesh) + 1 >= mesh_offset.size()) return kInvalidId;
  if (prim >= mesh_offset[mesh + 1] - mesh_offset[mesh]) return kInvalidId;
  return mesh_offset[mesh] + prim;
}

V3 apply_transform(const Transform& m, const float* p) {
  V3 r;
  for (int row = 0; row < 3; ++row) {
    r[row] = double(m[row * 4 + 0]) * p[0] + double(m[row * 4 + 1]) * p[1] +
             double(m[row * 4 + 2]) * p[2] + double(m[row * 4 + 3]);
  }
  return r;
}

OracleScene make_oracle_scene(std::span<const MeshData> meshes) {
  OracleScene s;
  s.mesh_offset.push_back(0);
  for (uint32_t m = 0; m < meshes.size(); ++m) {
    const MeshData& mesh = meshes[m];
    const size_t count = mesh.indices.size() / 3;
    const bool identity = mesh.transform == kIdentityTransform;
    for (size_t k = 0; k < count; ++k) {
      Tri tri;
      double mag = 0;
      for (int i = 0; i < 3; ++i) {
        const float* p = &mesh.positions[3 * size_t(mesh.indices[3 * k + i])];
        tri[i] = apply_transform(mesh.transform, p);
        s.bounds.grow(tri[i]);
        if (!identity) {
          for (int row = 0; row < 3; ++row) {
            double row_mag = std::fabs(mesh.transform[row * 4 + 3]);
            for (int col = 0; col < 3; ++col)
              row_mag += std::fabs(mesh.transform[row * 4 + col] * p[col]);
            mag = std::max(mag, row_mag);
          }
        }
      }
      s.transform_magnitude.push_back(mag);
      s.tris.push_back(tri);
      s.mesh_of.push_back(m);
      s.prim_of.push_back(uint32_t(k));
    }
    s.mesh_offset.push_back(uint32_t(s.tris.size()));
  }
  return s;
}

std::string Comparison::summary() const {
  std::ostringstream os;
  os << rays << " rays, " << oracle_hits << " oracle hits, " << engine_hits << " engine hits, "
     << excused << " excused, " << failures << " failures";
  return os.str();
}

Oracle::Oracle(OracleScene scene, Tolerance tolerance) : scene_(std::move(scene)), tol_(tolerance) {
  diagonal_ = scene_.bounds.diagonal();
  if (!scene_.bounds.empty()) centre_ = 0.5 * (scene_.bounds.lo + scene_.bounds.hi);
  prepared_.reserve(scene_.tris.size());
  for (const Tri& t : scene_.tris) {
    Prepared p;
    p.a = t[0];
    p.b = t[1];
    p.c = t[2];
    p.n = cross(p.b - p.a, p.c - p.a);
    p.n_len = length(p.n);
    const double ea = length(p.c - p.b), eb = length(p.a - p.c), ec = length(p.b - p.a);
    const double emax = std::max({ea, eb, ec});
    p.degenerate = !(p.n_len > 1e-10 * emax * emax) || emax == 0.0;
    p.h[0] = ea > 0 ? p.n_len / ea : 0;
    p.h[1] = eb > 0 ? p.n_len / eb : 0;
    p.h[2] = ec > 0 ? p.n_len / ec : 0;
    for (const V3& v : t) p.box.grow(v);
    p.centre = 0.5 * (p.box.lo + p.box.hi);
    p.size = p.box.diagonal();
    p.xf = scene_.transform_magnitude[prepared_.size()];
    max_xf_ = std::max(max_xf_, p.xf);
    prepared_.push_back(p);
  }
}

Oracle::RayCtx Oracle::make_ctx(const Ray& ray) const {
  RayCtx c;
  c.o = to_v3(ray.org);
  c.d = to_v3(ray.dir);
  c.d_len = length(c.d);
  c.margin = tol_.float_rel * (2 * diagonal_ + length(c.o - centre_) + max_xf_);
  c.s0 = ray.tmin;
  c.s1 = ray.tmax;
  for (int a = 0; a < 3; ++a) c.inv_d[a] = 1.0 / c.d[a];
  c.in_box = !scene_.bounds.empty() && c.d_len > 0 && !(ray.tmin > ray.tmax) &&
             clip_to_box(c.o, c.d, expanded(scene_.bounds, 4 * c.margin), c.s0, c.s1);
  return c;
}

template <class F>
void Oracle::scan(const Ray& ray, const RayCtx& ctx, F&& on_pair) const {
  if (!ctx.in_box) return;
  const double m = 2 * ctx.margin;
  for (uint32_t i = 0; i < prepared_.size(); ++i) {
    // Cheap reject: the triangle's (expanded) box against the ray segment, slab by slab.
    const Box& b = prepared_[i].box;
    double t0 = ctx.s0, t1 = ctx.s1;
    bool out = false;
    for (int a = 0; a < 3 && !out; ++a) {
      const double lo = b.lo[a] - m, hi = b.hi[a] + m;
      if (ctx.d[a] == 0.0) {
        out = ctx.o[a] < lo || ctx.o[a] > hi;
        continue;
      }
      double ta = (lo - ctx.o[a]) * ctx.inv_d[a], tb = (hi - ctx.o[a]) * ctx.inv_d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      out = t0 > t1;
    }
    if (out) continue;
    PairResult r = test_prepared(ray, ctx, prepared_[i]);
    if (r.status != PairStatus::kMiss) on_pair(i, r);
  }
}

PairResult Oracle::test_prepared(const Ray& ray, const RayCtx& ctx, const Prepared& p) const {
  PairResult r;
  if (!ctx.in_box) return r;
  const V3 o = ctx.o, d = ctx.d;
  const double d_len = ctx.d_len, s0 = ctx.s0, s1 = ctx.s1;
  const double margin = tol_.float_rel * (length(o - p.centre) + p.size + p.xf);

  const double denom = dot(d, p.n);
  const double cosv = p.degenerate ? 0.0 : std::fabs(denom) / (d_len * p.n_len);
  if (p.degenerate || cosv < tol_.parallel_cos) {
    // Parallel ray or degenerate triangle: ambiguous when the ray comes within the margin
    // of the triangle's plane and its (expanded) box, a miss otherwise.
    r.parallel = true;
    if (!p.degenerate) {
      const double f0 = dot(o + s0 * d - p.a, p.n) / p.n_len;
      const double f1 = dot(o + s1 * d - p.a, p.n) / p.n_len;
      const bool near_plane = (f0 <= margin && f1 >= -margin) || (f1 <= margin && f0 >= -margin);
      if (!near_plane) return r;
    }
    double t0 = s0, t1 = s1;
    if (clip_to_box(o, d, expanded(p.box, margin), t0, t1)) {
      r.status = PairStatus::kAmbiguous;
      r.t = t0;
      r.t_unc = t1 - t0;
    }
    return r;
  }

  // The watertight test in double, relative to the ray origin; not parallel, so
  // det is far from 0.
  const watertight::Shear s = watertight::make_shear(d.x, d.y, d.z);
  const V3 a = p.a - o, b = p.b - o, c = p.c - o;
  const watertight::Edges e = watertight::edges(s, a[s.kx], a[s.ky], a[s.kz], b[s.kx], b[s.ky],
                                                b[s.kz], c[s.kx], c[s.ky], c[s.kz]);
  const double det = e.u + e.v + e.w;
  const double t = e.t_num / det;
  const double u = e.v / det, v = e.w / det, w = e.u / det;
  r.t = t;
  r.u = u;
  r.v = v;
  // Geometry known to float precision moves the plane by `margin`: along the ray that is
  // margin / cos, within the plane about the same.
  r.t_unc = margin / (cosv * d_len);
  const double tw = margin / d_len + r.t_unc;
  if (!(t >= double(ray.tmin) - tw && t <= double(ray.tmax) + tw)) return r;
  const double in_plane = margin / cosv;
  const double lam[3] = {w, u, v};
  bool inside = true, outside = false;
  for (int i = 0; i < 3; ++i) {
    const double m = std::max(tol_.bary_margin, p.h[i] > 0 ? in_plane / p.h[i] : INFINITY);
    if (!(lam[i] > m)) inside = false;
    if (lam[i] < -m) outside = true;
  }
  const bool in_window = t >= double(ray.tmin) + tw && t <= double(ray.tmax) - tw;
  if (inside && in_window) {
    r.status = PairStatus::kHit;
  } else if (!outside) {
    r.status = PairStatus::kAmbiguous;
  }
  return r;
}

PairResult Oracle::test(const Ray& ray, uint32_t tri) const {
  return test_prepared(ray, make_ctx(ray), prepared_.at(tri));
}

OracleHit Oracle::closest(const Ray& ray) const {
  OracleHit best;
  const RayCtx ctx = make_ctx(ray);
  scan(ray, ctx, [&](uint32_t i, const PairResult& r) {
    if (r.status == PairStatus::kHit && r.t < best.t) {
      best.tri = i;
      best.t = r.t;
      best.u = r.u;
      best.v = r.v;
    } else if (r.status == PairStatus::kAmbiguous) {
      ++best.ambiguous;
    }
  });
  return best;
}

std::string Oracle::check(const Ray& ray, const Hit& hit, TraceMode mode, CheckInfo* info) const {
  *info = {};
  const RayCtx ctx = make_ctx(ray);
  const double margin = ctx.margin;
  const double tol_d = tol_.t_rel * diagonal_;
  const double tol_t = ctx.d_len > 0 ? tol_d / ctx.d_len : 0.0;
  std::ostringstream why;

  // One pass over all pairs: closest definite hit, whether a strict (margin-free) hit exists.
  struct Pass {
    uint32_t closest = kInvalidId;
    double closest_t = INFINITY, closest_unc = 0;
    bool ambiguous_strict_hit = false;
  } pass;
  scan(ray, ctx, [&](uint32_t i, const PairResult& r) {
    if (r.status == PairStatus::kHit) {
      if (r.t < pass.closest_t) {
        pass.closest = i;
        pass.closest_t = r.t;
        pass.closest_unc = r.t_unc;
      }
    } else if (!r.parallel && r.u >= 0 && r.v >= 0 && r.u + r.v <= 1 && r.t >= ray.tmin &&
               r.t <= ray.tmax) {
      pass.ambiguous_strict_hit = true;
    }
  });

  info->oracle_hit = pass.closest != kInvalidId;
  auto describe_oracle = [&]() {
    std::ostringstream os;
    if (pass.closest == kInvalidId) {
      os << "oracle: no definite hit";
    } else {
      os << "oracle: closest definite hit tri " << pass.closest << " (mesh "
         << scene_.mesh_of[pass.closest] << " prim " << scene_.prim_of[pass.closest] << ") t "
         << pass.closest_t;
    }
    return os.str();
  };

  const bool engine_miss = hit.prim == kInvalidId;
  if (engine_miss) {
    if (hit.mesh != kInvalidId) why << "miss (prim invalid) but mesh = " << hit.mesh << "; ";
    if (mode == TraceMode::kClosest && !(hit.t == INFINITY))
      why << "miss but t = " << hit.t << "; ";
    if (pass.closest != kInvalidId) why << "engine missed; " << describe_oracle();
    if (why.str().empty() && pass.ambiguous_strict_hit) info->excused = true;
    return why.str();
  }

  const uint32_t g = scene_.global_id(hit.mesh, hit.prim);
  if (g == kInvalidId) {
    why << "hit names mesh " << hit.mesh << " prim " << hit.prim << ", which does not exist; "
        << describe_oracle();
    return why.str();
  }
  const PairResult r = test_prepared(ray, ctx, prepared_[g]);
  if (r.status == PairStatus::kMiss) {
    why << "false hit: tri " << g << " (mesh " << hit.mesh << " prim " << hit.prim
        << ") is a definite miss (oracle t " << r.t << " u " << r.u << " v " << r.v << "); "
        << describe_oracle();
    return why.str();
  }
  if (mode == TraceMode::kAny) {
    info->excused = r.status == PairStatus::kAmbiguous;
    return {};
  }

  // Closest hit: a real hit at its reported t ...
  const double t = hit.t;
  const double slack =
      4 * FLT_EPSILON *
          std::max({std::fabs(t), std::fabs(double(ray.tmin)), std::fabs(double(ray.tmax))}) +
      DBL_MIN;
  if (!std::isfinite(t) || t < double(ray.tmin) - slack || t > double(ray.tmax) + slack) {
    why << "hit t " << t << " outside [tmin, tmax]; ";
  }
  const Prepared& p = prepared_[g];
  if (std::isfinite(t)) {
    const V3 x = ctx.o + t * ctx.d;
    const double dist = point_triangle_distance(x, p.a, p.b, p.c, p.degenerate);
    // A float engine's t is accurate to the float margin times the triangle's conditioning
    // (longest edge / smallest height; large for needles seen from afar).
    const double h_min = std::min({p.h[0], p.h[1], p.h[2]});
    const double kappa = h_min > 0 ? std::min(1e4, p.size / h_min) : 1e4;
    const double tol_point = tol_d + margin * kappa;
    if (dist > tol_point) {
      why << "point at reported t " << t << " lies " << dist << " from tri " << g << " (tolerance "
          << tol_point << "); ";
    }
    const double bm = 1e-5;
    if (!(hit.u >= -bm && hit.v >= -bm && hit.u + hit.v <= 1 + bm)) {
      why << "barycentrics u " << hit.u << " v " << hit.v << " outside the triangle; ";
    } else if (!p.degenerate && !r.parallel) {
      const V3 y = (1.0 - hit.u - hit.v) * p.a + double(hit.u) * p.b + double(hit.v) * p.c;
      const double gap = length(y - x);
      if (gap > tol_point + r.t_unc * ctx.d_len) {
        why << "barycentric point (u " << hit.u << " v " << hit.v << ") lies " << gap
            << " from the point at t (oracle u " << r.u << " v " << r.v << "); ";
      }
    }
  }
  // ... with no definite hit closer than t - tol_t.
  if (pass.closest != kInvalidId && pass.closest != g &&
      pass.closest_t + pass.closest_unc < t - tol_t) {
    why << "closer hit skipped: engine tri " << g << " at t " << t << "; " << describe_oracle()
        << " (tol_t " << tol_t << ")";
  }
  if (why.str().empty()) {
    const bool same =
        pass.closest == g || (pass.closest != kInvalidId && std::fabs(pass.closest_t - t) <= tol_t);
    info->excused = !same;
  }
  return why.str();
}

Comparison Oracle::compare(std::span<const Ray> rays, std::span<const Hit> hits, TraceMode mode,
                           size_t max_reports) const {
  Comparison total;
  if (rays.size() != hits.size()) {
    total.failures = 1;
    total.reports.push_back("hits.size() " + std::to_string(hits.size()) + " != rays.size() " +
                            std::to_string(rays.size()));
    return total;
  }
  const unsigned threads = std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
  std::vector<Comparison> part(threads);
  std::vector<std::vector<std::pair<size_t, std::string>>> reports(threads);
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < threads; ++k) {
    pool.emplace_back([&, k] {
      for (size_t i = k; i < rays.size(); i += threads) {
        CheckInfo info;
        std::string why = check(rays[i], hits[i], mode, &info);
        Comparison& c = part[k];
        ++c.rays;
        if (hits[i].prim != kInvalidId) ++c.engine_hits;
        if (info.oracle_hit) ++c.oracle_hits;
        if (info.excused) ++c.excused;
        if (!why.empty()) {
          ++c.failures;
          if (reports[k].size() < max_reports) {
            reports[k].emplace_back(i, "ray " + std::to_string(i) + " " + describe_ray(rays[i]) +
                                           " engine " + describe_hit(hits[i]) + ": " + why);
          }
        }
      }
    });
  }
  for (auto& t : pool) t.join();
  std::vector<std::pair<size_t, std::string>> all;
  for (unsigned k = 0; k < threads; ++k) {
    total.rays += part[k].rays;
    total.engine_hits += part[k].engine_hits;
    total.oracle_hits += part[k].oracle_hits;
    total.excused += part[k].excused;
    total.failures += part[k].failures;
    all.insert(all.end(), reports[k].begin(), reports[k].end());
  }
  std::sort(all.begin(), all.end());
  for (size_t i = 0; i < all.size() && i < max_reports; ++i) total.reports.push_back(all[i].second);
  return total;
}

std::string describe_ray(const Ray& ray) {
  std::ostringstream os;
  os << "{org " << hexf(ray.org[0]) << " " << hexf(ray.org[1]) << " " << hexf(ray.org[2])
     << ", dir " << hexf(ray.dir[0]) << " " << hexf(ray.dir[1]) << " " << hexf(ray.dir[2])
     << ", tmin " << hexf(ray.tmin) << ", tmax " << hexf(ray.tmax) << "}";
  return os.str();
}

std::string describe_hit(const Hit& hit) {
  std::ostringstream os;
  os << "{t " << hexf(hit.t) << ", mesh " << int64_t(hit.mesh == kInvalidId ? -1 : hit.mesh)
     << ", prim " << int64_t(hit.prim == kInvalidId ? -1 : hit.prim) << ", u " << hit.u << ", v "
     << hit.v << "}";
  return os.str();
}

}  // namespace pathkd::test

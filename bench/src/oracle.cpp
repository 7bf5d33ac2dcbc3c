// Built with -ffp-contract=off (bench/CMakeLists.txt): a fused multiply-add
// would make the edge function of a shared edge differ between its two
// triangles and break watertightness.
#include "oracle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "parallel.hpp"

namespace pathkd::bench {
namespace {

constexpr double kFar = std::numeric_limits<double>::infinity();
constexpr size_t kBlock = 256;
constexpr size_t kRayGroup = 32;

/// Triangle corners as structure of arrays: corner k, axis a -> p[3 * k + a][i].
struct TriangleSoa {
  std::vector<float> p[9];
};

TriangleSoa to_soa(const TriangleMesh& mesh) {
  TriangleSoa soa;
  size_t n = mesh.triangle_count();
  for (auto& v : soa.p) v.resize(n);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const float* v = &mesh.positions[3 * size_t(mesh.indices[3 * i + k])];
      for (int a = 0; a < 3; ++a) soa.p[3 * k + a][i] = v[a];
    }
  return soa;
}

/// Per-ray constants of the watertight test.
struct RaySetup {
  double org[3];
  int kx, ky, kz;
  double sx, sy, sz;
  double tmin, tmax;
};

RaySetup setup(const Ray& ray) {
  RaySetup s{};
  double d[3] = {ray.dir[0], ray.dir[1], ray.dir[2]};
  for (int a = 0; a < 3; ++a) s.org[a] = ray.org[a];
  int kz = 0;
  if (std::abs(d[1]) > std::abs(d[kz])) kz = 1;
  if (std::abs(d[2]) > std::abs(d[kz])) kz = 2;
  int kx = (kz + 1) % 3, ky = (kx + 1) % 3;
  if (d[kz] < 0) std::swap(kx, ky);  // keep the winding
  s.kx = kx;
  s.ky = ky;
  s.kz = kz;
  s.sx = d[kx] / d[kz];
  s.sy = d[ky] / d[kz];
  s.sz = 1.0 / d[kz];
  s.tmin = ray.tmin;
  s.tmax = ray.tmax;
  return s;
}

/// For triangles [begin, end) and one ray: the scaled distance and the
/// determinant (0 where the ray misses the triangle or lies in its plane), so
/// t = num / den. Branch-free so that it vectorizes; cloned for wider
/// instruction sets. The division waits for the few triangles that are hit.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void block_edge_tests(
    const TriangleSoa& soa, const RaySetup& r, size_t begin, size_t end, double* num, double* den) {
  const float *ax = soa.p[0 + r.kx].data(), *ay = soa.p[0 + r.ky].data(),
              *az = soa.p[0 + r.kz].data();
  const float *bx = soa.p[3 + r.kx].data(), *by = soa.p[3 + r.ky].data(),
              *bz = soa.p[3 + r.kz].data();
  const float *cx = soa.p[6 + r.kx].data(), *cy = soa.p[6 + r.ky].data(),
              *cz = soa.p[6 + r.kz].data();
  const double ox = r.org[r.kx], oy = r.org[r.ky], oz = r.org[r.kz];
  for (size_t i = begin; i < end; ++i) {
    double az_ = double(az[i]) - oz, bz_ = double(bz[i]) - oz, cz_ = double(cz[i]) - oz;
    double ax_ = (double(ax[i]) - ox) - r.sx * az_, ay_ = (double(ay[i]) - oy) - r.sy * az_;
    double bx_ = (double(bx[i]) - ox) - r.sx * bz_, by_ = (double(by[i]) - oy) - r.sy * bz_;
    double cx_ = (double(cx[i]) - ox) - r.sx * cz_, cy_ = (double(cy[i]) - oy) - r.sy * cz_;
    double u = cx_ * by_ - cy_ * bx_;
    double v = ax_ * cy_ - ay_ * cx_;
    double w = bx_ * ay_ - by_ * ax_;
    // Inside when no edge function has a sign opposite to another's (zeros,
    // a ray through an edge or vertex, count as inside).
    double lo = std::min(u, std::min(v, w)), hi = std::max(u, std::max(v, w));
    double det = u + v + w;
    num[i - begin] = r.sz * (u * az_ + v * bz_ + w * cz_);
    den[i - begin] = lo < 0.0 && hi > 0.0 ? 0.0 : det;
  }
}

}  // namespace

std::vector<OracleHit> oracle_closest(const TriangleMesh& mesh, std::span<const Ray> rays,
                                      unsigned threads) {
  TriangleSoa soa = to_soa(mesh);
  size_t n = mesh.triangle_count();
  std::vector<OracleHit> hits(rays.size(), OracleHit{kFar, kInvalidId});
  // Rays in groups of kRayGroup share each block of triangles while it is in
  // cache: the triangles are streamed from memory once per group, not per ray.
  parallel_chunks(rays.size(), kRayGroup, threads, [&](size_t first, size_t last) {
    std::vector<double> num(kBlock), den(kBlock);
    std::vector<RaySetup> group;
    for (size_t k = first; k < last; ++k) group.push_back(setup(rays[k]));
    for (size_t b = 0; b < n; b += kBlock) {
      size_t e = std::min(n, b + kBlock);
      for (size_t g = 0; g < group.size(); ++g) {
        const RaySetup& r = group[g];
        block_edge_tests(soa, r, b, e, num.data(), den.data());
        OracleHit& best = hits[first + g];
        for (size_t i = 0; i < e - b; ++i) {
          if (den[i] == 0.0) continue;
          double t = num[i] / den[i];
          if (t >= r.tmin && t <= r.tmax && t < best.t) best = {t, static_cast<uint32_t>(b + i)};
        }
      }
    }
  });
  return hits;
}

}  // namespace pathkd::bench

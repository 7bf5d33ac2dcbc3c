// closest_hits: the exact brute force for the benchmark (see oracle.hpp). Built
// with -ffp-contract=off, like everything that uses watertight.hpp.
#include <algorithm>
#include <atomic>
#include <thread>

#include "oracle.hpp"
#include "watertight.hpp"

namespace pathkd::test {
namespace {

constexpr size_t kBlock = 256;
constexpr size_t kRayGroup = 32;

/// Triangle corners as structure of arrays: corner k, axis a -> p[3 * k + a][i].
struct TriangleSoa {
  std::vector<float> p[9];
};

TriangleSoa to_soa(std::span<const float> positions, std::span<const uint32_t> indices) {
  TriangleSoa soa;
  const size_t n = indices.size() / 3;
  for (auto& v : soa.p) v.resize(n);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const float* v = &positions[3 * size_t(indices[3 * i + k])];
      for (int a = 0; a < 3; ++a) soa.p[3 * k + a][i] = v[a];
    }
  }
  return soa;
}

/// A ray as the block test needs it.
struct RaySetup {
  double org[3];
  watertight::Shear shear;
  double tmin, tmax;
};

RaySetup setup(const Ray& ray) {
  RaySetup s{};
  for (int a = 0; a < 3; ++a) s.org[a] = ray.org[a];
  s.shear = watertight::make_shear(ray.dir[0], ray.dir[1], ray.dir[2]);
  s.tmin = ray.tmin;
  s.tmax = ray.tmax;
  return s;
}

/// For triangles [begin, end) and one ray: the scaled distance and the
/// determinant (0 where the ray misses the triangle or lies in its plane), so
/// t = num / den. Cloned for wider instruction sets; the division waits for the
/// few triangles that are hit.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void block_edge_tests(
    const TriangleSoa& soa, const RaySetup& r, size_t begin, size_t end, double* num, double* den) {
  const watertight::Shear& s = r.shear;
  const float *ax = soa.p[0 + s.kx].data(), *ay = soa.p[0 + s.ky].data(),
              *az = soa.p[0 + s.kz].data();
  const float *bx = soa.p[3 + s.kx].data(), *by = soa.p[3 + s.ky].data(),
              *bz = soa.p[3 + s.kz].data();
  const float *cx = soa.p[6 + s.kx].data(), *cy = soa.p[6 + s.ky].data(),
              *cz = soa.p[6 + s.kz].data();
  const double ox = r.org[s.kx], oy = r.org[s.ky], oz = r.org[s.kz];
  for (size_t i = begin; i < end; ++i) {
    const watertight::Edges e =
        watertight::edges(s, double(ax[i]) - ox, double(ay[i]) - oy, double(az[i]) - oz,
                          double(bx[i]) - ox, double(by[i]) - oy, double(bz[i]) - oz,
                          double(cx[i]) - ox, double(cy[i]) - oy, double(cz[i]) - oz);
    num[i - begin] = e.t_num;
    den[i - begin] = watertight::inside(e) ? e.u + e.v + e.w : 0.0;
  }
}

/// Barycentric weights of the second and third vertex of triangle `tri`.
void weights(const TriangleSoa& soa, const RaySetup& r, size_t tri, OracleHit& hit) {
  const watertight::Shear& s = r.shear;
  double rel[9];
  for (int k = 0; k < 3; ++k) {
    rel[3 * k + 0] = double(soa.p[3 * k + s.kx][tri]) - r.org[s.kx];
    rel[3 * k + 1] = double(soa.p[3 * k + s.ky][tri]) - r.org[s.ky];
    rel[3 * k + 2] = double(soa.p[3 * k + s.kz][tri]) - r.org[s.kz];
  }
  const watertight::Edges e =
      watertight::edges(s, rel[0], rel[1], rel[2], rel[3], rel[4], rel[5], rel[6], rel[7], rel[8]);
  const double det = e.u + e.v + e.w;
  hit.u = e.v / det;
  hit.v = e.w / det;
}

}  // namespace

std::vector<OracleHit> closest_hits(std::span<const float> positions,
                                    std::span<const uint32_t> indices, std::span<const Ray> rays,
                                    unsigned threads) {
  const TriangleSoa soa = to_soa(positions, indices);
  const size_t n = indices.size() / 3;
  std::vector<OracleHit> hits(rays.size());
  // Rays in groups of kRayGroup share each block of triangles while it is in
  // cache: the triangles are streamed from memory once per group, not per ray.
  // Groups are handed out in order from a shared counter so uneven ones balance.
  std::atomic<size_t> next{0};
  auto worker = [&] {
    std::vector<double> num(kBlock), den(kBlock);
    std::vector<RaySetup> group;
    for (size_t first; (first = next.fetch_add(kRayGroup)) < rays.size();) {
      const size_t last = std::min(rays.size(), first + kRayGroup);
      group.clear();
      for (size_t k = first; k < last; ++k) group.push_back(setup(rays[k]));
      for (size_t b = 0; b < n; b += kBlock) {
        const size_t e = std::min(n, b + kBlock);
        for (size_t g = 0; g < group.size(); ++g) {
          const RaySetup& r = group[g];
          block_edge_tests(soa, r, b, e, num.data(), den.data());
          OracleHit& best = hits[first + g];
          for (size_t i = 0; i < e - b; ++i) {
            if (den[i] == 0.0) continue;
            const double t = num[i] / den[i];
            if (t >= r.tmin && t <= r.tmax && t < best.t) {
              best.t = t;
              best.tri = static_cast<uint32_t>(b + i);
            }
          }
        }
      }
      for (size_t g = 0; g < group.size(); ++g) {
        OracleHit& best = hits[first + g];
        if (best.hit()) weights(soa, group[g], best.tri, best);
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned k = 1; k < std::max(threads, 1u); ++k) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return hits;
}

}  // namespace pathkd::test

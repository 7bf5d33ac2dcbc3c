// The one ray/triangle test of the oracle: Woop, Benthin and Wald, "Watertight
// Ray/Triangle Intersection" (JCGT 2013), in double. The ray is sheared so that
// it runs along +z; the three 2D edge functions of the sheared triangle then
// decide the hit, and a ray through an edge or a vertex shared by several
// triangles gives every one of them the same (opposite) edge functions. That
// holds only without fused multiply-add: every file that includes this header is
// compiled with -ffp-contract=off (tests/oracle/CMakeLists.txt).
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

namespace pathkd::test::watertight {

/// Per-ray constants: kz is the axis of the direction's largest component, kx and
/// ky follow it (swapped when that component is negative, to keep the winding);
/// sx, sy shear the direction onto kz and sz scales it to 1.
struct Shear {
  int kx = 0, ky = 1, kz = 2;
  double sx = 0, sy = 0, sz = 0;
};

inline Shear make_shear(double dx, double dy, double dz) {
  const double d[3] = {dx, dy, dz};
  Shear s;
  s.kz = 0;
  if (std::abs(d[1]) > std::abs(d[s.kz])) s.kz = 1;
  if (std::abs(d[2]) > std::abs(d[s.kz])) s.kz = 2;
  s.kx = (s.kz + 1) % 3;
  s.ky = (s.kx + 1) % 3;
  if (d[s.kz] < 0) std::swap(s.kx, s.ky);
  s.sx = d[s.kx] / d[s.kz];
  s.sy = d[s.ky] / d[s.kz];
  s.sz = 1.0 / d[s.kz];
  return s;
}

/// Edge functions of one triangle: u, v and w weigh vertices a, b and c (not yet
/// divided by det = u + v + w), and t = t_num / det.
struct Edges {
  double u, v, w, t_num;
};

/// The triangle's vertices relative to the ray origin, already permuted to
/// (kx, ky, kz). Branch-free, so that loops over many triangles vectorize.
inline Edges edges(const Shear& s, double ax, double ay, double az, double bx, double by, double bz,
                   double cx, double cy, double cz) {
  const double sax = ax - s.sx * az, say = ay - s.sy * az;
  const double sbx = bx - s.sx * bz, sby = by - s.sy * bz;
  const double scx = cx - s.sx * cz, scy = cy - s.sy * cz;
  Edges e;
  e.u = scx * sby - scy * sbx;
  e.v = sax * scy - say * scx;
  e.w = sbx * say - sby * sax;
  e.t_num = s.sz * (e.u * az + e.v * bz + e.w * cz);
  return e;
}

/// Inside when no edge function has a sign opposite to another's: zeros (a ray
/// through an edge or a vertex) count as inside, and both windings hit.
inline bool inside(const Edges& e) {
  const double lo = std::min(e.u, std::min(e.v, e.w)), hi = std::max(e.u, std::max(e.v, e.w));
  return !(lo < 0.0 && hi > 0.0);
}

}  // namespace pathkd::test::watertight

#include "pathkd/anim/math.hpp"

#include <cmath>

namespace pathkd::anim {

Mat4 operator*(const Mat4& a, const Mat4& b) {
  Mat4 r;
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) {
      double sum = 0;
      for (int k = 0; k < 4; ++k) sum += a(row, k) * b(k, col);
      r(row, col) = sum;
    }
  }
  return r;
}

Mat4 compose_trs(const Vec3& t, const Quat& q, const Vec3& s) {
  const double x = q.x, y = q.y, z = q.z, w = q.w;
  Mat4 m;
  m(0, 0) = (1 - 2 * (y * y + z * z)) * s.x;
  m(1, 0) = (2 * (x * y + z * w)) * s.x;
  m(2, 0) = (2 * (x * z - y * w)) * s.x;
  m(0, 1) = (2 * (x * y - z * w)) * s.y;
  m(1, 1) = (1 - 2 * (x * x + z * z)) * s.y;
  m(2, 1) = (2 * (y * z + x * w)) * s.y;
  m(0, 2) = (2 * (x * z + y * w)) * s.z;
  m(1, 2) = (2 * (y * z - x * w)) * s.z;
  m(2, 2) = (1 - 2 * (x * x + y * y)) * s.z;
  m(0, 3) = t.x;
  m(1, 3) = t.y;
  m(2, 3) = t.z;
  return m;
}

Vec3 transform_point(const Mat4& m, const Vec3& p) {
  return {m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2) * p.z + m(0, 3),
          m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2) * p.z + m(1, 3),
          m(2, 0) * p.x + m(2, 1) * p.y + m(2, 2) * p.z + m(2, 3)};
}

Mat4 affine_inverse(const Mat4& m) {
  // Inverse of the 3x3 part by cofactors, then -R^-1 t.
  const double a = m(0, 0), b = m(0, 1), c = m(0, 2);
  const double d = m(1, 0), e = m(1, 1), f = m(1, 2);
  const double g = m(2, 0), h = m(2, 1), i = m(2, 2);
  const double det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
  Mat4 r;
  if (det == 0) return r;
  const double inv = 1.0 / det;
  r(0, 0) = (e * i - f * h) * inv;
  r(0, 1) = (c * h - b * i) * inv;
  r(0, 2) = (b * f - c * e) * inv;
  r(1, 0) = (f * g - d * i) * inv;
  r(1, 1) = (a * i - c * g) * inv;
  r(1, 2) = (c * d - a * f) * inv;
  r(2, 0) = (d * h - e * g) * inv;
  r(2, 1) = (b * g - a * h) * inv;
  r(2, 2) = (a * e - b * d) * inv;
  for (int row = 0; row < 3; ++row) {
    r(row, 3) = -(r(row, 0) * m(0, 3) + r(row, 1) * m(1, 3) + r(row, 2) * m(2, 3));
  }
  return r;
}

Quat normalize(const Quat& q) {
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (n == 0) return {};
  return {q.x / n, q.y / n, q.z / n, q.w / n};
}

Quat slerp(const Quat& a, const Quat& b_in, double s) {
  Quat b = b_in;
  double dot = a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
  if (dot < 0) {  // the shorter arc
    b = {-b.x, -b.y, -b.z, -b.w};
    dot = -dot;
  }
  if (dot > 0.9995) {  // nearly parallel: normalized lerp avoids 0/0
    return normalize({a.x + s * (b.x - a.x), a.y + s * (b.y - a.y), a.z + s * (b.z - a.z),
                      a.w + s * (b.w - a.w)});
  }
  const double theta0 = std::acos(dot);
  const double theta = s * theta0;
  const double sin_theta = std::sin(theta);
  const double sin_theta0 = std::sin(theta0);
  const double sa = std::cos(theta) - dot * sin_theta / sin_theta0;
  const double sb = sin_theta / sin_theta0;
  return {sa * a.x + sb * b.x, sa * a.y + sb * b.y, sa * a.z + sb * b.z, sa * a.w + sb * b.w};
}

pathkd::Transform to_transform(const Mat4& m) {
  pathkd::Transform t;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 4; ++col) t[row * 4 + col] = static_cast<float>(m(row, col));
  }
  return t;
}

}  // namespace pathkd::anim

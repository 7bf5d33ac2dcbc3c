// Small double-precision vector, quaternion and matrix types for animation.
// Matrices are column-major, as glTF stores them: m[col * 4 + row].
#pragma once

#include <array>

#include "pathkd/types.hpp"

namespace pathkd::anim {

/// A point or direction.
struct Vec3 {
  double x = 0, y = 0, z = 0;
};

/// A rotation quaternion in glTF's order (x, y, z, w).
struct Quat {
  double x = 0, y = 0, z = 0, w = 1;
};

/// A column-major 4x4 matrix, m[col * 4 + row] (glTF's layout).
struct Mat4 {
  std::array<double, 16> m = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  double operator()(int row, int col) const { return m[col * 4 + row]; }
  double& operator()(int row, int col) { return m[col * 4 + row]; }
};

/// a * b (b applied first).
Mat4 operator*(const Mat4& a, const Mat4& b);
/// T * R * S, the glTF node transform from its TRS properties.
Mat4 compose_trs(const Vec3& t, const Quat& r, const Vec3& s);
/// M * (p, 1).
Vec3 transform_point(const Mat4& m, const Vec3& p);
/// Affine inverse (the last row of m is assumed 0 0 0 1).
Mat4 affine_inverse(const Mat4& m);
/// q / |q|; the identity for a zero quaternion.
Quat normalize(const Quat& q);
/// Spherical interpolation along the shorter arc, as the glTF 2.0 specification's
/// reference implementation (appendix "Interpolation") does it.
Quat slerp(const Quat& a, const Quat& b, double s);
/// The engine's row-major 3x4 float transform of an affine matrix.
pathkd::Transform to_transform(const Mat4& m);

}  // namespace pathkd::anim

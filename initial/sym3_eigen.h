// Closed-form (trigonometric) smallest eigenvalue of a symmetric 3x3 matrix, templated so
// that Ceres Jets differentiate through it. Edge cases: all eigenvalues equal, the cosine
// argument outside [-1, 1] by round-off, a repeated smallest pair (r -> +1: kink, derivative
// taken at the clamped value) and a repeated largest pair (r -> -1: series expansion, smooth).
#pragma once

#include <cmath>

namespace vins::initial {

/// Smallest eigenvalue of [[a00 a01 a02] [a01 a11 a12] [a02 a12 a22]] (closed form).
template <typename T>
T smallest_eigenvalue_sym3(const T& a00, const T& a01, const T& a02, const T& a11, const T& a12,
                           const T& a22) {
  using std::acos;
  using std::cos;
  using std::sqrt;
  const T q = (a00 + a11 + a22) / 3.0;
  const T b00 = a00 - q;
  const T b11 = a11 - q;
  const T b22 = a22 - q;
  const T p1 = a01 * a01 + a02 * a02 + a12 * a12;
  const T p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1;
  const T scale2 = a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * p1;
  // All three eigenvalues equal (to round-off): the matrix is q * I.
  if (!(p2 > 1e-28 * scale2) || !(p2 > 1e-300)) return q;
  const T p = sqrt(p2 / 6.0);
  const T det =
      b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02);
  const T r = det / (2.0 * p * p * p);
  constexpr double kTwoPiThird = 2.0943951023931954923;
  if (r >= 1.0 - 1e-12) {
    // Two smallest eigenvalues equal: lambda_min = q - p (phi = 0).
    return q - p;
  }
  const T x = 1.0 + r;  // distance from the repeated-largest case r = -1
  if (x < 1e-4) {
    // acos is singular at -1 but lambda_min = q - 2 p cos(acos(-r) / 3) is smooth there:
    // cos(acos(1 - x) / 3) = 1 - x / 9 - 4 x^2 / 243 + O(x^3).
    return q - 2.0 * p * (1.0 - x / 9.0 - 4.0 * x * x / 243.0);
  }
  const T phi = acos(r) / 3.0;
  return q + 2.0 * p * cos(phi + kTwoPiThird);
}

}  // namespace vins::initial

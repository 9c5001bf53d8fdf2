// SO(3) tools of Forster et al. section II (eqs. 1-11): hat/vee, Exp/Log, the right Jacobian and its
// inverse. Exp and J_r are inline: they sit in the per-sample preintegration loop.
#pragma once
#include <cmath>

#include "previo/geometry/types.h"

namespace previo {

// [w]x, eq. (1).
inline Mat3 hat(const Vec3& w) {
  Mat3 W;
  W << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return W;
}

// Inverse of hat; takes the antisymmetric part, so it is exact on skew matrices.
inline Vec3 vee(const Mat3& W) {
  return Vec3(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)) * 0.5;
}

// Exp: R^3 -> SO(3), Rodrigues, eq. (3). sin(t)/t and 2 sin^2(t/2)/t^2 are accurate for all t > 0;
// below 1e-8 the second-order Taylor series is exact to double precision.
inline Mat3 expSO3(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  double a, b;  // R = I + a [phi]x + b [phi]x^2
  if (t2 < 1e-16) {
    a = 1.0 - t2 / 6.0;
    b = 0.5 - t2 / 24.0;
  } else {
    const double t = std::sqrt(t2);
    const double s = std::sin(0.5 * t);
    a = std::sin(t) / t;
    b = 2.0 * s * s / t2;
  }
  const double x = phi.x(), y = phi.y(), z = phi.z();
  Mat3 R;
  // I + a W + b W W, written out (W W = phi phi^T - t2 I).
  R << 1.0 + b * (x * x - t2), b * x * y - a * z, b * x * z + a * y,
       b * x * y + a * z, 1.0 + b * (y * y - t2), b * y * z - a * x,
       b * x * z - a * y, b * y * z + a * x, 1.0 + b * (z * z - t2);
  return R;
}

// Log: SO(3) -> R^3, eq. (5), through the unit quaternion (Shepperd's method inside Eigen), which
// stays accurate near angle 0 and near pi where the trace formula loses all digits.
Vec3 logSO3(const Mat3& R);

// Right Jacobian J_r(phi), eq. (8): Exp(phi + d) ~= Exp(phi) Exp(J_r(phi) d).
inline Mat3 rightJacobian(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  double a, b;  // J_r = I - a [phi]x + b [phi]x^2
  if (t2 < 1e-4) {
    a = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
    b = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  } else {
    const double t = std::sqrt(t2);
    a = (1.0 - std::cos(t)) / t2;
    b = (t - std::sin(t)) / (t2 * t);
  }
  const Mat3 W = hat(phi);
  return Mat3::Identity() - a * W + b * W * W;
}

// Inverse right Jacobian, eq. (9): Log(Exp(phi) Exp(d)) ~= phi + J_r^{-1}(phi) d. Singular at |phi| = 2 pi.
inline Mat3 rightJacobianInverse(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  double b;  // J_r^{-1} = I + 1/2 [phi]x + b [phi]x^2
  if (t2 < 1e-4) {
    b = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  } else {
    const double t = std::sqrt(t2);
    b = 1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  }
  const Mat3 W = hat(phi);
  return Mat3::Identity() + 0.5 * W + b * W * W;
}

// Exp(phi) and J_r(phi) together, sharing the trigonometry (the preintegration step needs both).
inline void expAndRightJacobian(const Vec3& phi, Mat3* R, Mat3* Jr) {
  const double t2 = phi.squaredNorm();
  double a, b, c;  // Exp = I + a W + b W^2,  J_r = I - b W + c W^2
  if (t2 < 1e-4) {
    a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0;
    b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
    c = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  } else {
    const double t = std::sqrt(t2);
    const double s = std::sin(0.5 * t);
    a = std::sin(t) / t;
    b = 2.0 * s * s / t2;
    c = (1.0 - a) / t2;
  }
  const Mat3 W = hat(phi);
  const Mat3 W2 = phi * phi.transpose() - t2 * Mat3::Identity();  // [phi]x^2
  *R = Mat3::Identity() + a * W + b * W2;
  *Jr = Mat3::Identity() - b * W + c * W2;
}

// Projects a near-rotation matrix onto SO(3) (SVD), for matrices read from files or accumulated.
Mat3 nearestRotation(const Mat3& M);

}  // namespace previo

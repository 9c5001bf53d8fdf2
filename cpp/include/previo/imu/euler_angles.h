// Euler angles of Liu's report, appendix A: A = (alpha, beta, gamma), R(A) = R_x(alpha) R_y(beta) R_z(gamma)
// with the frame (passive) elementary rotations printed there, so R(A) maps navigation coordinates to
// body coordinates: R(A) = R_WB^T. The rotation-rate matrix E(A) of A.2 maps Euler-angle rates to the
// body angular velocity, omega_B = E(A) dA/dt (derived in docs/liu.md; Liu's Algorithm 1 needs E^{-1}).
// det E = cos(beta): the parametrization is singular (gimbal lock) at beta = +-90 deg.
#pragma once
#include <stdexcept>
#include <string>

#include "previo/geometry/types.h"

namespace previo {

// Raised wherever an Euler-angle quantity is requested within the gimbal-lock margin.
class GimbalLockError : public std::domain_error {
 public:
  explicit GimbalLockError(const std::string& what) : std::domain_error(what) {}
};

// Default margin: |cos(beta)| below this (|beta| > 87.1 deg) counts as gimbal lock.
constexpr double kDefaultMinCosBeta = 0.05;

// R(A) = R_x(alpha) R_y(beta) R_z(gamma), appendix A.1.
Mat3 eulerToRotation(const Vec3& A);
// Inverse of eulerToRotation with beta in [-pi/2, pi/2], alpha and gamma in (-pi, pi]. At gimbal lock
// alpha and gamma are not separable; callers check cos(beta) (eulerCosBeta) first.
Vec3 rotationToEuler(const Mat3& R);
// cos(beta) of the angles of R, without extracting them: sqrt(R00^2 + R01^2).
double eulerCosBeta(const Mat3& R);
// E(A), appendix A.2: omega_B = E(A) dA/dt.
Mat3 eulerRateMatrix(const Vec3& A);
// E(A)^{-1}; throws GimbalLockError if |cos(beta)| < min_cos_beta. `what` names the caller in the message.
Mat3 eulerRateMatrixInverse(const Vec3& A, double min_cos_beta, const char* what);
// Each component wrapped to (-pi, pi].
Vec3 wrapAngles(const Vec3& A);

// First-order perturbation used by every Euler Jacobian here (docs/liu.md):
//   R(A + dA) = Exp(-E(A) dA) R(A) + O(|dA|^2),
// so a right perturbation R_WB <- R_WB Exp(dphi) moves the angles of R_WB^T by dA = E(A)^{-1} dphi.

}  // namespace previo

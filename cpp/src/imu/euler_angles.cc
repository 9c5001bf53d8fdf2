#include "previo/imu/euler_angles.h"

#include <cmath>
#include <sstream>

namespace previo {

Mat3 eulerToRotation(const Vec3& A) {
  const double ca = std::cos(A.x()), sa = std::sin(A.x());
  const double cb = std::cos(A.y()), sb = std::sin(A.y());
  const double cg = std::cos(A.z()), sg = std::sin(A.z());
  Mat3 Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, ca, sa, 0, -sa, ca;
  Ry << cb, 0, -sb, 0, 1, 0, sb, 0, cb;
  Rz << cg, sg, 0, -sg, cg, 0, 0, 0, 1;
  return Rx * Ry * Rz;
}

// R = [[cb cg, cb sg, -sb], [.., .., sa cb], [.., .., ca cb]] (docs/liu.md, appendix A.1 expanded).
Vec3 rotationToEuler(const Mat3& R) {
  const double cb = eulerCosBeta(R);
  return Vec3(std::atan2(R(1, 2), R(2, 2)), std::atan2(-R(0, 2), cb), std::atan2(R(0, 1), R(0, 0)));
}

double eulerCosBeta(const Mat3& R) { return std::hypot(R(0, 0), R(0, 1)); }

// Columns e_x, R_x(alpha) e_y, R_x(alpha) R_y(beta) e_z (docs/liu.md).
Mat3 eulerRateMatrix(const Vec3& A) {
  const double ca = std::cos(A.x()), sa = std::sin(A.x());
  const double cb = std::cos(A.y()), sb = std::sin(A.y());
  Mat3 E;
  E << 1, 0, -sb, 0, ca, cb * sa, 0, -sa, cb * ca;
  return E;
}

Mat3 eulerRateMatrixInverse(const Vec3& A, double min_cos_beta, const char* what) {
  const double ca = std::cos(A.x()), sa = std::sin(A.x());
  const double cb = std::cos(A.y()), sb = std::sin(A.y());
  if (!(std::abs(cb) >= min_cos_beta)) {
    std::ostringstream os;
    os << what << ": Euler angles in gimbal lock (beta = " << A.y() * 180.0 / M_PI << " deg, |cos beta| = "
       << std::abs(cb) << " < " << min_cos_beta << "); the Euler parametrization is singular there";
    throw GimbalLockError(os.str());
  }
  Mat3 Ei;
  Ei << cb, sa * sb, ca * sb, 0, ca * cb, -sa * cb, 0, sa, ca;
  return Ei / cb;
}

Vec3 wrapAngles(const Vec3& A) {
  Vec3 out;
  for (int k = 0; k < 3; ++k) out[k] = std::remainder(A[k], 2.0 * M_PI);
  return out;
}

}  // namespace previo

#include "previo/geometry/so3.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace previo {

Vec3 logSO3(const Mat3& R) {
  Eigen::Quaterniond q(R);
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // angle in [0, pi]
  const Vec3 v = q.vec();
  const double s = v.norm();  // sin(t/2)
  const double w = q.w();     // cos(t/2)
  if (s < 1e-8) {
    // t = 2 atan2(s, w) ~ 2 s / w (1 - s^2 / (3 w^2)); w ~ 1 here.
    return v * (2.0 / w) * (1.0 - s * s / (3.0 * w * w));
  }
  return v * (2.0 * std::atan2(s, w) / s);
}

Mat3 nearestRotation(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace previo

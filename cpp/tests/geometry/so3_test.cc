#include "previo/geometry/so3.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "../testing/numerical.h"

namespace previo {
namespace {

std::vector<Vec3> samples() {
  std::mt19937 rng(7);
  std::normal_distribution<double> n;
  std::vector<Vec3> out;
  for (double angle : {0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.1, 1.0, 2.0, 3.0, M_PI - 1e-3, M_PI - 1e-6}) {
    for (int k = 0; k < 20; ++k) {
      const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
      out.push_back(angle * axis);
    }
  }
  return out;
}

TEST(SO3, HatVee) {
  const Vec3 w(0.3, -1.2, 2.5), u(-0.7, 0.1, 0.4);
  EXPECT_TRUE(vee(hat(w)).isApprox(w, 1e-15));
  EXPECT_TRUE((hat(w) * u).isApprox(w.cross(u), 1e-15));
  EXPECT_TRUE((hat(w) + hat(w).transpose()).isZero(0.0));
}

TEST(SO3, ExpIsRotationAndMatchesAngleAxis) {
  for (const Vec3& phi : samples()) {
    const Mat3 R = expSO3(phi);
    EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    const double t = phi.norm();
    const Mat3 ref = t > 0 ? Eigen::AngleAxisd(t, phi / t).toRotationMatrix() : Mat3::Identity();
    EXPECT_LT((R - ref).norm(), 1e-14) << phi.transpose();
  }
}

TEST(SO3, LogExpRoundTripIncludingNearZeroAndNearPi) {
  for (const Vec3& phi : samples()) {
    const Vec3 back = logSO3(expSO3(phi));
    EXPECT_LT((back - phi).norm(), 1e-14 * std::max(phi.norm(), 1e-6)) << phi.transpose();
  }
  // Relative accuracy at tiny angles (the trace formula returns 0 here).
  const Vec3 tiny(1e-9, -2e-9, 3e-9);
  EXPECT_LT((logSO3(expSO3(tiny)) - tiny).norm() / tiny.norm(), 1e-12);
}

TEST(SO3, ExpLogRoundTripOnRotations) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  for (int k = 0; k < 200; ++k) {
    const Mat3 R = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
    EXPECT_LT((expSO3(logSO3(R)) - R).norm(), 1e-14);
    EXPECT_LE(logSO3(R).norm(), M_PI + 1e-15);
  }
}

TEST(SO3, RightJacobianMatchesCentralDifferences) {
  for (const Vec3& phi : samples()) {
    if (phi.norm() > 3.0) continue;  // J_r^{-1} grows as 1/|pi - t|; covered below up to 3 rad
    // Log(Exp(phi)^T Exp(phi + d)) ~= J_r(phi) d  (Forster eq. 7).
    const Mat3 R0 = expSO3(phi);
    const Mat3 Jnum = testing::numericalJacobian<3, 3>(
        [&](const Vec3& d) -> Vec3 { return logSO3(R0.transpose() * expSO3(phi + d)); });
    EXPECT_LT((rightJacobian(phi) - Jnum).norm(), 1e-8) << phi.transpose();
    // Log(Exp(phi) Exp(d)) ~= phi + J_r^{-1}(phi) d  (eq. 9).
    const Mat3 Jinv_num = testing::numericalJacobian<3, 3>(
        [&](const Vec3& d) -> Vec3 { return logSO3(R0 * expSO3(d)); });
    EXPECT_LT((rightJacobianInverse(phi) - Jinv_num).norm(), 1e-7 * (1.0 + Jinv_num.norm())) << phi.transpose();
    EXPECT_LT((rightJacobian(phi) * rightJacobianInverse(phi) - Mat3::Identity()).norm(), 1e-12);
  }
}

TEST(SO3, ExpAndRightJacobianTogetherAgreeWithSeparateFunctions) {
  for (const Vec3& phi : samples()) {
    Mat3 R, Jr;
    expAndRightJacobian(phi, &R, &Jr);
    EXPECT_LT((R - expSO3(phi)).norm(), 1e-15);
    EXPECT_LT((Jr - rightJacobian(phi)).norm(), 1e-15);
  }
}

TEST(SO3, AdjointProperty) {
  // R Exp(phi) R^T = Exp(R phi), eq. (6).
  const Mat3 R = expSO3(Vec3(0.4, -0.2, 1.1));
  const Vec3 phi(0.3, 0.5, -0.8);
  EXPECT_LT((R * expSO3(phi) * R.transpose() - expSO3(R * phi)).norm(), 1e-14);
}

TEST(SO3, NearestRotation) {
  const Mat3 R = expSO3(Vec3(0.4, -0.2, 1.1));
  Mat3 noisy = R;
  noisy(0, 1) += 1e-6;
  const Mat3 P = nearestRotation(noisy);
  EXPECT_NEAR(P.determinant(), 1.0, 1e-14);
  EXPECT_LT((P - R).norm(), 2e-6);
}

}  // namespace
}  // namespace previo

// Euler angles of Liu appendix A, the Euler-angle preintegration (Algorithms 1-3) and its factor
// (eqs. 15-30): identities, Jacobians against central differences, cross-check against the manifold
// preintegration, gimbal-lock detection.
#include <gtest/gtest.h>

#include <random>

#include "../testing/keyframe_factors.h"
#include "../testing/numerical.h"
#include "previo/geometry/so3.h"
#include "previo/imu/euler_imu_factor.h"
#include "previo/imu/preintegrated_imu.h"

namespace previo {
namespace {

std::mt19937 rng(11);
Vec3 randn3(double s) { return testing::randn3(rng, s); }
Vec3 randomAngles(double max_beta) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Vec3(M_PI * u(rng), max_beta * u(rng), M_PI * u(rng));
}
const ImuParams kParams(1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3);

struct Samples {
  std::vector<Vec3> acc, gyro;
  double dt = 0.005;
};
Samples randomSamples(int n, double gyro_scale = 1.0) {
  Samples s;
  for (int k = 0; k < n; ++k) {
    s.acc.push_back(randn3(2.0) + Vec3(0, 0, 9.81));
    s.gyro.push_back(randn3(gyro_scale));
  }
  return s;
}
EulerPreintegratedImu integrateAll(const Samples& s, const Vec3& ba, const Vec3& bg) {
  EulerPreintegratedImu pim(kParams, ba, bg);
  for (std::size_t k = 0; k < s.acc.size(); ++k) pim.integrate(s.acc[k], s.gyro[k], s.dt);
  return pim;
}

TEST(EulerAngles, RotationIsOrthonormalAndRoundTrips) {
  for (int t = 0; t < 100; ++t) {
    const Vec3 A = randomAngles(1.5);
    const Mat3 R = eulerToRotation(A);
    EXPECT_LT((R * R.transpose() - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    EXPECT_LT((rotationToEuler(R) - A).norm(), 1e-11) << A.transpose();
    EXPECT_NEAR(eulerCosBeta(R), std::cos(A.y()), 1e-14);
  }
}

// R(A + dA) = Exp(-E dA) R(A): d Log(R(A + dA) R(A)^T) / d dA = -E, i.e. omega_B = E dA/dt (A.2).
TEST(EulerAngles, RateMatrixIsTheBodyRateOfTheAngles) {
  for (int t = 0; t < 50; ++t) {
    const Vec3 A = randomAngles(1.4);
    const Mat3 R = eulerToRotation(A);
    const Mat3 Jn = testing::numericalJacobian<3, 3>(
        [&](const Vec3& d) -> Vec3 { return logSO3(eulerToRotation(A + d) * R.transpose()); });
    EXPECT_LT((Jn + eulerRateMatrix(A)).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_NEAR(eulerRateMatrix(A).determinant(), std::cos(A.y()), 1e-14);
    EXPECT_LT((eulerRateMatrixInverse(A, 1e-3, "test") * eulerRateMatrix(A) - Mat3::Identity()).norm(), 1e-10);
  }
}

TEST(EulerAngles, InverseRateMatrixReportsGimbalLock) {
  const Vec3 A(0.3, M_PI / 2 - 0.01, -0.2);  // |cos beta| = 0.01
  EXPECT_THROW(eulerRateMatrixInverse(A, kDefaultMinCosBeta, "test"), GimbalLockError);
  EXPECT_THROW(eulerRateMatrixInverse(Vec3(0, -M_PI / 2, 0), kDefaultMinCosBeta, "test"), GimbalLockError);
  EXPECT_NO_THROW(eulerRateMatrixInverse(A, 0.005, "test"));
  try {
    eulerRateMatrixInverse(A, kDefaultMinCosBeta, "where");
  } catch (const GimbalLockError& e) {
    EXPECT_NE(std::string(e.what()).find("where"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("gimbal lock"), std::string::npos);
  }
}

// With the exact zero-order-hold step the Euler deltas are the manifold deltas in other coordinates:
// Delta p, Delta v equal, R(Delta A)^T = Delta R; covariance Sigma_E = T Sigma_M T^T with
// dA = E^{-1} dphi (docs/liu.md); bias Jacobians likewise.
TEST(EulerPreintegration, MatchesManifoldPreintegration) {
  for (int trial = 0; trial < 5; ++trial) {
    const Samples s = randomSamples(60);
    const Vec3 ba = randn3(0.1), bg = randn3(0.01);
    const EulerPreintegratedImu e = integrateAll(s, ba, bg);
    PreintegratedImu m(kParams, ba, bg);
    for (std::size_t k = 0; k < s.acc.size(); ++k) m.integrate(s.acc[k], s.gyro[k], s.dt);
    EXPECT_LT((e.deltaP() - m.deltaP()).norm(), 1e-12);
    EXPECT_LT((e.deltaV() - m.deltaV()).norm(), 1e-12);
    EXPECT_LT((e.deltaRotation() - m.deltaR()).norm(), 1e-12);
    EXPECT_LT((eulerToRotation(e.deltaA()).transpose() - m.deltaR()).norm(), 1e-12);
    EXPECT_NEAR(e.deltaT(), m.deltaT(), 1e-15);
    Mat9 T = Mat9::Zero();  // manifold order [rot, pos, vel] -> Euler order [p, v, A]
    T.block<3, 3>(0, 3).setIdentity();
    T.block<3, 3>(3, 6).setIdentity();
    T.block<3, 3>(6, 0) = eulerRateMatrixInverse(e.deltaA(), 1e-3, "test");
    const Mat9 Cm = T * m.covariance() * T.transpose();
    EXPECT_LT((e.covariance() - Cm).norm() / Cm.norm(), 1e-9);
    const Mat96 Jm = T * m.biasJacobian();
    EXPECT_LT((e.biasJacobian() - Jm).norm() / Jm.norm(), 1e-9);
  }
}

// Bias Jacobian of Algorithm 3 against re-integration with perturbed biases (central differences).
TEST(EulerPreintegration, BiasJacobianMatchesReintegration) {
  const Samples s = randomSamples(40);
  const Vec3 ba = randn3(0.1), bg = randn3(0.01);
  const EulerPreintegratedImu e = integrateAll(s, ba, bg);
  const Eigen::Matrix<double, 9, 6> Jn = testing::numericalJacobian<9, 6>([&](const Vec6& d) -> Vec9 {
    return integrateAll(s, ba + d.head<3>(), bg + d.tail<3>()).delta();
  });
  EXPECT_LT((Jn - e.biasJacobian()).cwiseAbs().maxCoeff() / Jn.cwiseAbs().maxCoeff(), 1e-7);
  // First-order correction: error quadratic in the bias change.
  const Vec3 dba = randn3(0.01), dbg = randn3(0.001);
  const Vec9 exact = integrateAll(s, ba + dba, bg + dbg).delta();
  const Vec9 zeroth_err = exact - e.delta();
  const Vec9 first_err = exact - e.corrected(ba + dba, bg + dbg);
  EXPECT_LT(first_err.norm(), 0.02 * zeroth_err.norm());
}

// Covariance of Algorithm 3 against the noise Jacobians of the whole integration: Sigma = sum_k J_k Q J_k^T,
// J_k = d delta / d (acc_k, gyro_k) by central differences.
TEST(EulerPreintegration, CovarianceMatchesNoiseJacobians) {
  Samples s = randomSamples(20);
  const Vec3 ba = randn3(0.1), bg = randn3(0.01);
  const EulerPreintegratedImu e = integrateAll(s, ba, bg);
  Mat9 C = Mat9::Zero();
  for (std::size_t k = 0; k < s.acc.size(); ++k) {
    const Eigen::Matrix<double, 9, 6> Jk = testing::numericalJacobian<9, 6>([&](const Vec6& d) -> Vec9 {
      Samples p = s;
      p.acc[k] += d.head<3>();
      p.gyro[k] += d.tail<3>();
      return integrateAll(p, ba, bg).delta();
    });
    Vec6 q;
    q << Vec3::Constant(kParams.accel_noise_density * kParams.accel_noise_density / s.dt),
        Vec3::Constant(kParams.gyro_noise_density * kParams.gyro_noise_density / s.dt);
    C += Jk * q.asDiagonal() * Jk.transpose();
  }
  EXPECT_LT((C - e.covariance()).norm() / C.norm(), 1e-6);
}

// Pitching by 90 deg within the interval drives beta of Delta A to +90 deg: integrate() throws and keeps
// the last valid state.
TEST(EulerPreintegration, ReportsGimbalLock) {
  EulerPreintegratedImu e(kParams);
  const Vec3 gyro(0.0, M_PI / 2, 0.0);  // 90 deg/s about body y
  int done = 0;
  bool locked = false;
  for (int k = 0; k < 200 && !locked; ++k) {
    try {
      e.integrate(Vec3(0, 0, 9.81), gyro, 0.005);
      ++done;
    } catch (const GimbalLockError& err) {
      locked = true;
      EXPECT_NE(std::string(err.what()).find("gimbal lock"), std::string::npos);
    }
  }
  ASSERT_TRUE(locked);
  EXPECT_EQ(e.numSamples(), done);
  EXPECT_GE(std::cos(e.deltaA().y()), kDefaultMinCosBeta);
  EXPECT_GT(e.deltaA().y(), 80.0 * M_PI / 180.0);  // locks near +90 deg, not before
  EXPECT_THROW(EulerPreintegratedImu(kParams).integrate(Vec3::Zero(), Vec3::Zero(), 0.0), std::invalid_argument);
  EXPECT_THROW(EulerPreintegratedImu(kParams).integrate(Vec3(NAN, 0, 0), Vec3::Zero(), 0.01), std::invalid_argument);
}

KeyframeState randomState() { return testing::randomKeyframeState(rng); }

TEST(EulerImuFactor, JacobiansMatchCentralDifferences) {
  for (int trial = 0; trial < 10; ++trial) {
    const Samples s = randomSamples(40);
    const EulerPreintegratedImu e = integrateAll(s, randn3(0.1), randn3(0.01));
    const EulerImuFactor f(0, 1, e);
    const KeyframeState xi = randomState();
    KeyframeState xj = randomState();
    xj.nav.R = xi.nav.R * expSO3(randn3(0.5));  // relative rotation away from gimbal lock
    testing::expectFactorJacobians(f, {xi, xj}, 1e-6);
  }
}

// At the states the IMU predicts exactly (manifold prediction, same samples) the residual is zero, also
// after a bias change through the first-order correction evaluated at the linearization bias.
TEST(EulerImuFactor, ZeroResidualAtThePrediction) {
  const Samples s = randomSamples(40);
  const Vec3 ba = randn3(0.1), bg = randn3(0.01);
  const EulerPreintegratedImu e = integrateAll(s, ba, bg);
  PreintegratedImu m(kParams, ba, bg);
  for (std::size_t k = 0; k < s.acc.size(); ++k) m.integrate(s.acc[k], s.gyro[k], s.dt);
  const KeyframeState xi(NavState(expSO3(randn3(1.0)), randn3(1.0), randn3(1.0)), ba, bg);
  const KeyframeState xj(m.predict(xi.nav, ba, bg), ba, bg);
  const EulerImuFactor f(0, 1, e);
  EXPECT_LT(f.evaluate(xi, xj).norm(), 1e-10);
}

TEST(EulerImuFactor, ReportsGimbalLockOfTheStates) {
  const Samples s = randomSamples(20);
  const EulerImuFactor f(0, 1, integrateAll(s, Vec3::Zero(), Vec3::Zero()));
  const KeyframeState xi = randomState();
  KeyframeState xj = xi;
  xj.nav.R = xi.nav.R * expSO3(Vec3(0, M_PI / 2, 0));  // relative pitch of 90 deg
  EXPECT_THROW(f.evaluate(xi, xj), GimbalLockError);
  EXPECT_THROW(EulerImuFactor(0, 1, EulerPreintegratedImu(kParams)), std::invalid_argument);
}

}  // namespace
}  // namespace previo

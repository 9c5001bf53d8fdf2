#include "previo/imu/preintegrated_imu.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "../testing/numerical.h"

namespace previo {
namespace {

struct Sample {
  Vec3 acc, gyro;
  double dt;
};

std::vector<Sample> randomSequence(int n, unsigned seed, double max_rate = 3.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0.002, 0.01);
  std::vector<Sample> out;
  for (int k = 0; k < n; ++k) {
    const Vec3 w = Vec3(g(rng), g(rng), g(rng)).normalized() * max_rate * std::uniform_real_distribution<>(0, 1)(rng);
    out.push_back({Vec3(g(rng), g(rng), 9.81 + g(rng)), w, u(rng)});
  }
  return out;
}

const ImuParams kParams(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3);

PreintegratedImu integrateAll(const std::vector<Sample>& s, const Vec3& ba, const Vec3& bg) {
  PreintegratedImu pim(kParams, ba, bg);
  for (const Sample& x : s) pim.integrate(x.acc, x.gyro, x.dt);
  return pim;
}

TEST(PreintegratedImu, ConstantRateTurnHasClosedForm) {
  PreintegratedImu pim(kParams);
  const Vec3 w(0.0, 0.0, 1.0), acc(0.2, 0.0, 0.0);
  for (int k = 0; k < 100; ++k) pim.integrate(acc, w, 0.01);
  EXPECT_LT((pim.deltaR() - expSO3(Vec3(0, 0, 1.0))).norm(), 1e-14);
  EXPECT_NEAR(pim.deltaT(), 1.0, 1e-14);
  // Zero-order hold: Delta v = sum_k Exp(w k dt) a dt (a rotating body-frame specific force).
  Vec3 dv = Vec3::Zero();
  for (int k = 0; k < 100; ++k) dv += expSO3(w * (0.01 * k)) * acc * 0.01;
  EXPECT_LT((pim.deltaV() - dv).norm(), 1e-14);
}

TEST(PreintegratedImu, BadInputThrowsAndLeavesObjectUnchanged) {
  PreintegratedImu pim(kParams);
  pim.integrate(Vec3(0, 0, 9.81), Vec3(0.1, 0, 0), 0.005);
  const Mat9 cov = pim.covariance();
  const Vec3 dp = pim.deltaP();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3::Zero(), 0.0), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3::Zero(), -1e-3), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3::Zero(), nan), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3::Zero(), inf), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(nan, 0, 9.81), Vec3::Zero(), 0.005), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3(0, inf, 0), 0.005), std::invalid_argument);
  const double acc[6] = {0, 0, 9.81, 0, 0, nan}, gyro[6] = {0, 0, 0, 0, 0, 0}, dt = 0.005;
  EXPECT_THROW(pim.integrateBatch(acc, gyro, &dt, 2, 1), std::invalid_argument);
  EXPECT_EQ(pim.deltaT(), 0.005);
  EXPECT_EQ(pim.deltaP(), dp);
  EXPECT_EQ(pim.covariance(), cov);
  EXPECT_THROW(ImuParams(-1.0, 1.0, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(ImuParams(1.0, 1.0, 1.0, 1.0, 0.0), std::invalid_argument);
}

// Finite but absurd input (dt = 1e200, acc = 1e300, a 1e-300 s step) used to leave inf/NaN deltas: it is
// rejected with the object unchanged; predict and corrected check the bias and the rotation.
TEST(PreintegratedImu, RejectsExtremeFiniteInputAndNonRotations) {
  PreintegratedImu pim(ImuParams(1e-4, 1e-3, 1e-5, 1e-4));
  pim.integrate(Vec3(0, 0, 9.81), Vec3(0, 0, 0.1), 0.005);
  const Vec3 dp = pim.deltaP();
  const Mat9 cov = pim.covariance();
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3::Zero(), 1e200), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3::Zero(), 1e-300), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(1e300, 0, 0), Vec3::Zero(), 0.005), std::invalid_argument);
  EXPECT_THROW(pim.integrate(Vec3(0, 0, 9.81), Vec3(0, 0, 3e4), 0.005), std::invalid_argument);
  EXPECT_EQ(pim.deltaP(), dp);
  EXPECT_EQ(pim.covariance(), cov);
  EXPECT_TRUE(pim.covariance().allFinite());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(pim.corrected(Vec3(nan, 0, 0), Vec3::Zero()), std::invalid_argument);
  EXPECT_THROW(pim.predict(NavState(Mat3::Identity(), Vec3::Zero(), Vec3::Zero()), Vec3::Zero(), Vec3(0, nan, 0)),
               std::invalid_argument);
  EXPECT_THROW(pim.predict(NavState(2.0 * Mat3::Identity(), Vec3::Zero(), Vec3::Zero()), Vec3::Zero(), Vec3::Zero()),
               std::invalid_argument);
  EXPECT_THROW(pim.predict(NavState(Vec3(1, 1, -1).asDiagonal(), Vec3::Zero(), Vec3::Zero()), Vec3::Zero(),
                           Vec3::Zero()),
               std::invalid_argument);
  EXPECT_NO_THROW(pim.predict(NavState(Mat3::Identity(), Vec3::Zero(), Vec3::Zero()), Vec3::Zero(), Vec3::Zero()));
  EXPECT_THROW(ImuParams(1e200, 1e-3, 1e-5, 1e-4), std::invalid_argument);
  EXPECT_THROW(ImuParams(1e-4, 1e-3, 1e-5, 1e-4, 1e300), std::invalid_argument);
}

// The bias Jacobians are the true derivatives of the deltas: central differences of re-integration.
TEST(PreintegratedImu, BiasJacobiansMatchReintegration) {
  const auto seq = randomSequence(200, 11, 10.0);
  const Vec3 ba(0.1, -0.2, 0.05), bg(0.01, 0.02, -0.03);
  const PreintegratedImu pim = integrateAll(seq, ba, bg);
  using V6 = Eigen::Matrix<double, 6, 1>;
  const Eigen::Matrix<double, 9, 6> Jnum = testing::numericalJacobian<9, 6>(
      [&](const V6& db) -> Vec9 {
        const PreintegratedImu q = integrateAll(seq, ba + db.head<3>(), bg + db.tail<3>());
        Vec9 r;
        r << logSO3(pim.deltaR().transpose() * q.deltaR()), q.deltaP() - pim.deltaP(), q.deltaV() - pim.deltaV();
        return r;
      },
      1e-5);
  EXPECT_LT((pim.biasJacobian() - Jnum).norm(), 1e-6 * Jnum.norm()) << "\n" << pim.biasJacobian() << "\n\n" << Jnum;
}

// The covariance equals sum_k G_k Q_k G_k^T, where G_k is the derivative of the final preintegration
// errors [Log(dR^T dR~), dp~ - dp, dv~ - dv] with respect to the noise on sample k (central differences),
// and Q_k = diag(sg^2 I, sa^2 I) / dt_k: an independent check of the A, B recursion.
TEST(PreintegratedImu, CovarianceEqualsNoisePropagatedByCentralDifferences) {
  const auto seq = randomSequence(40, 5, 8.0);
  const PreintegratedImu pim = integrateAll(seq, Vec3::Zero(), Vec3::Zero());
  Mat9 cov = Mat9::Zero();
  using V6 = Eigen::Matrix<double, 6, 1>;
  for (std::size_t k = 0; k < seq.size(); ++k) {
    const Eigen::Matrix<double, 9, 6> G = testing::numericalJacobian<9, 6>(
        [&](const V6& eta) -> Vec9 {
          auto s = seq;
          s[k].gyro += eta.head<3>();
          s[k].acc += eta.tail<3>();
          const PreintegratedImu q = integrateAll(s, Vec3::Zero(), Vec3::Zero());
          Vec9 r;
          r << logSO3(pim.deltaR().transpose() * q.deltaR()), q.deltaP() - pim.deltaP(), q.deltaV() - pim.deltaV();
          return r;
        },
        1e-5);
    V6 q;
    const double sg2 = kParams.gyro_noise_density * kParams.gyro_noise_density / seq[k].dt;
    const double sa2 = kParams.accel_noise_density * kParams.accel_noise_density / seq[k].dt;
    q << sg2, sg2, sg2, sa2, sa2, sa2;
    cov += G * q.asDiagonal() * G.transpose();
  }
  EXPECT_LT((pim.covariance() - cov).norm(), 1e-6 * cov.norm());
  EXPECT_LT((pim.covariance() - pim.covariance().transpose()).norm(), 1e-15 * cov.norm());
}

TEST(PreintegratedImu, FirstOrderBiasUpdateErrorIsSecondOrder) {
  const auto seq = randomSequence(200, 2, 5.0);
  const PreintegratedImu pim = integrateAll(seq, Vec3::Zero(), Vec3::Zero());
  const Vec3 dir_a = Vec3(1, -2, 0.5).normalized(), dir_g = Vec3(-0.3, 1, 2).normalized();
  double prev = 0.0;
  for (double h : {0.04, 0.02, 0.01}) {
    const PreintegratedImu q = integrateAll(seq, h * dir_a, h * dir_g);
    const ImuDeltas c = pim.corrected(h * dir_a, h * dir_g);
    const double err = logSO3(q.deltaR().transpose() * c.R).norm() + (q.deltaV() - c.v).norm() +
                       (q.deltaP() - c.p).norm();
    if (prev > 0) EXPECT_NEAR(prev / err, 4.0, 0.5) << "halving |db| must quarter the error";
    prev = err;
  }
}

TEST(PreintegratedImu, PredictMatchesSequentialKinematics) {
  // With noise-free held samples the preintegrated prediction equals step-by-step integration of
  // R, p, v in the world frame (eq. 24), from any initial state.
  const auto seq = randomSequence(300, 9, 4.0);
  const Vec3 ba(0.05, 0.02, -0.1), bg(-0.01, 0.03, 0.02);
  const NavState x0(expSO3(Vec3(0.3, -0.4, 1.2)), Vec3(1, 2, 3), Vec3(0.5, -1, 0.2));
  NavState x = x0;
  const Vec3 g = kParams.gravityVector();
  for (const Sample& s : seq) {
    const Vec3 a = x.R * (s.acc - ba) + g;
    x.p += x.v * s.dt + 0.5 * a * s.dt * s.dt;
    x.v += a * s.dt;
    x.R = x.R * expSO3((s.gyro - bg) * s.dt);
  }
  const NavState pred = integrateAll(seq, ba, bg).predict(x0, ba, bg);
  EXPECT_LT(x.local(pred).norm(), 1e-11);
}

}  // namespace
}  // namespace previo

// The fast recursion of PreintegratedImu (frame-i rotation error, in-place updates, docs/preintegration.md)
// step by step against a slow reference written from Forster et al. directly: the deltas by the naive
// per-sample products of eq. (26), the covariance by Sigma <- A Sigma A^T + B Q B^T with the dense 9x9 A and
// 9x6 B of the right-perturbation error propagation (appendix A, order [dphi, dp, dv]), the bias Jacobians
// by their recursion (appendix B). And the Jacobian of the first-order bias update of eq. (36) against
// central differences.
#include <gtest/gtest.h>

#include <random>

#include "../testing/numerical.h"
#include "previo/imu/preintegrated_imu.h"

namespace previo {
namespace {

const ImuParams kParams(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3);

struct Reference {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero(), v = Vec3::Zero();
  Mat9 cov = Mat9::Zero();
  Mat3 R_bg = Mat3::Zero(), p_ba = Mat3::Zero(), p_bg = Mat3::Zero(), v_ba = Mat3::Zero(), v_bg = Mat3::Zero();

  void step(const Vec3& a, const Vec3& w, double dt) {  // a, w: bias-corrected sample
    const Mat3 dRk = expSO3(w * dt), Jr = rightJacobian(w * dt), I = Mat3::Identity();
    Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
    Eigen::Matrix<double, 9, 6> B = Eigen::Matrix<double, 9, 6>::Zero();  // noise [eta_g, eta_a]
    A.block<3, 3>(0, 0) = dRk.transpose();
    A.block<3, 3>(3, 0) = -0.5 * R * hat(a) * dt * dt;
    A.block<3, 3>(3, 6) = I * dt;
    A.block<3, 3>(6, 0) = -R * hat(a) * dt;
    B.block<3, 3>(0, 0) = Jr * dt;
    B.block<3, 3>(3, 3) = 0.5 * R * dt * dt;
    B.block<3, 3>(6, 3) = R * dt;
    Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
    Q.topLeftCorner<3, 3>() = I * kParams.gyro_noise_density * kParams.gyro_noise_density / dt;
    Q.bottomRightCorner<3, 3>() = I * kParams.accel_noise_density * kParams.accel_noise_density / dt;
    cov = A * cov * A.transpose() + B * Q * B.transpose();
    p_ba = p_ba + v_ba * dt - 0.5 * R * dt * dt;
    p_bg = p_bg + v_bg * dt - 0.5 * R * hat(a) * R_bg * dt * dt;
    v_ba = v_ba - R * dt;
    v_bg = v_bg - R * hat(a) * R_bg * dt;
    R_bg = dRk.transpose() * R_bg - Jr * dt;
    p = p + v * dt + 0.5 * R * a * dt * dt;
    v = v + R * a * dt;
    R = R * dRk;
  }
};

double rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / std::max(1.0, b.norm()); }

TEST(PreintegrationReference, FastRecursionMatchesSlowReferenceAtEveryStep) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  const Vec3 ba(0.1, -0.05, 0.2), bg(0.02, -0.01, 0.03);
  PreintegratedImu pim(kParams, ba, bg);
  Reference ref;
  double worst = 0.0;
  for (int k = 0; k < 400; ++k) {
    const Vec3 acc(g(rng), g(rng), 9.81 + 2.0 * g(rng)), gyro = 2.0 * Vec3(g(rng), g(rng), g(rng));
    const double dt = 0.002 + 0.008 * std::uniform_real_distribution<>(0, 1)(rng);
    pim.integrate(acc, gyro, dt);
    ref.step(acc - ba, gyro - bg, dt);
    Mat96 Jb;
    Jb << Mat3::Zero(), ref.R_bg, ref.p_ba, ref.p_bg, ref.v_ba, ref.v_bg;
    const double e = std::max({rel(pim.deltaR(), ref.R), rel(pim.deltaP(), ref.p), rel(pim.deltaV(), ref.v),
                               (pim.covariance() - ref.cov).norm() / ref.cov.norm(), rel(pim.biasJacobian(), Jb)});
    worst = std::max(worst, e);
    ASSERT_LT(e, 1e-11) << "step " << k;
  }
  RecordProperty("worst_relative_difference", std::to_string(worst));
}

TEST(PreintegrationReference, CorrectedDeltasJacobianMatchesCentralDifferences) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  PreintegratedImu pim(kParams, Vec3(0.1, 0.0, -0.1), Vec3(0.01, 0.02, 0.0));
  for (int k = 0; k < 100; ++k)
    pim.integrate(Vec3(g(rng), g(rng), 9.81 + g(rng)), 3.0 * Vec3(g(rng), g(rng), g(rng)), 0.005);
  using V6 = Eigen::Matrix<double, 6, 1>;
  for (const V6& b0 : {V6(V6::Zero()), V6((V6() << 0.05, -0.02, 0.03, 0.02, -0.03, 0.01).finished())}) {
    const Vec3 ba = pim.biasAcc() + b0.head<3>(), bg = pim.biasGyro() + b0.tail<3>();
    Mat96 J;
    const ImuDeltas c = pim.corrected(ba, bg, &J);
    const Mat96 Jnum = testing::numericalJacobian<9, 6>(
        [&](const V6& d) -> Vec9 {
          const ImuDeltas q = pim.corrected(ba + d.head<3>(), bg + d.tail<3>());
          Vec9 r;
          r << logSO3(c.R.transpose() * q.R), q.p - c.p, q.v - c.v;
          return r;
        },
        1e-6);
    EXPECT_LT((J - Jnum).norm(), 1e-7 * Jnum.norm()) << "\n" << J << "\n\n" << Jnum;
  }
}

}  // namespace
}  // namespace previo

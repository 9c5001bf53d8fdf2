// Naive full-rate VIN residuals (Liu eqs. 31-33, exact zero-order-hold form): Jacobians against central
// differences on the manifold, zero residual on exact samples, whitening by the discrete noise.
#include <gtest/gtest.h>

#include <random>

#include "../testing/keyframe_factors.h"
#include "../testing/numerical.h"
#include "previo/geometry/so3.h"
#include "previo/naive/naive_imu_factor.h"

namespace previo {
namespace {

std::mt19937 rng(5);
Vec3 randn3(double s) { return testing::randn3(rng, s); }
const ImuParams kParams(1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3);

KeyframeState randomState() { return testing::randomKeyframeState(rng); }

TEST(NaiveImuFactor, JacobiansMatchCentralDifferences) {
  const double dt = 0.005;
  for (int trial = 0; trial < 10; ++trial) {
    const KeyframeState xk = randomState();
    KeyframeState xk1 = randomState();
    xk1.nav.R = xk.nav.R * expSO3(randn3(0.05));
    const NaiveImuFactor f(0, 1, randn3(3.0), randn3(1.0), dt, kParams, 1e-4);
    std::vector<KeyframeState> xs{xk, xk1};
    std::vector<const KeyframeState*> ptr{&xs[0], &xs[1]};
    FactorResidual r;
    FactorJacobian J[2];
    f.linearize(ptr.data(), &r, J);
    ASSERT_LT((r - f.residual(ptr.data())).norm(), 1e-9 * r.norm());
    for (int k = 0; k < 2; ++k) {
      const KeyframeState x0 = xs[k];
      FactorJacobian Ju;
      f.evaluate(xs[0], xs[1], k == 0 ? &Ju : nullptr, k == 1 ? &Ju : nullptr);
      const Eigen::Matrix<double, 9, 15> Jn = testing::numericalJacobian<9, 15>([&](const Vec15& d) -> Vec9 {
        xs[k] = x0.retract(d);
        const Vec9 out = f.evaluate(xs[0], xs[1]);
        xs[k] = x0;
        return out;
      });
      const double scale = std::max(1.0, Jn.cwiseAbs().maxCoeff());
      EXPECT_LT((Jn - Eigen::MatrixXd(Ju)).cwiseAbs().maxCoeff() / scale, 1e-7) << "key " << k << "\n"
                                                                                 << Jn << "\n\n" << Ju;
      EXPECT_LT((Eigen::MatrixXd(J[k]) - f.sqrtInformation() * Eigen::MatrixXd(Ju)).norm(),
                1e-9 * Ju.norm() * f.sqrtInformation().maxCoeff());
    }
  }
}

// States stepped by the zero-order-hold model (Forster eq. 24) from the same sample: all three rows vanish.
TEST(NaiveImuFactor, ZeroResidualOnExactSamples) {
  const double dt = 0.005;
  const Vec3 g = kParams.gravityVector();
  for (int trial = 0; trial < 10; ++trial) {
    const KeyframeState xk = randomState();
    const Vec3 acc = randn3(3.0), gyro = randn3(2.0);
    const Vec3 a_W = xk.nav.R * (acc - xk.ba) + g;
    const NavState n1(xk.nav.R * expSO3((gyro - xk.bg) * dt), xk.nav.p + xk.nav.v * dt + 0.5 * a_W * dt * dt,
                      xk.nav.v + a_W * dt);
    const NaiveImuFactor f(0, 1, acc, gyro, dt, kParams);
    EXPECT_LT(f.evaluate(xk, KeyframeState(n1, xk.ba, xk.bg)).norm(), 1e-10);
  }
}

TEST(NaiveImuFactor, WhitensByTheDiscreteNoiseAndRejectsBadInput) {
  const double dt = 0.01;
  const NaiveImuFactor f(0, 1, Vec3::Zero(), Vec3::Zero(), dt, kParams, 2e-6);
  EXPECT_NEAR(f.sqrtInformation()(0, 0), std::sqrt(dt) / kParams.gyro_noise_density, 1e-9);
  EXPECT_NEAR(f.sqrtInformation()(3, 3), std::sqrt(dt) / kParams.accel_noise_density, 1e-9);
  EXPECT_NEAR(f.sqrtInformation()(6, 6), 1.0 / 2e-6, 1e-6);
  EXPECT_THROW(NaiveImuFactor(0, 1, Vec3::Zero(), Vec3::Zero(), 0.0, kParams), std::invalid_argument);
  EXPECT_THROW(NaiveImuFactor(0, 1, Vec3(NAN, 0, 0), Vec3::Zero(), dt, kParams), std::invalid_argument);
  EXPECT_THROW(NaiveImuFactor(0, 1, Vec3::Zero(), Vec3::Zero(), dt, kParams, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace previo

// Analytic Jacobians of the keyframe factors and of the projection against central differences on the
// manifold (right perturbations, graph/keyframe_state.h), at random states.
#include <gtest/gtest.h>

#include <random>

#include "../testing/keyframe_factors.h"
#include "previo/graph/prior_factor.h"
#include "previo/imu/bias_factor.h"
#include "previo/imu/imu_factor.h"
#include "previo/vision/projection.h"

namespace previo {
namespace {

std::mt19937 rng(7);
Vec3 randn3(double s) { return testing::randn3(rng, s); }
KeyframeState randomState() { return testing::randomKeyframeState(rng); }
using testing::expectFactorJacobians;

PreintegratedImu randomPim() {
  ImuParams params(1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3);
  PreintegratedImu pim(params, randn3(0.1), randn3(0.01));
  for (int k = 0; k < 40; ++k) pim.integrate(randn3(2.0) + Vec3(0, 0, 9.81), randn3(0.5), 0.005);
  return pim;
}

TEST(ImuFactor, JacobiansMatchCentralDifferences) {
  for (int trial = 0; trial < 10; ++trial) {
    const PreintegratedImu pim = randomPim();
    ImuFactor f(0, 1, pim);
    // x_j near the prediction so the residual is small, as in a solve, and one far from it.
    KeyframeState xi = randomState();
    KeyframeState xj(pim.predict(xi.nav, xi.ba, xi.bg), xi.ba, xi.bg);
    xj = xj.retract((Vec15() << randn3(0.05), randn3(0.1), randn3(0.1), randn3(0.01), randn3(0.001)).finished());
    expectFactorJacobians(f, {xi, xj}, 1e-5);
    expectFactorJacobians(f, {randomState(), randomState()}, 1e-5);
  }
}

TEST(ImuFactor, ZeroResidualAtPrediction) {
  const PreintegratedImu pim = randomPim();
  ImuFactor f(0, 1, pim);
  KeyframeState xi = randomState();
  xi.ba = pim.biasAcc();
  xi.bg = pim.biasGyro();
  const KeyframeState xj(pim.predict(xi.nav, xi.ba, xi.bg), xi.ba, xi.bg);
  EXPECT_LT(f.evaluate(xi, xj).norm(), 1e-12);
}

TEST(ImuFactor, RejectsEmptyPreintegration) {
  PreintegratedImu pim(ImuParams(1e-3, 1e-2, 1e-4, 1e-3));
  EXPECT_THROW(ImuFactor(0, 1, pim), std::invalid_argument);
}

TEST(BiasRandomWalkFactor, JacobiansAndWhitening) {
  BiasRandomWalkFactor f(0, 1, 0.1, 3e-3, 2e-5);
  expectFactorJacobians(f, {randomState(), randomState()}, 1e-7);
  KeyframeState a, b;
  b.ba = Vec3(3e-3 * std::sqrt(0.1), 0, 0);  // one sigma (eq. 40: Sigma = sigma^2 dt)
  const KeyframeState* xs[2] = {&a, &b};
  EXPECT_NEAR(f.residual(xs).norm(), 1.0, 1e-12);
  EXPECT_THROW(BiasRandomWalkFactor(0, 1, 0.0, 1e-3, 1e-3), std::invalid_argument);
}

TEST(PriorFactor, Jacobians) {
  Mat15 C = Mat15::Random();
  C = C * C.transpose() + Mat15::Identity();
  expectFactorJacobians(PriorFactor::fromCovariance(0, randomState(), C), {randomState()}, 1e-6);
  expectFactorJacobians(PriorFactor::pose(0, randomState(), 0.1, 0.2), {randomState()}, 1e-6);
}

TEST(Projection, JacobiansMatchCentralDifferences) {
  CameraExtrinsics cam;
  cam.R_BC = expSO3(Vec3(0.1, -1.5, 0.2));
  cam.t_BC = Vec3(0.05, -0.02, 0.01);
  for (int trial = 0; trial < 20; ++trial) {
    const NavState x(expSO3(randn3(1.0)), randn3(1.0), Vec3::Zero());
    const Vec3 pC(randn3(1.0).x(), randn3(1.0).y(), 2.0 + std::abs(randn3(1.0).z()));
    const Vec3 pW = x.R * (cam.R_BC * pC + cam.t_BC) + x.p;
    const Vec2 uv = Vec2(0.1, -0.2);
    Projection pr;
    ASSERT_TRUE(project(x, cam, pW, uv, 0.01, &pr));
    const double h = 1e-6;
    Eigen::Matrix<double, 2, 9> Jn;
    for (int c = 0; c < 9; ++c) {
      Vec9 d = Vec9::Zero();
      Vec3 dp = Vec3::Zero();
      if (c < 6) d[c] = h; else dp[c - 6] = h;
      Projection a, b;
      project(x.retract(d), cam, pW + dp, uv, 0.01, &a, ProjectionJacobians::kNone);
      project(x.retract(-d), cam, pW - dp, uv, 0.01, &b, ProjectionJacobians::kNone);
      Jn.col(c) = (a.r - b.r) / (2 * h);
    }
    EXPECT_LT((Jn.leftCols<6>() - pr.J_pose).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((Jn.rightCols<3>() - pr.J_point).cwiseAbs().maxCoeff(), 1e-7);
    Projection q;  // the point's Jacobian alone: the same numbers
    ASSERT_TRUE(project(x, cam, pW, uv, 0.01, &q, ProjectionJacobians::kPoint));
    EXPECT_TRUE(q.J_point == pr.J_point && q.r == pr.r);
  }
}

TEST(Projection, BehindCameraIsReported) {
  Projection pr;
  EXPECT_FALSE(project(NavState(), CameraExtrinsics(), Vec3(0, 0, -1), Vec2::Zero(), 0.01, &pr));
  EXPECT_LT(pr.depth, 0.0);
}

}  // namespace
}  // namespace previo

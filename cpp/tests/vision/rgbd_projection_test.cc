// RGB-D feature model (Liu eqs. 3-9): Jacobians against central differences (right perturbation of the
// pose, additive landmark), (u, v) rows equal to the monocular projection, depth row, cheirality, bad input.
#include <gtest/gtest.h>

#include <random>

#include "../testing/numerical.h"
#include "previo/geometry/so3.h"
#include "previo/vision/rgbd_projection.h"

namespace previo {
namespace {

TEST(RgbdProjection, JacobiansAndAgreementWithProjection) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  auto randn3 = [&](double s) { return Vec3(s * n(rng), s * n(rng), s * n(rng)); };
  CameraExtrinsics cam{expSO3(randn3(0.3)), randn3(0.05)};
  for (int t = 0; t < 20; ++t) {
    const NavState x(expSO3(randn3(1.0)), randn3(1.0), Vec3::Zero());
    const Vec3 p_C(0.5 * n(rng), 0.5 * n(rng), 2.0 + std::abs(n(rng)));
    const Vec3 p_W = x.R * (cam.R_BC * p_C + cam.t_BC) + x.p;
    const Vec3 uvd(p_C.x() / p_C.z() + 0.01, p_C.y() / p_C.z() - 0.02, p_C.z() + 0.1);
    RgbdProjection o;
    ASSERT_TRUE(projectRgbd(x, cam, p_W, uvd, 0.1, &o));
    EXPECT_NEAR(o.depth, p_C.z(), 1e-12);
    EXPECT_LT((o.r - Vec3(-0.01, 0.02, -0.1)).norm(), 1e-12);
    const Eigen::Matrix<double, 3, 6> Jp = testing::numericalJacobian<3, 6>([&](const Vec6& d) -> Vec3 {
      RgbdProjection q;
      Vec9 d9 = Vec9::Zero();
      d9.head<6>() = d;
      projectRgbd(x.retract(d9), cam, p_W, uvd, 0.1, &q);
      return q.r;
    });
    const Mat3 Jl = testing::numericalJacobian<3, 3>([&](const Vec3& d) -> Vec3 {
      RgbdProjection q;
      projectRgbd(x, cam, p_W + d, uvd, 0.1, &q);
      return q.r;
    });
    EXPECT_LT((Jp - o.J_pose).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_LT((Jl - o.J_point).cwiseAbs().maxCoeff(), 1e-8);
    Projection mono;
    ASSERT_TRUE(project(x, cam, p_W, uvd.head<2>(), 0.1, &mono));
    EXPECT_LT((mono.r - o.r.head<2>()).norm(), 1e-12);
    EXPECT_LT((mono.J_pose - o.J_pose.topRows<2>()).norm(), 1e-10);
    EXPECT_LT((mono.J_point - o.J_point.topRows<2>()).norm(), 1e-10);
  }
}

TEST(RgbdProjection, CheiralityAndBadInput) {
  const NavState x;
  const CameraExtrinsics cam;
  RgbdProjection o;
  EXPECT_FALSE(projectRgbd(x, cam, Vec3(0, 0, -1), Vec3(0, 0, 1), 0.1, &o));
  EXPECT_NEAR(o.depth, -1.0, 1e-15);
  EXPECT_THROW(projectRgbd(x, cam, Vec3(0, 0, 1), Vec3(0, 0, 0), 0.1, &o), std::invalid_argument);
  EXPECT_THROW(projectRgbd(x, cam, Vec3(0, 0, 1), Vec3(NAN, 0, 1), 0.1, &o), std::invalid_argument);
}

}  // namespace
}  // namespace previo

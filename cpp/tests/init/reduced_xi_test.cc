#include <gtest/gtest.h>

#include <Eigen/QR>

#include "motion.h"
#include "previo/init/resolvability.h"
#include "previo/init/xi_system.h"

namespace previo {
namespace {

using testing::AnalyticMotion;

// The reduced problem is the dense least squares with the depths minimized out, for any y.
TEST(ReducedXi, EqualsTheDenseProblemWithDepthsEliminated) {
  AnalyticMotion mo;
  CameraExtrinsics cam;
  cam.R_BC = expSO3(Vec3(0.1, 0.2, -0.3));
  cam.t_BC = Vec3(0.03, -0.01, 0.02);
  InitWindow w = mo.window(6, 3, 0.1, cam);
  for (int j = 1; j < 6; ++j) w.frames[j].dS_dba = -0.5 * w.frames[j].t * w.frames[j].t * w.frames[j].R;
  for (bool ab : {false, true}) {
    const XiSystem s = buildXi(w, cam, ab);
    const ReducedXi red = reduceXi(w, cam, ab);
    const int k = ab ? 9 : 6;
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::VectorXd y = Eigen::VectorXd::Random(k) * 3.0;
      const Eigen::MatrixXd Ad = s.Xi.rightCols(s.Xi.cols() - k);
      const Eigen::VectorXd rhs = s.S - s.Xi.leftCols(k) * y;
      const Eigen::VectorXd lam = Ad.colPivHouseholderQr().solve(rhs);
      const double dense = (Ad * lam - rhs).squaredNorm();
      const double reduced = (red.A * y - red.b).squaredNorm() + red.offset;
      EXPECT_NEAR(reduced, dense, 1e-9 * (1 + dense));
      const Eigen::VectorXd X = expandReduced(w, cam, ab, y);
      EXPECT_NEAR(xiCost(w, cam, ab, X), dense, 1e-9 * (1 + dense));
      EXPECT_NEAR((s.Xi * X - s.S).squaredNorm(), dense, 1e-9 * (1 + dense));
    }
  }
}

TEST(ReducedXi, ResolvabilityAgreesWithTheDenseSvd) {
  AnalyticMotion mo;
  struct Case {
    int ni, nf;
    SolutionCount count;
  };
  for (const Case c : {Case{6, 2, SolutionCount::Unique}, Case{5, 1, SolutionCount::Unique},
                       Case{3, 2, SolutionCount::Two}, Case{4, 1, SolutionCount::Two},
                       Case{2, 3, SolutionCount::Infinite}, Case{3, 1, SolutionCount::Infinite}}) {
    const InitWindow w = mo.window(c.ni, c.nf, 0.2);
    const Resolvability dense = analyzeResolvability(buildXi(w, {}, false));
    const Resolvability red = analyzeReducedResolvability(reduceXi(w, {}, false));
    EXPECT_EQ(dense.count, c.count) << c.ni << " " << c.nf;
    EXPECT_EQ(red.count, c.count) << c.ni << " " << c.nf << ": " << red.reason;
    if (c.count != SolutionCount::Infinite) EXPECT_EQ(red.nullity, dense.nullity);
  }
  // constant speed: the null direction has no G part
  mo.c2.setZero();
  mo.c3.setZero();
  EXPECT_EQ(analyzeReducedResolvability(reduceXi(mo.window(5, 2, 0.2), {}, false)).count, SolutionCount::Infinite);
}

}  // namespace
}  // namespace previo

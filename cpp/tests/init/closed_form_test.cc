#include "previo/init/closed_form.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "../testing/numerical.h"
#include "motion.h"
#include "previo/init/xi_system.h"

namespace previo {
namespace {

using testing::AnalyticMotion;

CameraExtrinsics someCamera() {
  CameraExtrinsics cam;
  cam.R_BC = expSO3(Vec3(0.3, -1.2, 0.4));
  cam.t_BC = Vec3(0.05, -0.02, 0.01);
  return cam;
}

TEST(ClosedForm, NoiseFreeUniqueCaseRecoversTheTruthWithCameraTransform) {
  AnalyticMotion mo;
  mo.R0 = expSO3(Vec3(0.2, -0.1, 0.7));
  const CameraExtrinsics cam = someCamera();
  const auto tr = mo.truth(2);
  const ClosedFormResult res = solveClosedForm(mo.window(6, 2, 0.1, cam), cam, {});
  EXPECT_EQ(res.resolvability.count, SolutionCount::Unique);
  ASSERT_GE(res.solutions.size(), 1u);
  const ClosedFormSolution& s = res.solutions.front();
  EXPECT_NEAR(s.G.norm(), 9.81, 1e-12);  // the constraint holds exactly
  EXPECT_LT((s.G - tr.G).norm(), 1e-8);
  EXPECT_LT((s.V - tr.V).norm(), 1e-8);
  for (int i = 0; i < 2; ++i) EXPECT_LT((s.features[i] - tr.F[i]).norm(), 1e-8);
  EXPECT_LT(s.cost, 1e-20);
  EXPECT_TRUE(s.positive_depths);
  // Any other admissible solution has a clearly larger cost.
  for (std::size_t k = 1; k < res.solutions.size(); ++k) EXPECT_GT(res.solutions[k].cost, 1e-8);
}

TEST(ClosedForm, ThreeFramesTwoFeaturesGiveTwoExactSolutions) {
  AnalyticMotion mo;
  const auto tr = mo.truth(2);
  const ClosedFormResult res = solveClosedForm(mo.window(3, 2, 0.2), {}, {});
  EXPECT_EQ(res.resolvability.count, SolutionCount::Two);
  int exact = 0;
  bool has_truth = false;
  for (const auto& s : res.solutions) {
    if (s.cost > 1e-16) continue;
    ++exact;
    has_truth = has_truth || ((s.G - tr.G).norm() < 1e-7 && (s.V - tr.V).norm() < 1e-7);
  }
  EXPECT_EQ(exact, 2);
  EXPECT_TRUE(has_truth);
}

TEST(ClosedForm, GyroBiasJacobianMatchesCentralDifferences) {
  AnalyticMotion mo;
  const CameraExtrinsics cam = someCamera();
  InitWindow w = mo.window(5, 3, 0.1, cam);
  for (int j = 1; j < w.numFrames(); ++j) {  // arbitrary bias Jacobians: the test is of the derivative only
    w.frames[j].dR_dbg = -j * 0.1 * expSO3(Vec3(0.1 * j, 0.3, -0.2));
    w.frames[j].dS_dbg = 0.05 * j * expSO3(Vec3(-0.4, 0.2 * j, 0.1));
  }
  const Vec3 dbg0(0.02, -0.01, 0.03);
  Eigen::VectorXd X = Eigen::VectorXd::LinSpaced(6 + 15, 0.5, 3.0);
  const Eigen::MatrixXd J = xiResidualGyroBiasJacobian(w, cam, false, X, dbg0);
  auto r = [&](const Vec3& d) {
    const XiSystem s = buildXi(w, cam, false, dbg0 + d);
    return Eigen::VectorXd(s.Xi * X - s.S);
  };
  Eigen::MatrixXd Jn(J.rows(), 3);
  const double h = 1e-6;
  for (int k = 0; k < 3; ++k) Jn.col(k) = (r(h * Vec3::Unit(k)) - r(-h * Vec3::Unit(k))) / (2 * h);
  EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-7);
}

std::string errorOf(const InitWindow& w) {
  try {
    solveClosedForm(w, {}, {});
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ClosedForm, BadInputNamesTheFailedCondition) {
  AnalyticMotion mo;
  EXPECT_NE(errorOf(mo.window(2, 3, 0.1)).find("n_i <= 2"), std::string::npos);
  EXPECT_NE(errorOf(mo.window(3, 1, 0.1)).find("N_f = 1"), std::string::npos);
  InitWindow w = mo.window(5, 2, 0.1);
  w.frames[2].bearings[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(errorOf(w).find("frame 2 feature 1: non-finite bearing"), std::string::npos);
  w = mo.window(5, 2, 0.1);
  w.frames[3].bearings.pop_back();
  EXPECT_NE(errorOf(w).find("frame 3 has 1 bearings"), std::string::npos);
  w = mo.window(5, 2, 0.1);
  w.frames[3].t = w.frames[2].t;
  EXPECT_NE(errorOf(w).find("frame 3: time"), std::string::npos);
  w = mo.window(5, 2, 0.1);
  for (int j = 1; j < 5; ++j)  // feature 0 seen along one ray in frame-1 orientation: no parallax
    w.frames[j].bearings[0] = w.frames[j].R.transpose() * w.frames[0].bearings[0];
  EXPECT_NE(errorOf(w).find("feature 0: all bearings parallel"), std::string::npos);
  w = InitWindow{};
  EXPECT_NE(errorOf(w).find("no frames"), std::string::npos);
}

}  // namespace
}  // namespace previo

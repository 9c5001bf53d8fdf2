// RGB-D (u, v, d) observations in the back-end Problem (Liu eqs. 3-9, docs/liu.md "RGB-D"): the reduced
// (Schur-eliminated) system equals central differences of the total cost, a landmark seen once with a
// depth is determined, and bad input is rejected.
#include <gtest/gtest.h>

#include <random>

#include "previo/geometry/so3.h"
#include "previo/graph/levenberg_marquardt.h"
#include "previo/graph/prior_factor.h"
#include "previo/graph/problem.h"

namespace previo {
namespace {

struct Scene {
  std::vector<KeyframeState> poses;
  std::vector<Vec3> points;
  CameraExtrinsics cam;
};

// Three keyframes with cameras looking roughly along world +x at points 3-5 m ahead.
Scene makeScene(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Scene s;
  s.cam = CameraExtrinsics{expSO3(Vec3(0.02, -0.03, 0.01)), Vec3(0.05, -0.01, 0.02)};
  const Mat3 look = (Mat3() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();  // camera z = world x
  for (int k = 0; k < 3; ++k) {
    KeyframeState x;
    x.nav.R = expSO3(Vec3(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng))) * look * s.cam.R_BC.transpose();
    x.nav.p = Vec3(0.1 * n(rng), 0.3 * k, 0.1 * n(rng));
    s.poses.push_back(x);
  }
  for (int i = 0; i < 4; ++i) s.points.push_back(Vec3(3.0 + 2.0 * std::abs(n(rng)), 0.5 * n(rng), 0.5 * n(rng)));
  return s;
}

Vec2 uvOf(const Scene& s, int k, const Vec3& p) {
  const Vec3 c = pointInCamera(s.poses[k].nav, s.cam, p);
  return c.head<2>() / c.z();
}
double depthOf(const Scene& s, int k, const Vec3& p) { return pointInCamera(s.poses[k].nav, s.cam, p).z(); }

// Landmark 0: three views, depth in keyframe 1; 1: one view with depth; 2: two views without depth;
// 3: two views, both with depth. Noise-free (zero residual at the scene).
Problem makeProblem(const Scene& s, LossKind loss) {
  VisionOptions vo;
  vo.loss.kind = loss;
  vo.camera = s.cam;
  vo.model = VisionModel::kLandmark;
  vo.depth_sigma = 0.02;
  Problem p(vo);
  for (const auto& x : s.poses) p.addKeyframe(x);
  const std::vector<std::vector<std::pair<int, bool>>> views = {
      {{0, false}, {1, true}, {2, false}}, {{0, true}}, {{0, false}, {2, false}}, {{1, true}, {2, true}}};
  for (int i = 0; i < 4; ++i) {
    for (const auto& v : views[i]) {
      const Vec2 uv = uvOf(s, v.first, s.points[i]);
      if (v.second)
        p.addObservation(i, v.first, uv, depthOf(s, v.first, s.points[i]));
      else
        p.addObservation(i, v.first, uv);
    }
    p.setLandmarkPoint(i, s.points[i]);
  }
  return p;
}

// The cost as a function of [keyframe tangents (15 each, right perturbation), landmark offsets (3 each)].
double costAt(Problem& p, const std::vector<KeyframeState>& x0, const std::vector<Vec3>& l0, const Eigen::VectorXd& d) {
  const int n = static_cast<int>(x0.size());
  for (int k = 0; k < n; ++k) p.setState(k, x0[k].retract(d.segment<15>(15 * k)));
  for (std::size_t i = 0; i < l0.size(); ++i)
    p.mutableLandmarks().at(static_cast<int>(i)).point = l0[i] + d.segment<3>(15 * n + 3 * i);
  const double c = p.cost();
  for (int k = 0; k < n; ++k) p.setState(k, x0[k]);
  for (std::size_t i = 0; i < l0.size(); ++i) p.mutableLandmarks().at(static_cast<int>(i)).point = l0[i];
  return c;
}

std::vector<Vec3> points(const Problem& p) {
  std::vector<Vec3> out;
  for (int i = 0; i < static_cast<int>(p.landmarks().size()); ++i) out.push_back(p.landmarks().at(i).point);
  return out;
}

TEST(RgbdProblem, ReducedHessianIsTheSchurComplementOfTheCostHessian) {
  const Scene s = makeScene(5);
  Problem p = makeProblem(s, LossKind::kNone);  // plain squares: a robust rho adds O(s / c^2) to differences
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  const double c0 = linearizeDense(p, &H, &g);
  for (const auto& kv : p.landmarks()) ASSERT_EQ(kv.second.status, LandmarkStatus::kActive) << kv.first;
  EXPECT_LT(c0, 1e-20);
  // At zero residual the Gauss-Newton Hessian is the exact Hessian of the cost: central second
  // differences over keyframes and landmarks, then the Schur complement on the points.
  const std::vector<KeyframeState> x0 = p.states();
  const std::vector<Vec3> l0 = points(p);
  const int nx = 45, n = nx + 12;
  const double h = 1e-4;
  Eigen::MatrixXd Hn(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      Eigen::VectorXd a = Eigen::VectorXd::Zero(n), b = Eigen::VectorXd::Zero(n);
      a(i) = h;
      b(j) = h;
      Hn(i, j) = Hn(j, i) =
          (costAt(p, x0, l0, a + b) - costAt(p, x0, l0, a - b) - costAt(p, x0, l0, b - a) + costAt(p, x0, l0, -a - b)) /
          (4.0 * h * h);
    }
  const Eigen::MatrixXd Hll = Hn.bottomRightCorner(12, 12);
  const Eigen::MatrixXd Hred =
      Hn.topLeftCorner(nx, nx) - Hn.topRightCorner(nx, 12) * Hll.ldlt().solve(Hn.bottomLeftCorner(12, nx));
  const double scale = H.cwiseAbs().maxCoeff();
  EXPECT_GT(scale, 1e3);
  EXPECT_LT((H - Hred).cwiseAbs().maxCoeff(), 1e-6 * scale);
  // Without the depth rows the reduced system differs (the depth information is in it).
  Problem mono(p.vision());
  for (const auto& x : s.poses) mono.addKeyframe(x);
  for (const auto& kv : p.landmarks()) {
    for (const Observation& o : kv.second.obs) mono.addObservation(kv.first, o.keyframe, o.uv);
    mono.setLandmarkPoint(kv.first, kv.second.point);
  }
  Eigen::MatrixXd Hm;
  linearizeDense(mono, &Hm, &g);
  EXPECT_GT((H - Hm).cwiseAbs().maxCoeff(), 1e-3 * scale);
}

TEST(RgbdProblem, ReducedGradientIsTheGradientOfTheCostAtTheConditionalPoints) {
  const Scene s = makeScene(6);
  Problem p = makeProblem(s, LossKind::kCauchy);  // the robust reweighting of the (u, v, d) rows
  std::mt19937 rng(2);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int k = 0; k < 3; ++k) {
    Vec15 d = Vec15::Zero();
    for (int i = 0; i < 6; ++i) d(i) = 0.002 * nd(rng);  // ~1 sigma: inside Cauchy's convex region
    p.setState(k, s.poses[k].retract(d));
  }
  // Each landmark at its minimum for the perturbed poses (Newton on its own cost, numerical derivatives),
  // so that its gradient vanishes and the reduced gradient is the keyframes' gradient of the cost.
  for (auto& kv : p.mutableLandmarks()) {
    Landmark& l = kv.second;
    l.status = LandmarkStatus::kActive;
    for (int it = 0; it < 8; ++it) {
      const double hh = 1e-5;
      Vec3 gl;
      Mat3 Hl;
      auto c = [&](const Vec3& d) {
        const Vec3 old = l.point;
        l.point = old + d;
        const double v = p.visionCost(l);
        l.point = old;
        return v;
      };
      for (int i = 0; i < 3; ++i) {
        const Vec3 ei = hh * Vec3::Unit(i);
        gl(i) = (c(ei) - c(-ei)) / (2 * hh);
        for (int j = 0; j < 3; ++j) {
          const Vec3 ej = hh * Vec3::Unit(j);
          Hl(i, j) = (c(ei + ej) - c(ei - ej) - c(ej - ei) + c(-ei - ej)) / (4 * hh * hh);
        }
      }
      l.point -= Hl.ldlt().solve(gl);
    }
  }
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  const double c0 = linearizeDense(p, &H, &g);
  EXPECT_GT(c0, 0.5);  // a real residual (u, v and d)
  const std::vector<KeyframeState> x0 = p.states();
  const std::vector<Vec3> l0 = points(p);
  Eigen::VectorXd gl(12), gx(45);
  for (int i = 0; i < 57; ++i) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(57);
    d(i) = 1e-6;
    const double v = (costAt(p, x0, l0, d) - costAt(p, x0, l0, -d)) / 2e-6;
    if (i < 45)
      gx(i) = v;
    else
      gl(i - 45) = v;
  }
  EXPECT_LT(gl.cwiseAbs().maxCoeff(), 1e-6 * gx.cwiseAbs().maxCoeff());
  EXPECT_GT(gx.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_LT((g - gx).cwiseAbs().maxCoeff(), 1e-5 * gx.cwiseAbs().maxCoeff());
}

TEST(RgbdProblem, OneViewWithDepthDeterminesTheLandmark) {
  const Scene s = makeScene(7);
  VisionOptions vo;
  vo.camera = s.cam;
  vo.model = VisionModel::kLandmark;
  for (bool with_depth : {true, false}) {
    Problem p(vo);
    p.addKeyframe(s.poses[0]);
    p.addFactor(std::make_shared<PriorFactor>(PriorFactor::pose(0, s.poses[0], 1e-3, 1e-3)));
    const Vec2 uv = uvOf(s, 0, s.points[0]);
    if (with_depth)
      p.addObservation(0, 0, uv, depthOf(s, 0, s.points[0]));
    else
      p.addObservation(0, 0, uv);
    const SolveReport r = solve(p, SolverOptions());
    const Landmark& l = p.landmarks().at(0);
    if (with_depth) {
      // no initial point: back-projected from the (u, v, d) observation, active with one view
      EXPECT_EQ(l.status, LandmarkStatus::kActive);
      EXPECT_EQ(r.active_landmarks, 1);
      EXPECT_LT((l.point - s.points[0]).norm(), 1e-9);
    } else {
      EXPECT_EQ(l.status, LandmarkStatus::kTooFewViews);
      EXPECT_EQ(r.active_landmarks, 0);
    }
  }
}

TEST(RgbdProblem, BadDepthInputIsRejected) {
  const Scene s = makeScene(8);
  VisionOptions vo;
  vo.camera = s.cam;
  vo.model = VisionModel::kLandmark;
  Problem p(vo);
  p.addKeyframe(s.poses[0]);
  EXPECT_THROW(p.addObservation(0, 0, Vec2(0.1, 0.1), 0.0), std::invalid_argument);
  EXPECT_THROW(p.addObservation(0, 0, Vec2(0.1, 0.1), -1.0), std::invalid_argument);
  EXPECT_THROW(p.addObservation(0, 0, Vec2(0.1, 0.1), std::nan("")), std::invalid_argument);
  EXPECT_THROW(p.addObservation(0, 1, Vec2(0.1, 0.1), 2.0), std::invalid_argument);  // unknown keyframe
  p.addObservation(0, 0, Vec2(0.1, 0.1), 2.0);
  EXPECT_THROW(p.addObservation(0, 0, Vec2(0.1, 0.1), 2.0), std::invalid_argument);  // twice in a keyframe
  EXPECT_DOUBLE_EQ(p.landmarks().at(0).obs.at(0).depth, 2.0);
  // The structureless model has no depth row: rejected when adding, and in solve if switched later.
  vo.model = VisionModel::kStructureless;
  Problem q(vo);
  q.addKeyframe(s.poses[0]);
  EXPECT_THROW(q.addObservation(0, 0, Vec2(0.1, 0.1), 2.0), std::invalid_argument);
  p.mutableVision().model = VisionModel::kStructureless;
  EXPECT_THROW(solve(p, SolverOptions()), std::invalid_argument);
  vo.depth_sigma = 0.0;
  EXPECT_THROW(Problem{vo}, std::invalid_argument);
}

}  // namespace
}  // namespace previo

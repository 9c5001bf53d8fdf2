// Levenberg-Marquardt, block system, covariances and the fixed-lag smoother on small simulated
// problems (zero-order-hold IMU, so the preintegrated factors are exact at the truth).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "previo/graph/block_system.h"
#include "previo/graph/frame_refinement.h"
#include "previo/graph/fixed_lag_smoother.h"
#include "previo/graph/prior_factor.h"
#include "../testing/hover_sim.h"

namespace previo {
namespace {

using testing::priorCov;
using testing::Sim;
using testing::simulate;

Problem buildProblem(const Sim& s, VisionModel model, double perturb, unsigned seed = 5, bool vision = true) {
  VisionOptions vo;
  vo.model = model;
  vo.loss.kind = LossKind::kNone;
  Problem p(vo);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, perturb);
  for (std::size_t k = 0; k < s.truth.size(); ++k) {
    Vec15 d;
    for (int i = 0; i < 15; ++i) d[i] = k == 0 ? 0.0 : n(rng) * (i >= 9 ? 0.01 : 1.0);
    p.addKeyframe(s.truth[k].retract(d));
  }
  p.addFactor(std::make_shared<PriorFactor>(PriorFactor::fromCovariance(0, s.truth[0], priorCov())));
  for (std::size_t k = 0; k < s.pims.size(); ++k) {
    p.addFactor(std::make_shared<ImuFactor>(k, k + 1, s.pims[k]));
    p.addFactor(std::make_shared<BiasRandomWalkFactor>(k, k + 1, s.pims[k].deltaT(), s.params));
  }
  if (vision)
    for (std::size_t k = 0; k < s.obs.size(); ++k)
      for (const auto& o : s.obs[k]) p.addObservation(o.first, k, o.second);
  return p;
}

double maxPositionError(const Problem& p, const Sim& s) {
  double e = 0.0;
  for (int k = 0; k < p.numKeyframes(); ++k) e = std::max(e, (p.state(k).nav.p - s.truth[k].nav.p).norm());
  return e;
}

TEST(Solver, RecoversTruthFromPerturbedStartWithExactMeasurements) {
  const Sim s = simulate(15, 60, 0.0);
  for (VisionModel m : {VisionModel::kLandmark, VisionModel::kStructureless}) {
    Problem p = buildProblem(s, m, 0.05);
    const SolveReport r = solve(p);
    EXPECT_EQ(r.status, SolveStatus::kConverged) << r.message;
    EXPECT_LT(r.final_cost, 1e-8 * r.initial_cost);
    EXPECT_LT(maxPositionError(p, s), 1e-5);
  }
}

TEST(Solver, LandmarkAndStructurelessGiveTheSameMap) {
  // Eliminating the landmark exactly (Schur) or by the null-space projection after re-triangulation
  // reaches the same minimum of the same cost.
  const Sim s = simulate(12, 50, 1.0);
  Problem a = buildProblem(s, VisionModel::kLandmark, 0.02);
  Problem b = buildProblem(s, VisionModel::kStructureless, 0.02);
  SolverOptions o;
  o.relative_cost_tol = 1e-12;
  const SolveReport ra = solve(a, o), rb = solve(b, o);
  EXPECT_NE(ra.status, SolveStatus::kFailed);
  EXPECT_NE(rb.status, SolveStatus::kFailed);
  std::printf("landmark: %s %d its, cost %.9g; structureless: %s %d its, cost %.9g\n", toString(ra.status), ra.iterations,
              ra.final_cost, toString(rb.status), rb.iterations, rb.final_cost);
  for (int k = 0; k < a.numKeyframes(); ++k) {
    EXPECT_LT(a.state(k).local(b.state(k)).norm(), 1e-6) << k;
  }
  EXPECT_NEAR(a.cost(), b.cost(), 1e-6 * a.cost());
}

TEST(Solver, SparsePosePatternMatchesDenseSolve) {
  // The sparse path stores vision co-visibility blocks as 6x6 pose parts only; it must reach the same
  // solution as the dense path.
  const Sim s = simulate(20, 50, 1.0);
  Problem a = buildProblem(s, VisionModel::kLandmark, 0.02);
  Problem b = a;
  SolverOptions dense, sparse;
  dense.relative_cost_tol = sparse.relative_cost_tol = 1e-12;
  sparse.dense_max_dim = 0;
  const SolveReport ra = solve(a, dense), rb = solve(b, sparse);
  EXPECT_EQ(ra.iterations, rb.iterations);
  EXPECT_NEAR(ra.final_cost, rb.final_cost, 1e-9 * ra.final_cost);
  for (int k = 0; k < a.numKeyframes(); ++k) EXPECT_LT(a.state(k).local(b.state(k)).norm(), 1e-8) << k;
}

TEST(Solver, PointVariablesGiveTheSameSolveAsSchurElimination) {
  // On the sparse path, landmarks seen more than schur_max_views times stay point variables of the
  // factorization: the same steps as eliminating them first, for both vision models, also with
  // landmarks that drop out (degenerate: a point at infinity) and keyframes without features.
  Sim s = simulate(40, 60, 1.0);
  for (std::size_t k = 30; k < 34; ++k) s.obs[k].clear();
  for (VisionModel m : {VisionModel::kLandmark, VisionModel::kStructureless}) {
    Problem a = buildProblem(s, m, 0.02);
    for (int k = 0; k < a.numKeyframes(); ++k) {
      const Vec3 ray = s.truth[k].nav.R.transpose() * Vec3(0.1, 0.2, 1.0);
      a.addObservation(1000, k, Vec2(ray.x() / ray.z(), ray.y() / ray.z()));
    }
    Problem b = a;
    SolverOptions eliminate, keep;
    eliminate.relative_cost_tol = keep.relative_cost_tol = 1e-12;
    eliminate.dense_max_dim = keep.dense_max_dim = 0;
    eliminate.schur_max_views = 1 << 30;
    keep.schur_max_views = 3;
    const SolveReport ra = solve(a, eliminate), rb = solve(b, keep);
    ASSERT_NE(ra.status, SolveStatus::kFailed) << ra.message;
    EXPECT_EQ(ra.iterations, rb.iterations);
    EXPECT_EQ(ra.active_landmarks, rb.active_landmarks);
    EXPECT_EQ(b.landmarks().at(1000).status, LandmarkStatus::kDegenerate);
    EXPECT_NEAR(ra.final_cost, rb.final_cost, 1e-9 * ra.final_cost);
    for (int k = 0; k < a.numKeyframes(); ++k) EXPECT_LT(a.state(k).local(b.state(k)).norm(), 1e-8) << k;
    for (const auto& kv : a.landmarks())
      if (kv.second.status == LandmarkStatus::kActive)
        EXPECT_LT((kv.second.point - b.landmarks().at(kv.first).point).norm(), 1e-8) << kv.first;
  }
}

TEST(Solver, ImuOnlyChainAndKeyframesWithoutFeatures) {
  const Sim s = simulate(30, 0, 0.0);
  Problem p = buildProblem(s, VisionModel::kStructureless, 0.01, 5, false);
  const SolveReport r = solve(p);
  EXPECT_NE(r.status, SolveStatus::kFailed) << r.message;
  EXPECT_LT(maxPositionError(p, s), 1e-6);
  // Vision on half of the keyframes only.
  Sim s2 = simulate(20, 40, 0.5);
  for (std::size_t k = 5; k < 15; ++k) s2.obs[k].clear();
  Problem q = buildProblem(s2, VisionModel::kStructureless, 0.01);
  EXPECT_NE(solve(q).status, SolveStatus::kFailed);
  EXPECT_LT(maxPositionError(q, s2), 0.01);
}

TEST(Solver, DegenerateAndBehindCameraLandmarksAreReportedNotUsed) {
  const Sim s = simulate(10, 30, 0.5);
  Problem p = buildProblem(s, VisionModel::kStructureless, 0.0);
  // At infinity: the same bearing in every keyframe (rotation-free rays of a point at infinity).
  for (int k = 0; k < p.numKeyframes(); ++k) {
    const Vec3 ray = s.truth[k].nav.R.transpose() * Vec3(0.1, 0.2, 1.0);
    p.addObservation(1000, k, Vec2(ray.x() / ray.z(), ray.y() / ray.z()));
  }
  // Behind the camera: consistent only with a point at negative depth.
  for (int k = 0; k < p.numKeyframes(); ++k) {
    const Vec3 pc = pointInCamera(s.truth[k].nav, CameraExtrinsics(), Vec3(0.5, 0.5, -5.0));
    p.addObservation(1001, k, Vec2(pc.x() / pc.z(), pc.y() / pc.z()));
  }
  p.addObservation(1002, 0, Vec2(0.1, 0.1));  // a single view
  const SolveReport r = solve(p);
  EXPECT_NE(r.status, SolveStatus::kFailed);
  EXPECT_EQ(p.landmarks().at(1000).status, LandmarkStatus::kDegenerate);
  EXPECT_EQ(p.landmarks().at(1001).status, LandmarkStatus::kBehindCamera);
  EXPECT_EQ(p.landmarks().at(1002).status, LandmarkStatus::kTooFewViews);
  EXPECT_GE(r.inactive_landmarks, 3);
  EXPECT_LT(maxPositionError(p, s), 0.01);
}

TEST(Solver, CauchyLossRejectsOutlierTracks) {
  // Five extra tracks whose observations jump by 30 px in every other keyframe. Reference: the same
  // tracks without the jumps. The Cauchy loss must stay much closer to it than plain least squares.
  const Sim s = simulate(12, 60, 1.0);
  auto withTracks = [&](bool jumps, LossKind loss) {
    Problem p = buildProblem(s, VisionModel::kStructureless, 0.0);
    p.mutableVision().loss = RobustLoss{loss, 3.0};
    for (int l = 0; l < 5; ++l)
      for (int k = 0; k < p.numKeyframes(); ++k) {
        const Vec3 pc = pointInCamera(s.truth[k].nav, CameraExtrinsics(), s.points[l] + Vec3(0.3, 0, 0));
        const double jump = jumps && k % 2 ? 30.0 / 460 : 0.0;
        p.addObservation(2000 + l, k, Vec2(pc.x() / pc.z() + jump, pc.y() / pc.z()));
      }
    SolverOptions o;
    o.relative_cost_tol = 1e-12;
    solve(p, o);
    return p;
  };
  const Problem ref = withTracks(false, LossKind::kCauchy);
  const Problem robust = withTracks(true, LossKind::kCauchy);
  const Problem plain = withTracks(true, LossKind::kNone);
  double e = 0.0, e_plain = 0.0;
  for (int k = 0; k < ref.numKeyframes(); ++k) {
    e = std::max(e, (ref.state(k).nav.p - robust.state(k).nav.p).norm());
    e_plain = std::max(e_plain, (ref.state(k).nav.p - plain.state(k).nav.p).norm());
  }
  std::printf("max position change from outliers: Cauchy %.2e m, no loss %.2e m\n", e, e_plain);
  EXPECT_LT(e, 0.25 * e_plain);
}

TEST(BlockSystem, SparseAndDenseSolvesAgree) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  const int K = 40;
  std::vector<std::pair<int, int>> pairs;
  for (int k = 0; k + 1 < K; ++k) pairs.emplace_back(k, k + 1);
  pairs.emplace_back(3, 30);
  BlockSystem dense(K, pairs, 100000), sparse(K, pairs, 0);
  for (auto* sys : {&dense, &sparse}) {
    std::mt19937 r2(2);
    std::normal_distribution<double> m(0.0, 1.0);
    for (const auto& ij : pairs) {
      Eigen::Matrix<double, 15, 30> A;
      for (int i = 0; i < A.size(); ++i) A.data()[i] = m(r2);
      const Eigen::Matrix<double, 30, 30> G = A.transpose() * A;
      sys->add(ij.first, ij.first, G.topLeftCorner<15, 15>());
      sys->add(ij.first, ij.second, G.topRightCorner<15, 15>());
      sys->add(ij.second, ij.second, G.bottomRightCorner<15, 15>());
    }
  }
  Eigen::VectorXd rhs(15 * K), damp = Eigen::VectorXd::Constant(15 * K, 1e-3), xd, xs;
  for (int i = 0; i < rhs.size(); ++i) rhs[i] = n(rng);
  ASSERT_TRUE(dense.solve(damp, rhs, &xd));
  ASSERT_TRUE(sparse.solve(damp, rhs, &xs));
  EXPECT_LT((xd - xs).norm(), 1e-8 * xd.norm());
  Eigen::MatrixXd H = dense.dense();
  H.diagonal() += damp;
  EXPECT_LT((H * xs - rhs).norm(), 1e-8 * rhs.norm());
}

// A solved 10-keyframe problem and its reduced information matrix H at the solution.
Problem solvedWithInformation(VisionModel model, Eigen::MatrixXd* H) {
  const Sim s = simulate(10, 40, 1.0);
  Problem p = buildProblem(s, model, 0.0);
  solve(p);
  Eigen::VectorXd g;
  linearizeDense(p, H, &g);
  return p;
}

TEST(Covariance, MarginalCovarianceIsTheInverseOfTheReducedInformation) {
  Eigen::MatrixXd H;
  Problem p = solvedWithInformation(VisionModel::kLandmark, &H);
  const Eigen::MatrixXd C = marginalCovariance(p, {3, 9});
  const Eigen::MatrixXd Hinv = H.inverse();
  const Mat15 C33 = Hinv.block(45, 45, 15, 15), C39 = Hinv.block(45, 135, 15, 15);
  EXPECT_LT((C.topLeftCorner(15, 15) - C33).norm(), 1e-6 * C33.norm());
  EXPECT_LT((C.topRightCorner(15, 15) - C39).norm(), 1e-6 * C39.norm());
}

// The latest keyframes' marginal (the fixed-lag smoother's latestCovariance) is read off the trailing
// block of the dense Cholesky factor; the reference is the same block of H^-1 by a full LLT solve.
TEST(Covariance, MarginalOfTheLatestKeyframesIsTheirBlockOfTheInverse) {
  Eigen::MatrixXd H;
  Problem p = solvedWithInformation(VisionModel::kStructureless, &H);
  const Eigen::MatrixXd Hinv = H.llt().solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  const int n = p.numKeyframes();
  for (const std::vector<int>& kfs : {std::vector<int>{n - 1}, std::vector<int>{n - 2, n - 1}}) {
    const Eigen::MatrixXd ref = Hinv.bottomRightCorner(15 * kfs.size(), 15 * kfs.size());
    EXPECT_LT((marginalCovariance(p, kfs) - ref).norm(), 1e-9 * ref.norm()) << kfs.size();
  }
}

TEST(FixedLag, EqualsBatchWhenTheWindowHoldsEverything) {
  const Sim s = simulate(12, 50, 1.0);
  VisionOptions vo;
  vo.loss.kind = LossKind::kNone;
  FixedLagOptions fo;
  fo.window = 20;
  fo.solver.max_iterations = 50;
  fo.solver.relative_cost_tol = 1e-12;
  FixedLagSmoother f(vo, fo);
  f.initialize(0.0, s.truth[0], priorCov());
  for (std::size_t k = 1; k < s.truth.size(); ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], s.obs[k]);
  // The first keyframe's observations were given to the batch too: add them through the problem.
  Problem p = buildProblem(s, VisionModel::kStructureless, 0.0);
  VisionOptions& v = p.mutableVision();
  v.loss.kind = LossKind::kNone;
  Problem q(v);
  for (int k = 0; k < p.numKeyframes(); ++k) q.addKeyframe(f.window()[k].x);
  for (const auto& fac : p.factors()) q.addFactor(fac);
  for (std::size_t k = 1; k < s.obs.size(); ++k)
    for (const auto& o : s.obs[k]) q.addObservation(o.first, k, o.second);
  SolverOptions o;
  o.relative_cost_tol = 1e-12;
  solve(q, o);
  const auto w = f.window();
  for (int k = 0; k < q.numKeyframes(); ++k) EXPECT_LT(q.state(k).local(w[k].x).norm(), 1e-6) << k;
}

TEST(FixedLag, WindowStaysBoundedAndTracksTheTruth) {
  const Sim s = simulate(60, 80, 1.0);
  FixedLagOptions fo;
  fo.window = 8;
  FixedLagSmoother f(VisionOptions(), fo);
  f.initialize(0.0, s.truth[0], priorCov());
  for (std::size_t k = 1; k < s.truth.size(); ++k) {
    const FixedLagUpdate u = f.addKeyframe(0.1 * k, s.pims[k - 1], s.obs[k]);
    EXPECT_FALSE(u.reset);
    EXPECT_LE(static_cast<int>(f.window().size()), 8);
  }
  const auto h = f.history();
  ASSERT_EQ(h.size(), s.truth.size());
  double e = 0.0;
  for (std::size_t k = 0; k < h.size(); ++k) e = std::max(e, (h[k].x.nav.p - s.truth[k].nav.p).norm());
  EXPECT_LT(e, 0.05);
  const Mat15 C = f.latestCovariance();
  EXPECT_GT(C.diagonal().minCoeff(), 0.0);
}

TEST(FixedLag, DivergenceResetsTheWindow) {
  const Sim s = simulate(12, 40, 1.0);
  FixedLagOptions fo;
  fo.window = 6;
  fo.max_speed = 5.0;
  FixedLagSmoother f(VisionOptions(), fo);
  f.initialize(0.0, s.truth[0], priorCov());
  for (int k = 1; k < 6; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], s.obs[k]);
  // A corrupted IMU interval: 200 m/s^2 along x for 0.1 s drives the speed far above max_speed.
  PreintegratedImu bad(s.params);
  for (int j = 0; j < 20; ++j) bad.integrate(Vec3(200.0, 0.0, 9.81), Vec3::Zero(), 0.005);
  const FixedLagUpdate u = f.addKeyframe(0.6, bad, {});
  EXPECT_TRUE(u.reset);
  EXPECT_EQ(f.numResets(), 1);
  EXPECT_EQ(f.window().size(), 1u);
  EXPECT_THROW(f.addKeyframe(0.6, s.pims[6], s.obs[7]), std::invalid_argument);  // time not increasing
  EXPECT_NO_THROW(f.addKeyframe(0.7, s.pims[6], s.obs[7]));
}


// At rest (exact IMU at rest, no vision), a first-keyframe prior that believes 0.2 m/s: the IMU alone
// cannot tell rest from a constant velocity, the zero-velocity factors can; released, the velocity
// returns to what the prior and the IMU say.
TEST(FixedLag, StationaryKeyframesHoldTheVelocityAtZeroUntilReleased) {
  const ImuParams params{1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3};
  PreintegratedImu rest(params);
  for (int j = 0; j < 20; ++j) rest.integrate(-params.gravityVector(), Vec3::Zero(), 0.005);
  KeyframeState x0;
  x0.nav.v = Vec3(0.2, 0.0, 0.0);
  Mat15 P = priorCov();
  P.block<3, 3>(6, 6) = Mat3::Identity();  // 1 m/s
  for (bool stationary : {false, true}) {
    FixedLagOptions fo;
    fo.window = 10;
    FixedLagSmoother f(VisionOptions(), fo);
    f.initialize(0.0, x0, P);
    for (int k = 1; k <= 6; ++k) f.addKeyframe(0.1 * k, rest, {}, {}, stationary);
    const double v = f.latest().x.nav.v.norm();
    if (!stationary) {
      EXPECT_NEAR(v, 0.2, 1e-3);
      EXPECT_EQ(f.releaseStationary(0.0), 0);
      continue;
    }
    EXPECT_LT(v, 0.005);
    EXPECT_TRUE(f.isStationary(f.latest().id));
    EXPECT_EQ(f.releaseStationary(0.35), 3);  // keyframes at 0.4, 0.5, 0.6 s
    EXPECT_FALSE(f.isStationary(f.latest().id));
    EXPECT_TRUE(f.isStationary(f.window()[3].id));
    // Still held at 0.3 s; the released keyframes keep the IMU's "no acceleration" from it.
    EXPECT_LT(f.latest().x.nav.v.norm(), 0.01);
    EXPECT_EQ(f.releaseStationary(0.0), 3);
    EXPECT_NEAR(f.latest().x.nav.v.norm(), 0.2, 1e-3);
  }
}

// Exact observations of exact points: from a prediction 5 cm and 2 deg off, with a loose prior, the
// refinement reaches the true pose; with no observations it returns the prediction and its prior.
TEST(FrameRefinement, RecoversThePoseFromExactObservationsAndKeepsThePriorWithout) {
  const Sim s = simulate(3, 60, 0.0);
  const KeyframeState& truth = s.truth[2];
  std::map<int, Vec3> points;
  for (std::size_t l = 0; l < s.points.size(); ++l) points[static_cast<int>(l)] = s.points[l];
  Vec9 d;
  d << 0.02, -0.03, 0.01, 0.05, -0.03, 0.02, 0.1, 0.0, -0.1;
  const KeyframeState pred(truth.nav.retract(d), truth.ba, truth.bg);
  const Mat9 P = Vec9::Constant(0.01).asDiagonal();
  VisionOptions vo;
  const FrameRefinement r = refineFrame(vo, pred, P, s.obs[2], {}, points, 10);
  EXPECT_EQ(r.used, static_cast<int>(s.obs[2].size()));
  EXPECT_EQ(r.inliers, r.used);
  EXPECT_LT((r.x.nav.p - truth.nav.p).norm(), 1e-3);  // the loose prior still pulls a little
  EXPECT_LT(logSO3(truth.nav.R.transpose() * r.x.nav.R).norm(), 1e-4);
  EXPECT_LT((r.covariance.topLeftCorner<6, 6>().diagonal().maxCoeff()), 1e-4);
  const FrameRefinement none = refineFrame(vo, pred, P, {}, {}, points);
  EXPECT_EQ(none.used, 0);
  EXPECT_LT(none.x.nav.local(pred.nav).norm(), 1e-12);
  EXPECT_LT((none.covariance - P).cwiseAbs().maxCoeff(), 1e-12);
  // A point behind the camera is skipped, never used.
  std::map<int, Vec3> behind = points;
  const int l0 = s.obs[2][0].first;
  behind[l0] = truth.nav.p - 3.0 * (truth.nav.R * Vec3::UnitZ());
  EXPECT_EQ(refineFrame(vo, pred, P, s.obs[2], {}, behind).used, r.used - 1);
  EXPECT_THROW(refineFrame(vo, pred, -P, s.obs[2], {}, points), std::invalid_argument);
}

// A frame after the window's latest keyframe, refined against the window's points, stays on the truth;
// its covariance holds the latest keyframe's uncertainty (the map moves with it).
TEST(FixedLag, RefinedFrameTracksTheTruthAgainstTheWindowPoints) {
  const Sim s = simulate(10, 80, 0.5);
  FixedLagOptions fo;
  fo.window = 12;  // nothing marginalized: every landmark keeps its track and point
  FixedLagSmoother f(VisionOptions(), fo);
  f.initialize(0.0, s.truth[0], priorCov(), s.obs[0]);
  for (int k = 1; k < 9; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], s.obs[k]);
  ASSERT_GT(f.points().size(), 20u);
  const FrameRefinement r = f.refineFrame(s.pims[8], s.obs[9]);
  EXPECT_GT(r.used, 20);
  EXPECT_LT((r.x.nav.p - s.truth[9].nav.p).norm(), 0.01);
  Eigen::SelfAdjointEigenSolver<Mat9> es(r.covariance);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  EXPECT_LT((r.covariance - r.covariance.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  const double rot_refined = r.covariance.block<3, 3>(0, 0).trace();
  const double rot_keyframe = f.latestCovariance().block<3, 3>(0, 0).trace();
  EXPECT_GT(rot_refined, 0.5 * rot_keyframe);
}

}  // namespace
}  // namespace previo

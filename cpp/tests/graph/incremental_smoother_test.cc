// The Bayes tree against dense linear algebra, and the incremental smoother against the batch solver
// on the same graph (docs/incremental_smoothing.md): equal estimates and marginals once converged, a
// partial re-elimination per update, landmark identity over the run, weak data that must not stop it.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>
#include <set>

#include "../testing/hover_sim.h"
#include "previo/graph/bayes_tree.h"
#include "previo/graph/incremental_smoother.h"
#include "previo/graph/prior_factor.h"

namespace previo {
namespace {

using testing::priorCov;
using testing::Sim;
using testing::simulate;

// Random factor J^T J, J^T r over the nodes (dims from the tree), with rows = its dimension (definite
// on its nodes).
HessianFactor randomFactor(const BayesTree& t, std::vector<int> nodes, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  int d = 0;
  for (int v : nodes) d += t.dim(v);
  Eigen::MatrixXd J(d, d);
  Eigen::VectorXd r(d);
  for (int i = 0; i < d; ++i) {
    r[i] = n(rng);
    for (int j = 0; j < d; ++j) J(i, j) = n(rng);
  }
  return {std::move(nodes), J.transpose() * J, J.transpose() * r};
}

struct Dense {
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  std::vector<int> off;
};

Dense assemble(const BayesTree& t, const std::vector<HessianFactor>& fs, const std::vector<bool>& alive) {
  Dense D;
  int d = 0;
  for (int v = 0; v < t.numNodes(); ++v) D.off.push_back(d), d += t.dim(v);
  D.H = Eigen::MatrixXd::Zero(d, d);
  D.g = Eigen::VectorXd::Zero(d);
  for (std::size_t i = 0; i < fs.size(); ++i) {
    if (!alive[i]) continue;
    int fi = 0;
    for (int a : fs[i].nodes) {
      int fj = 0;
      for (int b : fs[i].nodes) {
        D.H.block(D.off[a], D.off[b], t.dim(a), t.dim(b)) += fs[i].H.block(fi, fj, t.dim(a), t.dim(b));
        fj += t.dim(b);
      }
      D.g.segment(D.off[a], t.dim(a)) += fs[i].g.segment(fi, t.dim(a));
      fi += t.dim(a);
    }
  }
  return D;
}

// A growing chain of 6- and 9-dim nodes with 3-dim "points" that couple nodes far apart (all dims times
// `scale`), factors replaced and removed on the way: after every `every`-th update (and the last) the
// steps solve the dense system and the newest node's marginal is the dense inverse's block. Returns the
// values the tree holds.
std::size_t checkAgainstDense(int scale, int cache_horizon, int every = 1) {
  std::mt19937 rng(7);
  BayesTree t;
  t.setCacheHorizon(cache_horizon);
  std::vector<HessianFactor> fs;
  std::vector<bool> alive;
  std::vector<int> handles, chain, points;
  auto add = [&](std::vector<int> nodes) {
    fs.push_back(randomFactor(t, std::move(nodes), rng));
    alive.push_back(true);
    handles.push_back(t.addFactor(fs.back()));
  };
  int partial = 0, checked = 0, joint = 0;
  for (int k = 0; k < 40; ++k) {
    chain.push_back(t.addNode((k % 2 ? 9 : 6) * scale));
    if (k == 0) add({chain[0]});
    else add({chain[k - 1], chain[k]});
    if (k % 5 == 0) points.push_back(t.addNode(3 * scale));
    add({chain[k], points.back()});
    if (k % 7 == 3) add({chain[k], points[(k * 3) % points.size()]});  // an old point seen again
    if (k % 6 == 5) {                                                   // a factor relinearized
      const int i = static_cast<int>(fs.size()) - 4;
      fs[i] = randomFactor(t, fs[i].nodes, rng);
      t.replaceFactor(handles[i], fs[i]);
    }
    if (k % 9 == 8) {  // a factor removed (of an older point: every node stays determined)
      for (int i = static_cast<int>(fs.size()) - 1; i >= 0; --i)
        if (alive[i] && fs[i].nodes.size() == 2 && t.dim(fs[i].nodes[1]) == 3 * scale && fs[i].nodes[1] != points.back() &&
            i % 2 == 0) {
          alive[i] = false;
          t.removeFactor(handles[i]);
          break;
        }
    }
    const EliminationStats st = t.eliminate({chain[k]});
    partial += st.nodes < t.numNodes();
    EXPECT_EQ(st.regularized, 0);
    t.solve(0.0);
    if (k % every != 0 && k != 39) continue;
    ++checked;
    const Dense D = assemble(t, fs, alive);
    const Eigen::LLT<Eigen::MatrixXd> llt(D.H);
    EXPECT_EQ(llt.info(), Eigen::Success);
    if (llt.info() != Eigen::Success) return 0;
    const Eigen::VectorXd x = llt.solve(-D.g);
    double err = 0.0;
    for (int v = 0; v < t.numNodes(); ++v) err = std::max(err, (t.step(v) - x.segment(D.off[v], t.dim(v))).cwiseAbs().maxCoeff());
    EXPECT_LT(err, 1e-8 * std::max(1.0, x.cwiseAbs().maxCoeff())) << "after update " << k;
    EXPECT_TRUE(t.inRoot({chain[k]}));
    if (!t.inRoot({chain[k]})) return 0;
    const int dk = t.dim(chain[k]);
    const Eigen::MatrixXd cols = llt.solve(Eigen::MatrixXd::Identity(D.H.rows(), D.H.cols()).middleCols(D.off[chain[k]], dk));
    const auto cov = cols.middleRows(D.off[chain[k]], dk);
    EXPECT_LT((t.rootMarginal({chain[k]}) - cov).norm(), 1e-8 * cov.norm());
    // Two nodes of the root, the newest first: the joint block, in that order.
    if (k > 0 && t.inRoot({chain[k - 1], chain[k]})) {
      ++joint;
      const int dp = t.dim(chain[k - 1]);
      const Eigen::MatrixXd both = llt.solve(Eigen::MatrixXd::Identity(D.H.rows(), D.H.cols()));
      Eigen::MatrixXd ref(dk + dp, dk + dp);
      const int ok = D.off[chain[k]], op = D.off[chain[k - 1]];
      ref << both.block(ok, ok, dk, dk), both.block(ok, op, dk, dp),  //
          both.block(op, ok, dp, dk), both.block(op, op, dp, dp);
      const Eigen::MatrixXd got = t.rootMarginal({chain[k], chain[k - 1]});
      EXPECT_LT((got - ref).norm(), 1e-8 * ref.norm()) << "after update " << k;
      EXPECT_EQ((got - got.transpose()).cwiseAbs().maxCoeff(), 0.0);
    }
  }
  EXPECT_GE(3 * joint, checked);  // the previous chain node is often in the root too (32 of 40, 4 of 9)
  EXPECT_GT(partial, 30);  // most updates re-eliminate only the top of the tree
  return t.storedValues();
}

TEST(BayesTree, EqualsDenseSolveAndInverseThroughAdditionsReplacementsAndRemovals) { checkAgainstDense(1, 0); }

// Cliques of hundreds of dimensions, whose blocks an update hands on to the cliques it eliminates after
// them, and a cache horizon of 3 updates: cliques drop their separator information, and an old point
// seen again restores it. The same solves, and less held.
TEST(BayesTree, EqualsDenseSolveWithLargeReusedBlocksAndACacheHorizon) {
  const std::size_t kept = checkAgainstDense(6, 0, 5);
  EXPECT_LT(checkAgainstDense(6, 3, 5), kept);
  EXPECT_LT(checkAgainstDense(1, 3), checkAgainstDense(1, 0));
}

TEST(BayesTree, ALowRankFactorIsItsDenseForm) {
  // H = blockdiag(D) - W W^T over three nodes (a structureless landmark's form), with a prior that makes
  // it definite; the same factor given dense must give the same steps and root marginal.
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  auto random = [&](int r, int c) {
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = g(rng);
    return m;
  };
  const std::vector<int> dims{6, 6, 3};
  HessianFactor low;
  low.W = 0.3 * random(15, 3);
  for (int d : dims) {
    const Eigen::MatrixXd X = random(d + 2, d);
    low.D.push_back(X.transpose() * X + Eigen::MatrixXd::Identity(d, d));
  }
  low.g = random(15, 1);
  HessianFactor dense;
  dense.H = -low.W * low.W.transpose();
  for (int i = 0, o = 0; i < 3; o += dims[i++]) dense.H.block(o, o, dims[i], dims[i]) += low.D[i];
  dense.g = low.g;
  BayesTree a, b;
  for (BayesTree* t : {&a, &b})
    for (int d : dims) t->addNode(d);
  low.nodes = dense.nodes = {2, 0, 1};  // not in the elimination order: runs and transposed blocks
  low.D = {low.D[2], low.D[0], low.D[1]};  // D follows the nodes
  low.W = (Eigen::MatrixXd(15, 3) << low.W.bottomRows(3), low.W.topRows(12)).finished();
  low.g = (Eigen::VectorXd(15) << low.g.tail(3), low.g.head(12)).finished();
  Eigen::MatrixXd P(15, 15);  // the dense H permuted the same way
  P.setZero();
  P.block(0, 12, 3, 3).setIdentity();
  P.block(3, 0, 12, 12).setIdentity();
  dense.H = P * dense.H * P.transpose();
  dense.g = P * dense.g;
  a.addFactor(low);
  b.addFactor(dense);
  for (BayesTree* t : {&a, &b}) {
    t->eliminate({1});
    t->solve();
  }
  for (int n = 0; n < 3; ++n) EXPECT_LT((a.step(n) - b.step(n)).cwiseAbs().maxCoeff(), 1e-10) << n;
  EXPECT_LT((a.rootMarginal({1}) - b.rootMarginal({1})).cwiseAbs().maxCoeff(), 1e-10);
  HessianFactor wrong = low;
  wrong.D.pop_back();
  EXPECT_THROW(a.addFactor(wrong), std::invalid_argument);
  wrong = low;
  wrong.W(4, 1) = std::nan("");
  EXPECT_THROW(a.addFactor(wrong), std::invalid_argument);
}

TEST(BayesTree, RejectsBadFactorsAndRegularizesAnUndeterminedNode) {
  BayesTree t;
  const int a = t.addNode(2), b = t.addNode(3);
  EXPECT_THROW(t.addFactor({{a, a}, Eigen::MatrixXd::Identity(4, 4), Eigen::VectorXd::Zero(4)}), std::invalid_argument);
  EXPECT_THROW(t.addFactor({{a, 7}, Eigen::MatrixXd::Identity(5, 5), Eigen::VectorXd::Zero(5)}), std::invalid_argument);
  EXPECT_THROW(t.addFactor({{a}, Eigen::MatrixXd::Identity(3, 3), Eigen::VectorXd::Zero(3)}), std::invalid_argument);
  Eigen::MatrixXd bad = Eigen::MatrixXd::Identity(2, 2);
  bad(0, 0) = std::nan("");
  EXPECT_THROW(t.addFactor({{a}, bad, Eigen::VectorXd::Zero(2)}), std::invalid_argument);
  const int h = t.addFactor({{a}, Eigen::MatrixXd::Identity(2, 2), Eigen::VectorXd::Ones(2)});
  t.addFactor({{a, b}, Eigen::MatrixXd::Zero(5, 5), Eigen::VectorXd::Zero(5)});  // b: no information
  const EliminationStats st = t.eliminate({b});
  EXPECT_EQ(st.regularized, 1);
  t.solve();
  EXPECT_TRUE(t.step(a).isApprox(-Eigen::VectorXd::Ones(2), 1e-6));  // up to the regularization
  EXPECT_TRUE(t.step(b).allFinite());
  t.removeFactor(h);
  EXPECT_THROW(t.removeFactor(h), std::invalid_argument);
}

// The observations of a hover simulation restricted to a band of landmarks that moves with the
// keyframes and wraps around: each landmark is seen for `span` keyframes, and again `L / per` keyframes
// later (a revisit).
std::vector<std::vector<std::pair<int, Vec2>>> banded(const Sim& s, int L, int per, int span) {
  std::vector<std::vector<std::pair<int, Vec2>>> out(s.obs.size());
  for (std::size_t k = 0; k < s.obs.size(); ++k)
    for (const auto& o : s.obs[k]) {
      const int first = (per * static_cast<int>(k)) % L, rel = (o.first - first + L) % L;
      if (rel < per * span) out[k].push_back(o);
    }
  return out;
}

void expectEqualsBatch(IncrementalSmoother& f, double pos_tol, double cov_tol) {
  const int passes = f.converge(60, 1e-9);
  Problem p = f.problem();
  const std::vector<KeyframeEstimate>& causal = f.causalHistory();
  for (int k = 0; k < p.numKeyframes(); ++k) p.setState(k, causal[k].x);  // the batch starts from the online estimates
  SolverOptions o;
  o.max_iterations = 100;
  o.relative_cost_tol = 1e-14;
  o.step_tol = 1e-12;
  const SolveReport r = solve(p, o);
  ASSERT_NE(r.status, SolveStatus::kFailed) << r.message;
  const std::vector<KeyframeEstimate> h = f.history();
  double err = 0.0;
  for (int k = 0; k < p.numKeyframes(); ++k) err = std::max(err, (h[k].x.nav.p - p.state(k).nav.p).norm());
  EXPECT_LT(passes, 60) << "not converged";
  EXPECT_LT(err, pos_tol) << "keyframes " << p.numKeyframes();
  const Mat15 batch = marginalCovariance(p, {p.numKeyframes() - 1});
  EXPECT_LT((f.latestCovariance() - batch).norm(), cov_tol * batch.norm()) << "keyframes " << p.numKeyframes();
}

TEST(IncrementalSmoother, ConvergedEstimateAndMarginalEqualTheBatchSolveForBothVisionModels) {
  const int K = 30, L = 200;
  const Sim s = simulate(K, L, 1.0);
  const auto obs = banded(s, L, 8, 8);
  for (VisionModel m : {VisionModel::kLandmark, VisionModel::kStructureless}) {
    VisionOptions vo;
    vo.model = m;
    IncrementalSmoother f(vo);
    f.initialize(0.0, s.truth[0], priorCov(), obs[0]);
    for (int k = 1; k < K; ++k) {
      f.addKeyframe(0.1 * k, s.pims[k - 1], obs[k]);
      if (k == 8 || k == 19 || k == K - 1) expectEqualsBatch(f, 1e-5, 1e-4);
    }
    for (const KeyframeEstimate& e : f.history()) EXPECT_LT((e.x.nav.p - s.truth[e.id].nav.p).norm(), 0.05) << e.id;
  }
}

// Landmarks seen for 15 keyframes each and never again: an update re-eliminates the few keyframes and
// points that its factors touch, as many at the end of the run as near its start.
TEST(IncrementalSmoother, AnUpdateReEliminatesWhatItTouchesNotTheRun) {
  const int K = 150, L = 4 * K + 80;
  const Sim s = simulate(K, L, 1.0);
  const auto obs = banded(s, L, 4, 15);
  VisionOptions vo;
  vo.model = VisionModel::kLandmark;
  IncrementalSmoother f(vo);
  f.initialize(0.0, s.truth[0], priorCov(), obs[0]);
  int early = 0, late = 0;
  for (int k = 1; k < K; ++k) {
    const IncrementalUpdate u = f.addKeyframe(0.1 * k, s.pims[k - 1], obs[k]);
    const int per_pass = u.elimination.nodes / u.passes;
    if (k >= 20 && k < 40) early = std::max(early, per_pass);
    if (k >= K - 20) late = std::max(late, per_pass);
  }
  EXPECT_LT(late, f.tree().numNodes() / 4);
  EXPECT_LE(late, 2 * early);
  double err = 0.0;
  for (const KeyframeEstimate& e : f.history()) err = std::max(err, (e.x.nav.p - s.truth[e.id].nav.p).norm());
  EXPECT_LT(err, 0.05);
}

// Each landmark seen for 6 keyframes and again every 40 keyframes (a revisit): the old ids join their
// landmarks, and the estimate stays the batch solution of the whole graph.
TEST(IncrementalSmoother, AnOldLandmarkIdJoinsItsOldVariable) {
  const int K = 100, L = 160;
  const Sim s = simulate(K, L, 1.0);
  const auto obs = banded(s, L, 4, 6);
  std::set<int> ids;
  for (const auto& o : obs)
    for (const auto& v : o) ids.insert(v.first);
  for (VisionModel m : {VisionModel::kLandmark, VisionModel::kStructureless}) {
    VisionOptions vo;
    vo.model = m;
    IncrementalSmoother f(vo);
    f.initialize(0.0, s.truth[0], priorCov(), obs[0]);
    for (int k = 1; k < K; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], obs[k]);
    EXPECT_EQ(f.numLandmarks(), static_cast<int>(ids.size()));
    double err = 0.0;
    for (const KeyframeEstimate& e : f.history()) err = std::max(err, (e.x.nav.p - s.truth[e.id].nav.p).norm());
    EXPECT_LT(err, 0.05);
    expectEqualsBatch(f, 1e-5, 1e-4);
  }
}

TEST(IncrementalSmoother, KeepsGoingThroughAnImuOnlyStretchAStandstillAndLittleParallax) {
  const Sim s = simulate(40, 60, 1.0);
  const ImuParams& params = s.params;
  PreintegratedImu rest(params);
  for (int j = 0; j < 20; ++j) rest.integrate(-params.gravityVector(), Vec3::Zero(), 0.005);
  for (VisionModel m : {VisionModel::kLandmark, VisionModel::kStructureless}) {
    VisionOptions vo;
    vo.model = m;
    IncrementalSmoother f(vo);
    f.initialize(0.0, s.truth[0], priorCov(), s.obs[0]);
    for (int k = 1; k < 15; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], s.obs[k]);
    for (int k = 15; k < 30; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], {});  // IMU only
    for (int k = 30; k < 40; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], s.obs[k]);
    double err = 0.0;
    for (const KeyframeEstimate& e : f.history()) err = std::max(err, (e.x.nav.p - s.truth[e.id].nav.p).norm());
    EXPECT_LT(err, 0.1);
    // At rest (level, where the IMU at rest reads -g): the same view again and again (no parallax),
    // zero-velocity factors, then the last five of them released.
    KeyframeState x0;
    x0.nav.p = f.latest().x.nav.p;
    std::vector<std::pair<int, Vec2>> still;
    for (int l = 0; l < 20; ++l) {
      const Vec3 p_W = x0.nav.p + Vec3(0.3 * (l % 5 - 2), 0.3 * (l / 5 - 2), 4.0);
      const Vec3 pc = pointInCamera(x0.nav, vo.camera, p_W);
      still.emplace_back(1000 + l, Vec2(pc.x() / pc.z(), pc.y() / pc.z()));
    }
    f.initialize(4.0, x0, priorCov(), still);
    for (int k = 1; k <= 15; ++k) {
      IncrementalUpdate u;
      ASSERT_NO_THROW(u = f.addKeyframe(4.0 + 0.1 * k, rest, still, {}, true));
      EXPECT_EQ(u.elimination.regularized, 0);
    }
    EXPECT_LT((f.latest().x.nav.p - x0.nav.p).norm(), 0.01);
    EXPECT_LT(f.latest().x.nav.v.norm(), 0.01);
    EXPECT_EQ(f.releaseStationary(5.05), 5);  // keyframes at 5.1 ... 5.5 s
    EXPECT_TRUE(f.latest().x.nav.p.allFinite());
    EXPECT_TRUE(f.latestCovariance().allFinite());
  }
}

TEST(IncrementalSmoother, RejectsBadInputAsTheFixedLagSmootherDoes) {
  const Sim s = simulate(4, 20, 0.0);
  IncrementalSmoother f{VisionOptions()};
  EXPECT_THROW(f.addKeyframe(0.1, s.pims[0], {}), std::logic_error);
  Mat15 bad = priorCov();
  bad(0, 0) = -1.0;
  EXPECT_THROW(f.initialize(0.0, s.truth[0], bad), std::invalid_argument);
  f.initialize(0.0, s.truth[0], priorCov(), s.obs[0]);
  EXPECT_THROW(f.addKeyframe(0.0, s.pims[0], s.obs[1]), std::invalid_argument);  // time not after
  std::vector<std::pair<int, Vec2>> twice{{1, Vec2(0.1, 0.1)}, {1, Vec2(0.2, 0.1)}};
  EXPECT_THROW(f.addKeyframe(0.1, s.pims[0], twice), std::invalid_argument);
  EXPECT_NO_THROW(f.addKeyframe(0.1, s.pims[0], s.obs[1]));
  EXPECT_EQ(f.numKeyframes(), 2);
}

// Each landmark seen for 6 keyframes and again 40 keyframes later, with a cache horizon of 5 keyframes:
// the update that sees an old point again relinearizes it when its step exceeds the threshold (here
// 0.05 m), so the estimate after the last update stays near its graph's batch solution. Measured: 2.5
// cm from it at most (4.2 cm with the default 0.1 m; 9.6 cm when only the horizon's own points were
// relinearized).
TEST(IncrementalSmoother, AnOldPointSeenAgainIsRelinearizedByTheUpdateThatSeesIt) {
  const int K = 120, L = 160;
  const Sim s = simulate(K, L, 3.0);
  const auto obs = banded(s, L, 4, 6);
  VisionOptions vo;
  vo.model = VisionModel::kLandmark;
  IncrementalOptions io;
  io.cached_keyframes = 5;
  io.reobserved_relinearize_threshold = io.relinearize_threshold;  // 0.05
  IncrementalSmoother f(vo, io);
  f.initialize(0.0, s.truth[0], priorCov(), obs[0]);
  for (int k = 1; k < K; ++k) f.addKeyframe(0.1 * k, s.pims[k - 1], obs[k]);
  const std::vector<KeyframeEstimate> last = f.history();
  f.converge(60, 1e-9);
  const std::vector<KeyframeEstimate> batch = f.history();
  double err = 0.0;
  for (std::size_t k = 0; k < last.size(); ++k) err = std::max(err, (last[k].x.nav.p - batch[k].x.nav.p).norm());
  EXPECT_LT(err, 0.05);
  io.reobserved_relinearize_threshold = -1.0;
  EXPECT_THROW(IncrementalSmoother(vo, io), std::invalid_argument);
}

}  // namespace
}  // namespace previo

// Supernodal block Cholesky (BlockCholesky) and the keyframe BlockSystem's sparse path against dense LLT.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>
#include <set>

#include "previo/graph/block_cholesky.h"
#include "previo/graph/block_system.h"

namespace previo {
namespace {

// Random SPD keyframe system: IMU-like chain blocks (full 15x15) and co-visibility between keyframes
// up to `band` apart plus a few long-range pairs (pose-only 6x6), each the Gram matrix of a random
// factor, plus `damp` on the diagonal.
struct RandomSystem {
  std::vector<std::pair<int, int>> pairs, pose_pairs;
};

RandomSystem randomSystem(int K, int band, int long_range, std::mt19937* rng) {
  RandomSystem s;
  std::uniform_int_distribution<int> kf(0, K - 1);
  std::set<std::pair<int, int>> pose;
  for (int k = 0; k + 1 < K; ++k) s.pairs.emplace_back(k, k + 1);
  for (int k = 0; k < K; ++k)
    for (int d = 1; d <= band && k + d < K; ++d) pose.emplace(k, k + d);
  for (int q = 0; q < long_range && K > 2; ++q) {
    const int a = kf(*rng), b = kf(*rng);
    if (a != b) pose.emplace(std::min(a, b), std::max(a, b));
  }
  s.pose_pairs.assign(pose.begin(), pose.end());
  return s;
}

void fill(const RandomSystem& s, int K, double damp, std::mt19937* rng, BlockSystem* sys) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < K; ++k) sys->add(k, k, damp * Mat15::Identity());
  for (int pose = 0; pose < 2; ++pose)
    for (const auto& ij : pose ? s.pose_pairs : s.pairs) {
      const int d = pose ? 6 : 15;
      Eigen::MatrixXd A(d + 2, 2 * d);
      for (int i = 0; i < A.size(); ++i) A.data()[i] = n(*rng);
      const Eigen::MatrixXd G = A.transpose() * A;
      Mat15 Gii = Mat15::Zero(), Gij = Mat15::Zero(), Gjj = Mat15::Zero();
      Gii.topLeftCorner(d, d) = G.topLeftCorner(d, d);
      Gij.topLeftCorner(d, d) = G.topRightCorner(d, d);
      Gjj.topLeftCorner(d, d) = G.bottomRightCorner(d, d);
      sys->add(ij.first, ij.first, Gii);
      sys->add(ij.first, ij.second, Gij);
      sys->add(ij.second, ij.second, Gjj);
    }
}

// The same random values into a dense-path and a sparse-path system; rng then moves past them.
void fillBoth(const RandomSystem& s, int K, std::mt19937* rng, BlockSystem* dense, BlockSystem* sparse) {
  for (BlockSystem* sys : {dense, sparse}) {
    std::mt19937 r = *rng;
    fill(s, K, 1e-2, &r, sys);
  }
  rng->discard(1000);
}

// y = H x from the stored upper blocks (no dense matrix, for large systems).
Eigen::VectorXd multiply(const BlockSystem& sys, const Eigen::VectorXd& x) {
  Eigen::VectorXd y = Eigen::VectorXd::Zero(x.size());
  for (int i = 0; i < sys.numKeyframes(); ++i)
    for (int j = i; j < sys.numKeyframes(); ++j) {
      const int b = sys.index(i, j);
      if (b < 0) continue;
      Mat15 B = Mat15::Zero();
      if (sys.poseOnly(b))
        B.topLeftCorner<6, 6>() = const_cast<BlockSystem&>(sys).pose(b);
      else
        B = sys.block(b);
      if (i == j) {
        const Mat15 S = B.selfadjointView<Eigen::Upper>();
        y.segment<15>(15 * i) += S * x.segment<15>(15 * i);
      } else {
        y.segment<15>(15 * i) += B * x.segment<15>(15 * j);
        y.segment<15>(15 * j) += B.transpose() * x.segment<15>(15 * i);
      }
    }
  return y;
}

TEST(BlockCholesky, SparseSolveAndInverseColumnsAgreeWithDenseLLT) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int K : {1, 2, 5, 17, 40}) {
    const RandomSystem s = randomSystem(K, 4, K / 3, &rng);
    BlockSystem dense(K, s.pairs, 1 << 30, s.pose_pairs), sparse(K, s.pairs, 0, s.pose_pairs);
    fillBoth(s, K, &rng, &dense, &sparse);
    Eigen::VectorXd rhs(15 * K), damping(15 * K), xd, xs;
    for (int i = 0; i < rhs.size(); ++i) {
      rhs[i] = n(rng);
      damping[i] = 1e-3 * std::abs(n(rng));
    }
    ASSERT_TRUE(dense.solve(damping, rhs, &xd)) << K;
    ASSERT_TRUE(sparse.solve(damping, rhs, &xs)) << K;
    Eigen::MatrixXd H = dense.dense();
    H.diagonal() += damping;
    const Eigen::VectorXd x = H.llt().solve(rhs);
    EXPECT_LT((xs - x).norm(), 1e-10 * x.norm()) << K;
    EXPECT_LT((xd - x).norm(), 1e-10 * x.norm()) << K;

    const std::vector<int> kfs = K > 3 ? std::vector<int>{0, K / 2, K - 1} : std::vector<int>{K - 1};
    Eigen::MatrixXd Cd, Cs;
    ASSERT_TRUE(dense.inverseColumns(kfs, &Cd));
    ASSERT_TRUE(sparse.inverseColumns(kfs, &Cs));
    EXPECT_LT((Cs - Cd).norm(), 1e-10 * Cd.norm()) << K;
    const Eigen::MatrixXd Hinv = dense.dense().inverse();
    for (std::size_t a = 0; a < kfs.size(); ++a)
      EXPECT_LT((Cs.middleCols<15>(15 * a) - Hinv.middleCols<15>(15 * kfs[a])).norm(), 1e-10 * Hinv.norm()) << K;
  }
}

// BlockSystem::marginal: the trailing keyframes' block from the dense factor alone, any other set (and
// the sparse path) from inverseColumns; all against the rows of the dense inverseColumns.
TEST(BlockCholesky, MarginalIsTheKeyframesBlockOfTheInverse) {
  std::mt19937 rng(11);
  for (int K : {1, 2, 6, 20}) {
    const RandomSystem s = randomSystem(K, 4, K / 3, &rng);
    BlockSystem dense(K, s.pairs, 1 << 30, s.pose_pairs), sparse(K, s.pairs, 0, s.pose_pairs);
    fillBoth(s, K, &rng, &dense, &sparse);
    std::vector<std::vector<int>> sets{{K - 1}};
    if (K > 1) sets.push_back({K - 2, K - 1});
    if (K > 2) sets.push_back({0, K - 1});
    for (const auto& kfs : sets) {
      Eigen::MatrixXd cols, ref(15 * kfs.size(), 15 * kfs.size()), Cd, Cs;
      ASSERT_TRUE(dense.inverseColumns(kfs, &cols));
      for (std::size_t a = 0; a < kfs.size(); ++a) ref.middleRows<15>(15 * a) = cols.middleRows<15>(15 * kfs[a]);
      ASSERT_TRUE(dense.marginal(kfs, &Cd));
      ASSERT_TRUE(sparse.marginal(kfs, &Cs));
      EXPECT_LT((Cd - ref).norm(), 1e-10 * ref.norm()) << K << " " << kfs.size();
      EXPECT_LT((Cs - ref).norm(), 1e-10 * ref.norm()) << K << " " << kfs.size();
      EXPECT_EQ((Cd - Cd.transpose()).norm(), 0.0);
    }
  }
}

TEST(BlockCholesky, LargeBandedSystemSolvesToRoundOff) {
  // The batch bench's shape: 600 keyframes, co-visibility 30 keyframes wide, long-range loops.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const int K = 600;
  const RandomSystem s = randomSystem(K, 30, 200, &rng);
  BlockSystem sys(K, s.pairs, 0, s.pose_pairs);
  fill(s, K, 1e-2, &rng, &sys);
  Eigen::VectorXd rhs(15 * K), x;
  for (int i = 0; i < rhs.size(); ++i) rhs[i] = n(rng);
  ASSERT_TRUE(sys.solve(Eigen::VectorXd::Zero(15 * K), rhs, &x));
  EXPECT_LT((multiply(sys, x) - rhs).norm(), 1e-10 * rhs.norm());
}

TEST(BlockCholesky, ReportsSystemsThatAreNotPositiveDefinite) {
  std::mt19937 rng(7);
  const int K = 40;
  const RandomSystem s = randomSystem(K, 4, 10, &rng);
  const std::mt19937 values = rng;
  for (int dense_max : {1 << 30, 0}) {
    BlockSystem sys(K, s.pairs, dense_max, s.pose_pairs);
    std::mt19937 r = values;
    fill(s, K, 1e-2, &r, &sys);
    Eigen::VectorXd rhs = Eigen::VectorXd::Ones(15 * K), x, damping = Eigen::VectorXd::Zero(15 * K);
    ASSERT_TRUE(sys.solve(damping, rhs, &x));
    damping[15 * 23 + 7] = -1e6;  // one negative direction
    EXPECT_FALSE(sys.solve(damping, rhs, &x)) << dense_max;
    // Keyframe 31's gyro bias without information: zero rows and columns, an exactly singular H.
    sys.block(sys.index(31, 31)).bottomRows<3>().setZero();
    sys.block(sys.index(31, 31)).rightCols<3>().setZero();
    sys.block(sys.index(30, 31)).rightCols<3>().setZero();
    sys.block(sys.index(31, 32)).bottomRows<3>().setZero();
    EXPECT_FALSE(sys.solve(Eigen::VectorXd::Zero(15 * K), rhs, &x)) << dense_max;
    Eigen::MatrixXd cols;
    EXPECT_FALSE(sys.inverseColumns({3}, &cols)) << dense_max;
    EXPECT_FALSE(sys.marginal({K - 1}, &cols)) << dense_max;
  }
}

TEST(BlockCholesky, MixedNodeSizesAndOrderingsAgree) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_int_distribution<int> sz(1, 10);
  const int N = 60;
  std::vector<int> sizes(N), start(N);
  int dim = 0;
  for (int a = 0; a < N; ++a) {
    sizes[a] = sz(rng);
    start[a] = dim;
    dim += sizes[a];
  }
  std::uniform_int_distribution<int> node(0, N - 1);
  std::set<std::pair<int, int>> pat;
  for (int q = 0; q < 150; ++q) {
    const int a = node(rng), b = node(rng);
    if (a != b) pat.emplace(std::min(a, b), std::max(a, b));
  }
  Eigen::MatrixXd H = 1e-2 * Eigen::MatrixXd::Identity(dim, dim);
  for (const auto& ab : pat) {  // Gram matrix of a random factor on (a, b)
    const int m = sizes[ab.first] + sizes[ab.second];
    Eigen::MatrixXd A(m, m);
    for (int i = 0; i < A.size(); ++i) A.data()[i] = n(rng);
    const Eigen::MatrixXd G = A.transpose() * A;
    const int sa = sizes[ab.first];
    H.block(start[ab.first], start[ab.first], sa, sa) += G.topLeftCorner(sa, sa);
    H.block(start[ab.first], start[ab.second], sa, m - sa) += G.topRightCorner(sa, m - sa);
    H.block(start[ab.second], start[ab.first], m - sa, sa) += G.bottomLeftCorner(m - sa, sa);
    H.block(start[ab.second], start[ab.second], m - sa, m - sa) += G.bottomRightCorner(m - sa, m - sa);
  }
  const std::vector<std::pair<int, int>> pattern(pat.begin(), pat.end());
  Eigen::MatrixXd rhs(dim, 3);
  for (int i = 0; i < rhs.size(); ++i) rhs.data()[i] = n(rng);
  const Eigen::MatrixXd x = H.llt().solve(rhs);
  for (auto ord : {BlockCholesky::Ordering::kNatural, BlockCholesky::Ordering::kAmd}) {
    BlockCholesky C(sizes, pattern, ord);
    ASSERT_EQ(C.dim(), dim);
    for (int rep = 0; rep < 2; ++rep) {  // refactorization reuses the symbolic structure
      C.setZero();
      for (int a = 0; a < N; ++a) C.add(C.slot(a, a), H.block(start[a], start[a], sizes[a], sizes[a]));
      for (const auto& ab : pattern) {
        const bool flip = rep == 1;  // the pair either way round
        const int a = flip ? ab.second : ab.first, b = flip ? ab.first : ab.second;
        C.add(C.slot(a, b), H.block(start[a], start[b], sizes[a], sizes[b]));
      }
      ASSERT_TRUE(C.factorize());
      Eigen::MatrixXd y = rhs;
      C.solveInPlace(y);
      EXPECT_LT((y - x).norm(), 1e-10 * x.norm());
    }
  }
}

TEST(BlockCholesky, RelaxedSupernodesWithExplicitZerosSolveExactly) {
  // A tridiagonal chain of 3-dim nodes with an arrow to the last node: every column misses the row of
  // its grandchild, so no two columns form a fundamental supernode; relaxed ones hold explicit zeros.
  const int N = 80;
  std::vector<int> sizes(N, 3);
  std::vector<std::pair<int, int>> pattern;
  for (int a = 0; a + 1 < N; ++a) pattern.emplace_back(a, a + 1);
  pattern.emplace_back(0, N - 1);
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const int dim = 3 * N;
  Eigen::MatrixXd H = 1e-2 * Eigen::MatrixXd::Identity(dim, dim);
  for (const auto& ab : pattern) {
    Eigen::MatrixXd A(8, 6);
    for (int i = 0; i < A.size(); ++i) A.data()[i] = n(rng);
    const Eigen::MatrixXd G = A.transpose() * A;
    const int a = 3 * ab.first, b = 3 * ab.second;
    H.block(a, a, 3, 3) += G.topLeftCorner(3, 3);
    H.block(a, b, 3, 3) += G.topRightCorner(3, 3);
    H.block(b, a, 3, 3) += G.bottomLeftCorner(3, 3);
    H.block(b, b, 3, 3) += G.bottomRightCorner(3, 3);
  }
  BlockCholesky C(sizes, pattern, BlockCholesky::Ordering::kNatural);
  EXPECT_LT(C.numSupernodes(), N / 4);
  for (int a = 0; a < N; ++a) C.add(C.slot(a, a), H.block(3 * a, 3 * a, 3, 3));
  for (const auto& ab : pattern) C.add(C.slot(ab.first, ab.second), H.block(3 * ab.first, 3 * ab.second, 3, 3));
  ASSERT_TRUE(C.factorize());
  Eigen::MatrixXd rhs(dim, 2);
  for (int i = 0; i < rhs.size(); ++i) rhs.data()[i] = n(rng);
  Eigen::MatrixXd y = rhs;
  C.solveInPlace(y);
  EXPECT_LT((y - H.llt().solve(rhs)).norm(), 1e-10 * y.norm());
}

TEST(BlockSystem, PointVariablesGiveTheSchurComplementStep) {
  // Keyframe system plus 3-dim point variables coupled to the poses observing them: the keyframe part
  // of the solution must be the solution of the keyframe system with the points eliminated (and the
  // point steps their back-substitution), i.e. the solution of the augmented system.
  std::mt19937 rng(8);
  std::normal_distribution<double> n(0.0, 1.0);
  const int K = 40, P = 12;
  const RandomSystem s = randomSystem(K, 2, 3, &rng);
  std::uniform_int_distribution<int> kf(0, K - 1);
  std::vector<std::vector<int>> obs(P);
  for (auto& o : obs)
    for (int v = 0; v < 6; ++v) o.push_back(kf(rng));  // repeats allowed: two views from one keyframe
  BlockSystem sys(K, s.pairs, 0, s.pose_pairs, obs);
  EXPECT_EQ(sys.numPoints(), P);
  fill(s, K, 1.0, &rng, &sys);
  const int dim = 15 * K;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(dim + 3 * P, dim + 3 * P);
  A.topLeftCorner(dim, dim) = sys.dense();
  std::vector<BlockSystem::Point> pts(P);
  std::vector<std::vector<Eigen::Matrix<double, 6, 3>>> Hkp(P);
  for (int q = 0; q < P; ++q) {
    Eigen::MatrixXd J(2 * obs[q].size() + 1, 3);
    for (int i = 0; i < J.size(); ++i) J.data()[i] = n(rng);
    pts[q].H = J.transpose() * J;
    for (int i = 0; i < 3; ++i) pts[q].rhs[i] = n(rng);
    for (int k : obs[q]) {
      Eigen::Matrix<double, 6, 3> C;
      for (int i = 0; i < C.size(); ++i) C.data()[i] = 0.3 * n(rng);
      Hkp[q].push_back(C);
      A.block<6, 3>(15 * k, dim + 3 * q) += C;
      A.block<3, 6>(dim + 3 * q, 15 * k) += C.transpose();
    }
    pts[q].H_pose_point = Hkp[q].data();
    A.block<3, 3>(dim + 3 * q, dim + 3 * q) = pts[q].H;
  }
  const Eigen::VectorXd damp = Eigen::VectorXd::Constant(dim, 0.5);
  A.topLeftCorner(dim, dim).diagonal() += damp;
  Eigen::VectorXd rhs(dim), b(dim + 3 * P), x;
  for (int i = 0; i < dim; ++i) rhs[i] = n(rng);
  b.head(dim) = rhs;
  for (int q = 0; q < P; ++q) b.segment<3>(dim + 3 * q) = pts[q].rhs;
  std::vector<Vec3> dp;
  ASSERT_TRUE(sys.solve(damp, rhs, &x, {}, pts, &dp));
  const Eigen::VectorXd ref = A.llt().solve(b);
  EXPECT_LT((x - ref.head(dim)).norm(), 1e-9 * ref.norm());
  ASSERT_EQ(dp.size(), static_cast<std::size_t>(P));
  for (int q = 0; q < P; ++q) EXPECT_LT((dp[q] - ref.segment<3>(dim + 3 * q)).norm(), 1e-9 * ref.norm());
  // Misuse is an error: points on the dense path, a missing Point, covariances of an augmented system.
  EXPECT_THROW(BlockSystem(K, s.pairs, 100000, s.pose_pairs, obs), std::invalid_argument);
  EXPECT_THROW(BlockSystem(K, s.pairs, 0, s.pose_pairs, {{0, K}}), std::invalid_argument);
  pts.pop_back();
  EXPECT_THROW(sys.solve(damp, rhs, &x, {}, pts, &dp), std::invalid_argument);
  Eigen::MatrixXd cols;
  EXPECT_THROW(sys.inverseColumns({0}, &cols), std::logic_error);
}

TEST(BlockCholesky, BadInputThrows) {
  EXPECT_THROW(BlockCholesky({}, {}), std::invalid_argument);
  EXPECT_THROW(BlockCholesky({6, 0}, {}), std::invalid_argument);
  EXPECT_THROW(BlockCholesky({6, 9}, {{0, 2}}), std::invalid_argument);
  BlockCholesky C({6, 9, 6}, {{0, 1}});
  EXPECT_NO_THROW(C.slot(1, 0));
  EXPECT_THROW(C.slot(0, 2), std::invalid_argument);
  EXPECT_NO_THROW(C.add(C.slot(1, 0), Eigen::MatrixXd::Zero(9, 6)));
  EXPECT_THROW(C.add(C.slot(0, 1), Eigen::MatrixXd::Zero(9, 6)), std::invalid_argument);
  Eigen::MatrixXd X(20, 1);
  EXPECT_THROW(C.solveInPlace(X), std::invalid_argument);
}

}  // namespace
}  // namespace previo

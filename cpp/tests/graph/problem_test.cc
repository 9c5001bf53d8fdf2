// Problem::addFactor holds every factor to the solver's fixed-size arrays: at most kFactorMaxKeys keys
// and kFactorMaxRows rows, keys that exist. linearizePrior, which uses the block structure of the local
// Jacobians, gives J^T H J and J^T (H d + b) of the full products.
#include "previo/graph/problem.h"

#include <gtest/gtest.h>

#include <Eigen/QR>

#include "previo/graph/prior_factor.h"

#include <numeric>
#include <stdexcept>

namespace previo {
namespace {

class ZeroFactor : public KeyframeFactor {
 public:
  ZeroFactor(std::vector<int> keys, int rows) : KeyframeFactor(std::move(keys)), rows_(rows) {}
  int dim() const override { return rows_; }
  void linearize(const KeyframeState* const*, FactorResidual* r, FactorJacobian* J) const override {
    r->setZero(rows_);
    for (std::size_t k = 0; k < keys().size(); ++k) J[k].setZero(rows_, 15);
  }
  FactorResidual residual(const KeyframeState* const*) const override { return FactorResidual::Zero(rows_); }
  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override {
    return std::make_shared<ZeroFactor>(keys, rows_);
  }

 private:
  int rows_;
};

std::vector<int> firstKeys(int n) {
  std::vector<int> k(n);
  std::iota(k.begin(), k.end(), 0);
  return k;
}

TEST(Problem, AddFactorChecksKeysAndRowsAgainstTheSolverLimits) {
  Problem p;
  for (int k = 0; k <= kFactorMaxKeys; ++k) p.addKeyframe(KeyframeState());
  p.addFactor(std::make_shared<ZeroFactor>(firstKeys(kFactorMaxKeys), kFactorMaxRows));
  EXPECT_EQ(p.factors().size(), 1u);
  EXPECT_DOUBLE_EQ(p.cost(), 0.0);
  EXPECT_THROW(p.addFactor(std::make_shared<ZeroFactor>(firstKeys(kFactorMaxKeys + 1), 3)), std::invalid_argument);
  EXPECT_THROW(p.addFactor(std::make_shared<ZeroFactor>(firstKeys(0), 3)), std::invalid_argument);
  EXPECT_THROW(p.addFactor(std::make_shared<ZeroFactor>(firstKeys(2), kFactorMaxRows + 1)), std::invalid_argument);
  EXPECT_THROW(p.addFactor(std::make_shared<ZeroFactor>(std::vector<int>{0, kFactorMaxKeys + 1}, 3)),
               std::invalid_argument);
  EXPECT_EQ(p.factors().size(), 1u);
}

TEST(Problem, LinearizePriorIsTheFullProductOfTheLocalJacobians) {
  std::srand(3);
  LinearPrior pr;
  std::vector<KeyframeState> states;
  for (int k = 0; k < 3; ++k) {
    pr.keys.push_back(k);
    const Vec15 d = 0.3 * Vec15::Random();
    pr.linearization.push_back(KeyframeState().retract(Vec15::Random()));
    states.push_back(pr.linearization.back().retract(d));  // away from the linearization point
  }
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(45, 45);
  pr.H = A * A.transpose();
  pr.b = Eigen::VectorXd::Random(45);
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  linearizePrior(pr, states, &H, &g);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(45, 45);
  Eigen::VectorXd d(45);
  for (int k = 0; k < 3; ++k) {
    J.block<15, 15>(15 * k, 15 * k) = localJacobian(pr.linearization[k], states[k]);
    d.segment<15>(15 * k) = pr.linearization[k].local(states[k]);
  }
  EXPECT_LT((H - J.transpose() * pr.H * J).norm(), 1e-12 * pr.H.norm());
  EXPECT_LT((g - J.transpose() * (pr.H * d + pr.b)).norm(), 1e-12 * g.norm());
}

// A prior whose rows 5..9 are exactly zero (a keyframe's velocity and biases that only landmarks tie to
// the oldest one): positive semi-definite, it is kept as it is; with one negative direction among the
// other rows, that direction (and b's components along it and the zero rows) is dropped, the rest kept.
TEST(Problem, APriorKeepsItsPositiveSemiDefinitePartAndItsZeroRows) {
  std::srand(5);
  const int n = 15, z0 = 5, nz = 5;
  Eigen::MatrixXd Q = Eigen::MatrixXd(Eigen::HouseholderQR<Eigen::MatrixXd>(Eigen::MatrixXd::Random(n - nz, n - nz)).householderQ());
  Eigen::VectorXd l = Eigen::VectorXd::LinSpaced(n - nz, 1.0, 10.0);
  auto embed = [&](const Eigen::MatrixXd& M) {  // rows and columns z0..z0+nz-1 zero
    std::vector<int> at;
    for (int i = 0; i < n; ++i)
      if (i < z0 || i >= z0 + nz) at.push_back(i);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    H(at, at) = M;
    return H;
  };
  LinearPrior pr;
  pr.H = embed(Q * l.asDiagonal() * Q.transpose());
  pr.b = pr.H * Eigen::VectorXd::Random(n);  // in the range of H
  const LinearPrior psd = pr;
  projectPositiveSemidefinite(&pr);
  EXPECT_EQ(pr.H, psd.H);
  EXPECT_EQ(pr.b, psd.b);

  l[0] = -3.0;  // one clearly negative direction, Q.col(0)
  pr.H = embed(Q * l.asDiagonal() * Q.transpose());
  const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
  pr.b = b;
  projectPositiveSemidefinite(&pr);
  l[0] = 0.0;
  EXPECT_LT((pr.H - embed(Q * l.asDiagonal() * Q.transpose())).norm(), 1e-12 * pr.H.norm());
  EXPECT_LT(pr.H.middleRows(z0, nz).norm(), 1e-12 * pr.H.norm());  // zero to round-off (the eigenvectors mix them)
  Eigen::MatrixXd Qf = Eigen::MatrixXd::Zero(n, n - nz);  // Q's columns in the full space
  for (int i = 0, j = 0; i < n; ++i)
    if (i < z0 || i >= z0 + nz) Qf.row(i) = Q.row(j++);
  const Eigen::MatrixXd kept = Qf.rightCols(n - nz - 1);  // the positive directions
  EXPECT_LT((pr.b - kept * (kept.transpose() * b)).norm(), 1e-12 * b.norm());  // b along them only

  pr.H.setZero();  // an all-zero prior stays zero
  pr.b.setZero();
  projectPositiveSemidefinite(&pr);
  EXPECT_EQ(pr.H.norm(), 0.0);
  EXPECT_EQ(pr.b.norm(), 0.0);
}

}  // namespace
}  // namespace previo

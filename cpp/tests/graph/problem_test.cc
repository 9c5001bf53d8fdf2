// Problem::addFactor holds every factor to the solver's fixed-size arrays: at most kFactorMaxKeys keys
// and kFactorMaxRows rows, keys that exist. linearizePrior, which uses the block structure of the local
// Jacobians, gives J^T H J and J^T (H d + b) of the full products.
#include "previo/graph/problem.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace previo

// Problem::addFactor holds every factor to the solver's fixed-size arrays: at most kFactorMaxKeys keys
// and kFactorMaxRows rows, keys that exist.
#include "previo/graph/problem.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace previo

#include "previo/graph/whitened_factor.h"

#include <Eigen/Cholesky>
#include <stdexcept>
#include <string>

namespace previo {

WhitenedFactor::WhitenedFactor(int i, int j, const Mat9& covariance, const char* who)
    : KeyframeFactor({i, j}), diagonal_(false) {
  Eigen::LLT<Mat9> llt(covariance);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument(std::string(who) + ": covariance is not positive definite");
  W_ = llt.matrixL().solve(Mat9::Identity());
}

WhitenedFactor::WhitenedFactor(int i, int j, const Vec9& w) : KeyframeFactor({i, j}), W_(w.asDiagonal()), diagonal_(true) {}

template <typename M>
void WhitenedFactor::whiten(M* m) const {
  if (diagonal_)
    *m = W_.diagonal().asDiagonal() * *m;
  else
    *m = W_ * *m;
}

void WhitenedFactor::linearize(const KeyframeState* const* x, FactorResidual* r, FactorJacobian* J) const {
  *r = evaluate(*x[0], *x[1], &J[0], &J[1]);
  whiten(r);
  whiten(&J[0]);
  whiten(&J[1]);
}

FactorResidual WhitenedFactor::residual(const KeyframeState* const* x) const {
  FactorResidual r = evaluate(*x[0], *x[1]);
  whiten(&r);
  return r;
}

}  // namespace previo

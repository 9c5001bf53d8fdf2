// Base of the 9-row factors between two keyframes that whiten an unwhitened residual e (the manifold
// IMU factor, the Euler-angle IMU factor, the naive per-sample IMU factor): the whitened residual is
// W e and its Jacobians W de/dx, with W^T W = Sigma^{-1} (W = L^{-1} for Sigma = L L^T, or a diagonal of
// 1 / sigma). The whitening is written here once; a derived factor writes only evaluate().
#pragma once
#include "previo/graph/factor.h"

namespace previo {

class WhitenedFactor : public KeyframeFactor {
 public:
  int dim() const final { return 9; }
  void linearize(const KeyframeState* const* states, FactorResidual* r, FactorJacobian* J) const final;
  FactorResidual residual(const KeyframeState* const* states) const final;

  // Unwhitened residual e; if Ji / Jj are given, de/dx_i and de/dx_j (9x15).
  virtual Vec9 evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji = nullptr,
                        FactorJacobian* Jj = nullptr) const = 0;
  // W, lower triangular (diagonal for a diagonal whitening).
  const Mat9& sqrtInformation() const { return W_; }

 protected:
  // From a covariance (9x9); throws std::invalid_argument, naming `who`, if it is not positive definite.
  WhitenedFactor(int i, int j, const Mat9& covariance, const char* who);
  // From the diagonal of W (1 / sigma per row).
  WhitenedFactor(int i, int j, const Vec9& sqrt_information_diagonal);

 private:
  template <typename M>
  void whiten(M* m) const;

  Mat9 W_;
  bool diagonal_;
};

}  // namespace previo

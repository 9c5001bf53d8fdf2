// Preintegrated IMU factor, Forster et al. eq. (37), on keyframes x_i (including its bias) and x_j.
// Residual order [r_dR, r_dp, r_dv] (the covariance order of PreintegratedImu), with the bias-corrected
// deltas of eq. (36) at b_i; whitened by the preintegration covariance. Jacobians: docs/backend.md.
#pragma once
#include <memory>

#include "previo/graph/factor.h"
#include "previo/imu/preintegrated_imu.h"

namespace previo {

class ImuFactor : public KeyframeFactor {
 public:
  // Throws std::invalid_argument if the preintegration is empty or its covariance is not positive
  // definite.
  ImuFactor(int i, int j, const PreintegratedImu& pim);

  int dim() const override { return 9; }
  void linearize(const KeyframeState* const* states, FactorResidual* r, FactorJacobian* J) const override;
  FactorResidual residual(const KeyframeState* const* states) const override;
  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override;

  // Unwhitened residual of eq. (37); if Ji / Jj are given, their Jacobians (9x15).
  Vec9 evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji = nullptr,
                FactorJacobian* Jj = nullptr) const;
  const PreintegratedImu& preintegrated() const { return pim_; }
  // W = L^{-1} for Sigma = L L^T, so W^T W = Sigma^{-1}; whitened residual = W r.
  const Mat9& sqrtInformation() const { return W_; }

 private:
  PreintegratedImu pim_;
  Mat9 W_;
};

}  // namespace previo

// Preintegrated IMU factor, Forster et al. eq. (37), on keyframes x_i (including its bias) and x_j.
// Residual order [r_dR, r_dp, r_dv] (the covariance order of PreintegratedImu), built by
// PreintegratedImu::error from the bias-corrected deltas of eq. (36) at b_i; whitened by the
// preintegration covariance (graph/whitened_factor.h). Jacobians: docs/backend.md.
#pragma once
#include <memory>

#include "previo/graph/whitened_factor.h"
#include "previo/imu/preintegrated_imu.h"

namespace previo {

class ImuFactor : public WhitenedFactor {
 public:
  // Throws std::invalid_argument if the preintegration is empty or its covariance is not positive
  // definite.
  ImuFactor(int i, int j, const PreintegratedImu& pim);

  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override;

  // Unwhitened residual of eq. (37); if Ji / Jj are given, their Jacobians (9x15).
  Vec9 evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji = nullptr,
                FactorJacobian* Jj = nullptr) const override;
  const PreintegratedImu& preintegrated() const { return pim_; }

 private:
  PreintegratedImu pim_;
};

}  // namespace previo

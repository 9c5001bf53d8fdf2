// Bias random-walk factor, Forster et al. eq. (40): r = [b_a,j - b_a,i; b_g,j - b_g,i] with covariance
// diag(sigma_ba^2 dt, sigma_bg^2 dt) (continuous random-walk densities, docs/conventions.md).
#pragma once
#include "previo/graph/factor.h"
#include "previo/imu/imu_params.h"

namespace previo {

class BiasRandomWalkFactor : public KeyframeFactor {
 public:
  // Throws std::invalid_argument if dt <= 0 or a random-walk density is zero.
  BiasRandomWalkFactor(int i, int j, double dt, const ImuParams& params);
  BiasRandomWalkFactor(int i, int j, double dt, double accel_random_walk, double gyro_random_walk);

  int dim() const override { return 6; }
  void linearize(const KeyframeState* const* states, FactorResidual* r, FactorJacobian* J) const override;
  FactorResidual residual(const KeyframeState* const* states) const override;
  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override;

 private:
  double dt_;
  Vec6 w_;  // 1 / sigma per row
};

}  // namespace previo

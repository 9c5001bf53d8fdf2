// Factor of the Euler-angle preintegration (Liu eqs. 15-30) on keyframes x_i (including its bias) and
// x_j, in the same back-end as the manifold ImuFactor. Residual order [r_p, r_v, r_A]:
//   r_p = R_i^T (p_j - p_i - v_i T - 1/2 g T^2) - Delta p(b_i)
//   r_v = R_i^T (v_j - v_i - g T) - Delta v(b_i)
//   r_A = wrap(A(R_j^T R_i) - Delta A(b_i))        (A(.) = rotationToEuler, Liu's "fn" of eqs. 28-29)
// with the first-order bias correction of Liu section 3.1, whitened by the preintegration covariance
// (graph/whitened_factor.h).
// Jacobians wrt the right perturbations of the keyframe states (docs/liu.md); A enters through
// dA = -E^{-1} R(A) dphi_i and dA = E^{-1} dphi_j. Throws GimbalLockError if the relative rotation of the
// states is within the gimbal-lock margin.
#pragma once
#include "previo/graph/whitened_factor.h"
#include "previo/imu/euler_preintegration.h"

namespace previo {

class EulerImuFactor : public WhitenedFactor {
 public:
  // Throws std::invalid_argument if the preintegration is empty or its covariance not positive definite.
  EulerImuFactor(int i, int j, const EulerPreintegratedImu& pim);

  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override;

  // Unwhitened residual [r_p, r_v, r_A]; if Ji / Jj are given, their Jacobians (9x15).
  Vec9 evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji = nullptr,
                FactorJacobian* Jj = nullptr) const override;
  const EulerPreintegratedImu& preintegrated() const { return pim_; }

 private:
  EulerPreintegratedImu pim_;
};

}  // namespace previo

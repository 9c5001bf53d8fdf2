// Prior on one keyframe: r = W local(x0, x), local in the keyframe tangent order (graph/keyframe_state.h).
// W (m x 15, m <= 15) is a square-root information; rows may cover any subset of the state (a pose
// prior has 6 rows, a velocity prior 3, a bias prior 6, a full prior 15).
#pragma once
#include "previo/graph/factor.h"

namespace previo {

class PriorFactor : public KeyframeFactor {
 public:
  PriorFactor(int key, const KeyframeState& prior, const FactorJacobian& sqrt_information);

  // Priors from standard deviations on the parts of the state.
  static PriorFactor pose(int key, const KeyframeState& prior, double sigma_rot, double sigma_pos);
  static PriorFactor velocity(int key, const KeyframeState& prior, double sigma_vel);
  static PriorFactor bias(int key, const KeyframeState& prior, double sigma_acc, double sigma_gyro);
  // Full 15-dof prior from a covariance (15x15, positive definite) in the tangent order.
  static PriorFactor fromCovariance(int key, const KeyframeState& prior, const Mat15& covariance);

  int dim() const override { return static_cast<int>(W_.rows()); }
  void linearize(const KeyframeState* const* states, FactorResidual* r, FactorJacobian* J) const override;
  FactorResidual residual(const KeyframeState* const* states) const override;
  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override;

  const KeyframeState& prior() const { return prior_; }

 private:
  KeyframeState prior_;
  FactorJacobian W_;
};

// d local(x0, x [+] d) / d d at d = 0, for a keyframe state (block-diagonal: J_r^{-1} on rotation,
// R0^T R on position, identities elsewhere).
Mat15 localJacobian(const KeyframeState& x0, const KeyframeState& x);

}  // namespace previo

// Naive full-rate VIN (Liu section 2, appendix B): a state at every IMU sample and, between consecutive
// samples k and k+1, the per-sample residuals of eqs. (31)-(33), in their exact zero-order-hold form
// (docs/liu.md; Liu's Euler-angle eq. 31 is the first-order expansion of the rotation row):
//   r_w = Log(R_k^T R_k+1) / dt + b_g,k - gyro_k                       (31)
//   r_a = R_k^T ((v_k+1 - v_k) / dt - g) + b_a,k - acc_k               (32)
//   r_p = p_k+1 - p_k - 1/2 (v_k + v_k+1) dt                           (33)
// whitened by sqrt(dt) / sigma_g, sqrt(dt) / sigma_a (discrete white noise) and 1 / sigma_p
// (graph/whitened_factor.h). Row (33) is a
// kinematic identity of the model (exact at the truth), kept as a stiff soft constraint of std sigma_p.
// States are back-end keyframe states (graph/keyframe_state.h); the bias walk between samples is a
// BiasRandomWalkFactor, the vision factors are the Problem's own on the camera-frame states.
#pragma once
#include "previo/graph/whitened_factor.h"
#include "previo/imu/imu_params.h"

namespace previo {

constexpr double kDefaultNaiveSigmaP = 1e-7;  // [m]

class NaiveImuFactor : public WhitenedFactor {
 public:
  // Throws std::invalid_argument on dt <= 0, non-finite samples, sigma_p <= 0 or zero noise densities.
  NaiveImuFactor(int k, int k1, const Vec3& acc, const Vec3& gyro, double dt, const ImuParams& params,
                 double sigma_p = kDefaultNaiveSigmaP);

  std::shared_ptr<KeyframeFactor> cloneWithKeys(const std::vector<int>& keys) const override;

  // Unwhitened residual [r_w, r_a, r_p]; if Jk / Jk1 are given, their Jacobians (9x15).
  Vec9 evaluate(const KeyframeState& xk, const KeyframeState& xk1, FactorJacobian* Jk = nullptr,
                FactorJacobian* Jk1 = nullptr) const override;

 private:
  Vec3 acc_, gyro_;
  double dt_;
  ImuParams params_;
  double sigma_p_;
};

}  // namespace previo

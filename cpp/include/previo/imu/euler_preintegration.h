// Euler-angle preintegration after Lupton & Sukkarieh, Liu's report Algorithms 1-3: inertial deltas
// (Delta p+, Delta v, Delta A) in the body frame at the start of the interval, their 9x9 covariance and
// their 9x6 bias Jacobian. Order everywhere: [Delta p, Delta v, Delta A] (Liu's F_t, Algorithm 3), bias
// columns [b_a, b_g].
//
// Step (zero-order hold over [t_k, t_k+1), docs/conventions.md), a = acc - b_a, w = gyro - b_g:
//   Delta p += Delta v dt + 1/2 R a dt^2,   Delta v += R a dt,   R(Delta A_k+1) = Exp(-w dt) R(Delta A_k),
// R = R(Delta A_k)^T the rotation from body t_k to body t_i. Liu's Algorithm 1 is the first-order (forward
// Euler) version of this step (no 1/2 R a dt^2, Delta A += E^{-1} w dt), and Algorithm 3's F_t, G_t its
// linearization; the exact step is used so that noise-free data integrate exactly (docs/liu.md).
// Algorithm 3 as printed starts from Sigma = I_15; the deltas start known, so Sigma_9 starts at 0 and the
// bias block stays in the bias random-walk factor (imu/bias_factor.h).
//
// Gimbal lock: when |cos beta| of Delta A would fall below min_cos_beta, integrate() throws
// GimbalLockError and leaves the preintegration at the last valid sample.
#pragma once
#include "previo/imu/euler_angles.h"
#include "previo/imu/imu_params.h"

namespace previo {

class EulerPreintegratedImu {
 public:
  explicit EulerPreintegratedImu(const ImuParams& params, const Vec3& bias_acc = Vec3::Zero(),
                                 const Vec3& bias_gyro = Vec3::Zero(), double min_cos_beta = kDefaultMinCosBeta);

  // One sample held over dt > 0 (throws std::invalid_argument on dt <= 0 or non-finite input).
  void integrate(const Vec3& acc, const Vec3& gyro, double dt);

  const Vec3& deltaP() const { return dp_; }
  const Vec3& deltaV() const { return dv_; }
  const Vec3& deltaA() const { return dA_; }
  // R(Delta A)^T: rotation from the current body frame to the body frame at the start.
  const Mat3& deltaRotation() const { return Rt_; }
  double deltaT() const { return dt_sum_; }
  int numSamples() const { return n_; }
  // [Delta p, Delta v, Delta A] and its covariance.
  Vec9 delta() const;
  const Mat9& covariance() const { return cov_; }
  // d [Delta p, Delta v, Delta A] / d [b_a, b_g] at the linearization bias.
  const Mat96& biasJacobian() const { return Jb_; }
  // First-order bias correction of Liu section 3.1: delta() + biasJacobian() [ba - ba0; bg - bg0].
  Vec9 corrected(const Vec3& bias_acc, const Vec3& bias_gyro) const;

  const ImuParams& params() const { return params_; }
  const Vec3& biasAcc() const { return ba_; }
  const Vec3& biasGyro() const { return bg_; }
  double minCosBeta() const { return min_cos_beta_; }

 private:
  ImuParams params_;
  Vec3 ba_, bg_;
  double min_cos_beta_;
  Vec3 dp_ = Vec3::Zero(), dv_ = Vec3::Zero(), dA_ = Vec3::Zero();
  Mat3 Rt_ = Mat3::Identity();
  double dt_sum_ = 0.0;
  int n_ = 0;
  Mat9 cov_ = Mat9::Zero();
  Mat96 Jb_ = Mat96::Zero();
};

}  // namespace previo

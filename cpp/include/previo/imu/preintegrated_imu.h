// On-manifold IMU preintegration, Forster et al. section V (eqs. 25-36).
// Deltas Delta R_ij, Delta v_ij, Delta p_ij at the bias linearization point (b_a, b_g), the 9x9
// covariance of the preintegration noise in error order [dphi, dp, dv] (frame-i additive errors,
// eq. 31-32), and the bias Jacobians for the first-order update of eq. (36).
// Derivation of both recursions: docs/preintegration.md. Internally the rotation error is kept in
// frame i (left perturbation, dtheta = Delta R dphi), where the propagation matrix is I plus cross
// products with one vector; the accessors return Forster's right-perturbation quantities.
#pragma once
#include <cstddef>

#include "previo/geometry/nav_state.h"
#include "previo/imu/imu_params.h"

namespace previo {

// Deltas after the first-order bias correction of eq. (36).
struct ImuDeltas {
  Mat3 R;
  Vec3 v;
  Vec3 p;
};

using Mat9x15 = Eigen::Matrix<double, 9, 15>;

class PreintegratedImu {
 public:
  explicit PreintegratedImu(const ImuParams& params, const Vec3& bias_acc = Vec3::Zero(),
                            const Vec3& bias_gyro = Vec3::Zero());

  // Accepted input: dt in [kMinDt, kMaxDt] s (one nanosecond, the stamp resolution, to an hour) and
  // every component of acc within kMaxAcc m/s^2, of gyro and of the gyro bias within kMaxGyro rad/s, of
  // the accelerometer bias within kMaxAcc: far beyond any sensor's range, and small enough that the
  // deltas and the covariance stay finite. Anything else throws std::invalid_argument.
  static constexpr double kMinDt = 1e-9, kMaxDt = 3600.0, kMaxAcc = 1e6, kMaxGyro = 1e4;

  // One sample held over dt seconds (eq. 24's zero-order hold). Throws std::invalid_argument on input
  // outside the ranges above and leaves the object unchanged.
  void integrate(const Vec3& acc, const Vec3& gyro, double dt);

  // n samples, row-major (n x 3) acc and gyro; dt has n entries, or one if dt_count == 1. All input is
  // checked before any sample is integrated, so a bad row leaves the object unchanged; the error
  // names the row.
  void integrateBatch(const double* acc, const double* gyro, const double* dt, std::size_t n,
                      std::size_t dt_count);

  // Empties the deltas and sets a new bias linearization point.
  void reset(const Vec3& bias_acc, const Vec3& bias_gyro);

  const ImuParams& params() const { return params_; }
  const Vec3& biasAcc() const { return bias_acc_; }
  const Vec3& biasGyro() const { return bias_gyro_; }
  const Mat3& deltaR() const { return dR_; }
  const Vec3& deltaV() const { return dv_; }
  const Vec3& deltaP() const { return dp_; }
  double deltaT() const { return dt_; }
  Mat9 covariance() const;
  Mat3 dR_dbg() const { return dR_.transpose() * dth_dbg_; }
  const Mat3& dv_dba() const { return dv_dba_; }
  const Mat3& dv_dbg() const { return dv_dbg_; }
  const Mat3& dp_dba() const { return dp_dba_; }
  const Mat3& dp_dbg() const { return dp_dbg_; }
  // 9x6, rows [rot, pos, vel], columns [b_a, b_g].
  Mat96 biasJacobian() const;

  // Deltas at bias (b_a, b_g) by the first-order update of eq. (36), the one home of that update, biases
  // within the ranges above (std::invalid_argument otherwise); if J is
  // given, d [dphi, dp, dv] / d [b_a, b_g] of the corrected deltas (9x6, dphi the right perturbation of
  // the corrected Delta R: J_r(dR/db_g db_g) dR/db_g).
  ImuDeltas corrected(const Vec3& bias_acc, const Vec3& bias_gyro, Mat96* J = nullptr) const;

  // Residual of eq. (37) at the states x_i (with its bias) and x_j: the relative motion of the states
  // (the right sides of eq. 33, in frame i) in local coordinates about the bias-corrected deltas,
  //   r = [Log(Delta R(b)^T R_i^T R_j), R_i^T (p_j - p_i - v_i T - 1/2 g T^2) - Delta p(b),
  //        R_i^T (v_j - v_i - g T) - Delta v(b)],
  // built as GTSAM's PreintegrationBase::computeErrorAndJacobians is (bias-corrected prediction, then
  // local coordinates, Jacobians chained), in the coordinates of eq. (37) (frame i) rather than GTSAM's
  // chart at the predicted state. If Ji / Jj are given, the Jacobians wrt the right perturbations of
  // [dphi, dp, dv, db_a, db_g] of x_i (9x15) and [dphi, dp, dv] of x_j (9x9): d r / d (deltas) chained
  // with the corrected() Jacobian for the bias columns. docs/backend.md, "IMU factor".
  Vec9 error(const NavState& xi, const Vec3& bias_acc, const Vec3& bias_gyro, const NavState& xj,
             Mat9x15* Ji = nullptr, Mat9* Jj = nullptr) const;

  // x_j from x_i (eq. 33 solved for x_j) with the bias-corrected deltas. xi.R must be a rotation
  // (orthonormal to 1e-6, det +1), xi.p and xi.v finite, the biases within the ranges above.
  NavState predict(const NavState& xi, const Vec3& bias_acc, const Vec3& bias_gyro) const;

 private:
  // corrected() without the range check: the residual is evaluated at every solver candidate, where a
  // non-finite bias must give a non-finite cost (a rejected step), not an exception.
  ImuDeltas correctedUnchecked(const Vec3& bias_acc, const Vec3& bias_gyro, Mat96* J) const;
  void step(const Vec3& acc, const Vec3& gyro, double dt);

  ImuParams params_;
  Vec3 bias_acc_, bias_gyro_;
  Mat3 dR_;
  Vec3 dv_, dp_;
  double dt_;
  Mat9 cov_;       // covariance of [dtheta, dp, dv], rotation error in frame i
  Mat3 dth_dbg_;   // d(dtheta)/d(b_g) = Delta R dR/db_g
  Mat3 dv_dba_, dv_dbg_, dp_dba_, dp_dbg_;
};

}  // namespace previo

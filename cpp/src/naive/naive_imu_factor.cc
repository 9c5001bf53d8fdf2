#include "previo/naive/naive_imu_factor.h"

#include <cmath>
#include <stdexcept>

#include "previo/geometry/so3.h"

namespace previo {

namespace {
// 1 / sigma per row of [r_w, r_a, r_p], after checking the inputs.
Vec9 whitening(const Vec3& acc, const Vec3& gyro, double dt, const ImuParams& params, double sigma_p) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("NaiveImuFactor: dt must be > 0");
  if (!acc.allFinite() || !gyro.allFinite()) throw std::invalid_argument("NaiveImuFactor: non-finite IMU sample");
  if (!(sigma_p > 0.0)) throw std::invalid_argument("NaiveImuFactor: sigma_p must be > 0");
  if (!(params.gyro_noise_density > 0.0) || !(params.accel_noise_density > 0.0))
    throw std::invalid_argument("NaiveImuFactor: gyro_noise_density and accel_noise_density must be > 0");
  const double s = std::sqrt(dt);
  Vec9 w;
  w << Vec3::Constant(s / params.gyro_noise_density), Vec3::Constant(s / params.accel_noise_density),
      Vec3::Constant(1.0 / sigma_p);
  return w;
}
}  // namespace

NaiveImuFactor::NaiveImuFactor(int k, int k1, const Vec3& acc, const Vec3& gyro, double dt, const ImuParams& params,
                               double sigma_p)
    : WhitenedFactor(k, k1, whitening(acc, gyro, dt, params, sigma_p)),
      acc_(acc),
      gyro_(gyro),
      dt_(dt),
      params_(params),
      sigma_p_(sigma_p) {}

// Jacobians of eqs. (31)-(33) for right perturbations (docs/liu.md, "Naive VIN"); Liu's eqs. (43)-(56)
// are their Euler-angle counterparts.
Vec9 NaiveImuFactor::evaluate(const KeyframeState& xk, const KeyframeState& xk1, FactorJacobian* Jk,
                              FactorJacobian* Jk1) const {
  const Vec3 g = params_.gravityVector();
  const Mat3 dR = xk.nav.R.transpose() * xk1.nav.R;
  const Vec3 theta = logSO3(dR);
  const Mat3 RkT = xk.nav.R.transpose();
  const Vec3 y = RkT * ((xk1.nav.v - xk.nav.v) / dt_ - g);
  Vec9 r;
  r << theta / dt_ + xk.bg - gyro_, y + xk.ba - acc_, xk1.nav.p - xk.nav.p - 0.5 * (xk.nav.v + xk1.nav.v) * dt_;
  if (Jk || Jk1) {
    const Mat3 JrInv = rightJacobianInverse(theta);
    if (Jk) {
      Jk->setZero(9, 15);
      Jk->block<3, 3>(0, 0) = -JrInv * dR.transpose() / dt_;
      Jk->block<3, 3>(0, 12) = Mat3::Identity();
      Jk->block<3, 3>(3, 0) = hat(y);
      Jk->block<3, 3>(3, 6) = -RkT / dt_;
      Jk->block<3, 3>(3, 9) = Mat3::Identity();
      Jk->block<3, 3>(6, 3) = -xk.nav.R;
      Jk->block<3, 3>(6, 6) = -0.5 * dt_ * Mat3::Identity();
    }
    if (Jk1) {
      Jk1->setZero(9, 15);
      Jk1->block<3, 3>(0, 0) = JrInv / dt_;
      Jk1->block<3, 3>(3, 6) = RkT / dt_;
      Jk1->block<3, 3>(6, 3) = xk1.nav.R;
      Jk1->block<3, 3>(6, 6) = -0.5 * dt_ * Mat3::Identity();
    }
  }
  return r;
}

std::shared_ptr<KeyframeFactor> NaiveImuFactor::cloneWithKeys(const std::vector<int>& keys) const {
  return std::make_shared<NaiveImuFactor>(keys.at(0), keys.at(1), acc_, gyro_, dt_, params_, sigma_p_);
}

}  // namespace previo

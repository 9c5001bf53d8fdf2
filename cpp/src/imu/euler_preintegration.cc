#include "previo/imu/euler_preintegration.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "previo/geometry/so3.h"

namespace previo {

EulerPreintegratedImu::EulerPreintegratedImu(const ImuParams& params, const Vec3& bias_acc, const Vec3& bias_gyro,
                                             double min_cos_beta)
    : params_(params), ba_(bias_acc), bg_(bias_gyro), min_cos_beta_(min_cos_beta) {
  if (!bias_acc.allFinite() || !bias_gyro.allFinite())
    throw std::invalid_argument("EulerPreintegratedImu: non-finite bias");
  if (!(min_cos_beta > 0.0 && min_cos_beta < 1.0))
    throw std::invalid_argument("EulerPreintegratedImu: min_cos_beta must be in (0, 1)");
}

// Algorithms 1-3 with the exact zero-order-hold step; F, G as derived in docs/liu.md.
void EulerPreintegratedImu::integrate(const Vec3& acc, const Vec3& gyro, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("EulerPreintegratedImu::integrate: dt must be > 0");
  if (!acc.allFinite() || !gyro.allFinite())
    throw std::invalid_argument("EulerPreintegratedImu::integrate: non-finite sample");
  const Vec3 a = acc - ba_;
  const Vec3 w = gyro - bg_;
  Mat3 dR, Jr;
  expAndRightJacobian(w * dt, &dR, &Jr);
  const Mat3 Rt_next = Rt_ * dR;
  const Vec3 A_next = rotationToEuler(Rt_next.transpose());
  if (!(std::abs(std::cos(A_next.y())) >= min_cos_beta_)) {  // the message is built only on failure
    std::ostringstream what;
    what << "EulerPreintegratedImu::integrate (sample " << n_ << ", t = " << dt_sum_ << " s after the start)";
    eulerRateMatrixInverse(A_next, min_cos_beta_, what.str().c_str());  // throws GimbalLockError
  }
  const Mat3 Einv_next = eulerRateMatrixInverse(A_next, min_cos_beta_, "EulerPreintegratedImu::integrate");

  const Vec3 Ra = Rt_ * a;
  const Mat3 alpha = -Rt_ * hat(a) * eulerRateMatrix(dA_);  // d(R a)/dA, Liu's alpha
  Mat9 F = Mat9::Identity();
  F.block<3, 3>(0, 3) = Mat3::Identity() * dt;
  F.block<3, 3>(0, 6) = 0.5 * alpha * dt * dt;
  F.block<3, 3>(3, 6) = alpha * dt;
  F.block<3, 3>(6, 6) = Einv_next * dR.transpose() * eulerRateMatrix(dA_);  // I + beta dt to first order
  Mat96 G = Mat96::Zero();  // d step / d [a, w]
  G.block<3, 3>(0, 0) = 0.5 * Rt_ * dt * dt;
  G.block<3, 3>(3, 0) = Rt_ * dt;
  G.block<3, 3>(6, 3) = Einv_next * Jr * dt;  // E^{-1} dt to first order

  const double qa = params_.accel_noise_density * params_.accel_noise_density / dt;
  const double qg = params_.gyro_noise_density * params_.gyro_noise_density / dt;
  cov_ = F * cov_ * F.transpose() + qa * G.leftCols<3>() * G.leftCols<3>().transpose() +
         qg * G.rightCols<3>() * G.rightCols<3>().transpose();
  Jb_ = F * Jb_ - G;  // a = acc - b_a, w = gyro - b_g

  dp_ += dv_ * dt + 0.5 * Ra * dt * dt;
  dv_ += Ra * dt;
  dA_ = A_next;
  Rt_ = Rt_next;
  dt_sum_ += dt;
  ++n_;
}

Vec9 EulerPreintegratedImu::delta() const {
  Vec9 d;
  d << dp_, dv_, dA_;
  return d;
}

Vec9 EulerPreintegratedImu::corrected(const Vec3& bias_acc, const Vec3& bias_gyro) const {
  Vec6 db;
  db << bias_acc - ba_, bias_gyro - bg_;
  return delta() + Jb_ * db;
}

}  // namespace previo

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
  // F = [[I, I dt, h alpha], [0, I, alpha dt], [0, 0, M]], h = dt^2 / 2; products written by blocks.
  const double h = 0.5 * dt * dt;
  const Mat3 M = Einv_next * dR.transpose() * eulerRateMatrix(dA_);  // I + beta dt to first order
  const Mat3 Ga = Rt_ * dt;                                          // d Delta v / d a; d Delta p / d a = Ga dt / 2
  const Mat3 Gw = Einv_next * Jr * dt;                               // E^{-1} dt to first order
  // X = F Sigma, then Sigma' = X F^T.
  Mat9 X;
  const Eigen::Matrix<double, 3, 9> aCA = alpha * cov_.middleRows<3>(6);
  X.middleRows<3>(0) = cov_.middleRows<3>(0) + dt * cov_.middleRows<3>(3) + h * aCA;
  X.middleRows<3>(3) = cov_.middleRows<3>(3) + dt * aCA;
  X.middleRows<3>(6) = M * cov_.middleRows<3>(6);
  const Eigen::Matrix<double, 9, 3> XAaT = X.middleCols<3>(6) * alpha.transpose();
  cov_.middleCols<3>(0) = X.middleCols<3>(0) + dt * X.middleCols<3>(3) + h * XAaT;
  cov_.middleCols<3>(3) = X.middleCols<3>(3) + dt * XAaT;
  cov_.middleCols<3>(6) = X.middleCols<3>(6) * M.transpose();
  // + G_a q_a G_a^T + G_w q_g G_w^T, G_a = [Ga dt / 2; Ga; 0], G_w = [0; 0; Gw].
  const double qa = params_.accel_noise_density * params_.accel_noise_density / dt;
  const double qg = params_.gyro_noise_density * params_.gyro_noise_density / dt;
  const Mat3 GaGa = qa * Ga * Ga.transpose();
  cov_.block<3, 3>(0, 0) += 0.25 * dt * dt * GaGa;
  cov_.block<3, 3>(0, 3) += 0.5 * dt * GaGa;
  cov_.block<3, 3>(3, 0) += 0.5 * dt * GaGa;
  cov_.block<3, 3>(3, 3) += GaGa;
  cov_.block<3, 3>(6, 6) += qg * Gw * Gw.transpose();
  // J_b <- F J_b - [G_a, G_w] (a = acc - b_a, w = gyro - b_g).
  const Eigen::Matrix<double, 3, 6> aJA = alpha * Jb_.middleRows<3>(6);
  Jb_.middleRows<3>(0) += dt * Jb_.middleRows<3>(3) + h * aJA;
  Jb_.middleRows<3>(3) += dt * aJA;
  Jb_.middleRows<3>(6) = M * Jb_.middleRows<3>(6);
  Jb_.block<3, 3>(0, 0) -= 0.5 * dt * Ga;
  Jb_.block<3, 3>(3, 0) -= Ga;
  Jb_.block<3, 3>(6, 3) -= Gw;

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

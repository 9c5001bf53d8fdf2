#include "previo/imu/preintegrated_imu.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace previo {

namespace {
bool finite3(const Vec3& x) { return std::isfinite(x.x()) && std::isfinite(x.y()) && std::isfinite(x.z()); }

void checkSample(const Vec3& acc, const Vec3& gyro, double dt, const std::string& where) {
  if (!(dt > 0.0) || !std::isfinite(dt))
    throw std::invalid_argument("PreintegratedImu: dt must be finite and > 0" + where + ", got " +
                                std::to_string(dt));
  if (!finite3(acc)) throw std::invalid_argument("PreintegratedImu: non-finite accelerometer sample" + where);
  if (!finite3(gyro)) throw std::invalid_argument("PreintegratedImu: non-finite gyroscope sample" + where);
}
}  // namespace

PreintegratedImu::PreintegratedImu(const ImuParams& params, const Vec3& bias_acc, const Vec3& bias_gyro)
    : params_(params) {
  reset(bias_acc, bias_gyro);
}

void PreintegratedImu::reset(const Vec3& bias_acc, const Vec3& bias_gyro) {
  if (!finite3(bias_acc) || !finite3(bias_gyro))
    throw std::invalid_argument("PreintegratedImu: non-finite bias");
  bias_acc_ = bias_acc;
  bias_gyro_ = bias_gyro;
  dR_.setIdentity();
  dv_.setZero();
  dp_.setZero();
  dt_ = 0.0;
  cov_.setZero();
  dR_dbg_.setZero();
  dv_dba_.setZero();
  dv_dbg_.setZero();
  dp_dba_.setZero();
  dp_dbg_.setZero();
}

void PreintegratedImu::integrate(const Vec3& acc, const Vec3& gyro, double dt) {
  checkSample(acc, gyro, dt, "");
  step(acc, gyro, dt);
}

void PreintegratedImu::integrateBatch(const double* acc, const double* gyro, const double* dt,
                                      std::size_t n, std::size_t dt_count) {
  if (dt_count != 1 && dt_count != n)
    throw std::invalid_argument("PreintegratedImu: dt must have 1 or n entries");
  for (std::size_t k = 0; k < n; ++k)
    checkSample(Eigen::Map<const Vec3>(acc + 3 * k), Eigen::Map<const Vec3>(gyro + 3 * k), dt[dt_count == 1 ? 0 : k],
                " (row " + std::to_string(k) + ")");
  for (std::size_t k = 0; k < n; ++k)
    step(Eigen::Map<const Vec3>(acc + 3 * k), Eigen::Map<const Vec3>(gyro + 3 * k), dt[dt_count == 1 ? 0 : k]);
}

// One step of eqs. (26)-(28) with the covariance recursion (eq. 35 and docs/preintegration.md) and the
// bias-Jacobian recursion. All right-hand sides use Delta R_ik before the step.
void PreintegratedImu::step(const Vec3& acc, const Vec3& gyro, double dt) {
  const Vec3 a = acc - bias_acc_;
  const Vec3 w = gyro - bias_gyro_;
  Mat3 dRk, Jr;
  expAndRightJacobian(w * dt, &dRk, &Jr);
  const Mat3& R = dR_;
  const Mat3 M = R * hat(a);  // Delta R_ik [a]x
  const double dt2 = dt * dt;

  // Covariance: Sigma <- A Sigma A^T + B Q B^T with
  //   A = [[dRk^T, 0, 0], [-1/2 M dt^2, I, I dt], [-M dt, 0, I]],
  // computed blockwise (A[p,phi] = 1/2 dt A[v,phi], so one 3x3 product serves both rows).
  const Mat3 E = dRk.transpose();
  const Mat3 Avr = -dt * M;
  Eigen::Matrix<double, 9, 9> T;
  {
    const auto Sr = cov_.topRows<3>();
    const Eigen::Matrix<double, 3, 9> AvrSr = Avr * Sr;
    T.topRows<3>().noalias() = E * Sr;
    T.middleRows<3>(3) = 0.5 * dt * AvrSr + cov_.middleRows<3>(3) + dt * cov_.bottomRows<3>();
    T.bottomRows<3>() = AvrSr + cov_.bottomRows<3>();
  }
  {
    const auto Tr = T.leftCols<3>();
    const Eigen::Matrix<double, 9, 3> TrAvr = Tr * Avr.transpose();
    cov_.leftCols<3>().noalias() = Tr * E.transpose();
    cov_.middleCols<3>(3) = 0.5 * dt * TrAvr + T.middleCols<3>(3) + dt * T.rightCols<3>();
    cov_.rightCols<3>() = TrAvr + T.rightCols<3>();
  }
  // Noise: discrete sigma^2 = sigma_c^2 / dt. B_g[phi] = Jr dt; B_a[p] = 1/2 R dt^2, B_a[v] = R dt, and
  // R R^T = I leaves scaled identities in the position/velocity blocks.
  const double qg = params_.gyro_noise_density * params_.gyro_noise_density * dt;  // (sg^2/dt) dt^2
  const double qa = params_.accel_noise_density * params_.accel_noise_density / dt;
  cov_.topLeftCorner<3, 3>().noalias() += qg * (Jr * Jr.transpose());
  const double pp = 0.25 * dt2 * dt2 * qa, pv = 0.5 * dt2 * dt * qa, vv = dt2 * qa;
  for (int i = 0; i < 3; ++i) {
    cov_(3 + i, 3 + i) += pp;
    cov_(3 + i, 6 + i) += pv;
    cov_(6 + i, 3 + i) += pv;
    cov_(6 + i, 6 + i) += vv;
  }

  // Bias Jacobians (position first: it uses the velocity Jacobians before their update).
  const Mat3 MdR = M * dR_dbg_;
  dp_dba_ += dt * dv_dba_ - (0.5 * dt2) * R;
  dp_dbg_ += dt * dv_dbg_ - (0.5 * dt2) * MdR;
  dv_dba_ -= dt * R;
  dv_dbg_ -= dt * MdR;
  dR_dbg_ = E * dR_dbg_ - dt * Jr;

  // Deltas, eq. (26): position, then velocity, then rotation.
  const Vec3 Ra = R * a;
  dp_ += dt * dv_ + (0.5 * dt2) * Ra;
  dv_ += dt * Ra;
  dR_ = dR_ * dRk;
  dt_ += dt;
}

Mat96 PreintegratedImu::biasJacobian() const {
  Mat96 J;
  J << Mat3::Zero(), dR_dbg_, dp_dba_, dp_dbg_, dv_dba_, dv_dbg_;
  return J;
}

ImuDeltas PreintegratedImu::corrected(const Vec3& bias_acc, const Vec3& bias_gyro) const {
  const Vec3 dba = bias_acc - bias_acc_;
  const Vec3 dbg = bias_gyro - bias_gyro_;
  return {dR_ * expSO3(dR_dbg_ * dbg), dv_ + dv_dba_ * dba + dv_dbg_ * dbg, dp_ + dp_dba_ * dba + dp_dbg_ * dbg};
}

NavState PreintegratedImu::predict(const NavState& xi, const Vec3& bias_acc, const Vec3& bias_gyro) const {
  const ImuDeltas d = corrected(bias_acc, bias_gyro);
  const Vec3 g = params_.gravityVector();
  return NavState(xi.R * d.R, xi.p + xi.v * dt_ + 0.5 * dt_ * dt_ * g + xi.R * d.p, xi.v + g * dt_ + xi.R * d.v);
}

}  // namespace previo

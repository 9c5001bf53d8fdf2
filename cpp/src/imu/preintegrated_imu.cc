#include "previo/imu/preintegrated_imu.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace previo {

namespace {
using P = PreintegratedImu;

bool finite3(const Vec3& x) { return std::isfinite(x.x()) && std::isfinite(x.y()) && std::isfinite(x.z()); }
// Every component finite and within +-bound (NaN fails the comparison).
bool within(const Vec3& x, double bound) { return (x.array().abs() <= bound).all(); }

// Empty if the sample is valid, else what is wrong with it.
const char* sampleError(const Vec3& acc, const Vec3& gyro, double dt) {
  if (!(dt >= P::kMinDt && dt <= P::kMaxDt)) return "dt must be in [1e-9, 3600] s";
  if (!within(acc, P::kMaxAcc)) return "accelerometer sample not finite or beyond 1e6 m/s^2";
  if (!within(gyro, P::kMaxGyro)) return "gyroscope sample not finite or beyond 1e4 rad/s";
  return nullptr;
}

void checkBias(const Vec3& bias_acc, const Vec3& bias_gyro) {
  if (!within(bias_acc, P::kMaxAcc) || !within(bias_gyro, P::kMaxGyro))
    throw std::invalid_argument("PreintegratedImu: bias not finite or beyond 1e6 m/s^2 / 1e4 rad/s");
}

[[noreturn]] void throwSampleError(const char* what, double dt, const std::string& where) {
  throw std::invalid_argument(std::string("PreintegratedImu: ") + what + where + " (dt = " + std::to_string(dt) + ")");
}
}  // namespace

PreintegratedImu::PreintegratedImu(const ImuParams& params, const Vec3& bias_acc, const Vec3& bias_gyro)
    : params_(params) {
  reset(bias_acc, bias_gyro);
}

void PreintegratedImu::reset(const Vec3& bias_acc, const Vec3& bias_gyro) {
  checkBias(bias_acc, bias_gyro);
  bias_acc_ = bias_acc;
  bias_gyro_ = bias_gyro;
  dR_.setIdentity();
  dv_.setZero();
  dp_.setZero();
  dt_ = 0.0;
  cov_.setZero();
  dth_dbg_.setZero();
  dv_dba_.setZero();
  dv_dbg_.setZero();
  dp_dba_.setZero();
  dp_dbg_.setZero();
}

void PreintegratedImu::integrate(const Vec3& acc, const Vec3& gyro, double dt) {
  if (const char* e = sampleError(acc, gyro, dt)) throwSampleError(e, dt, "");
  step(acc, gyro, dt);
}

void PreintegratedImu::integrateBatch(const double* acc, const double* gyro, const double* dt,
                                      std::size_t n, std::size_t dt_count) {
  if (dt_count != 1 && dt_count != n)
    throw std::invalid_argument("PreintegratedImu: dt must have 1 or n entries");
  for (std::size_t k = 0; k < n; ++k) {
    const double dtk = dt[dt_count == 1 ? 0 : k];
    if (const char* e = sampleError(Eigen::Map<const Vec3>(acc + 3 * k), Eigen::Map<const Vec3>(gyro + 3 * k), dtk))
      throwSampleError(e, dtk, " in row " + std::to_string(k));
  }
  for (std::size_t k = 0; k < n; ++k)
    step(Eigen::Map<const Vec3>(acc + 3 * k), Eigen::Map<const Vec3>(gyro + 3 * k), dt[dt_count == 1 ? 0 : k]);
}

// One step of eqs. (26)-(28) with the covariance recursion (eq. 35) and the bias-Jacobian recursion,
// with the rotation error in frame i (docs/preintegration.md, "Frame-i form"): with u = Delta R_ik a,
//   A = I + N,  N[p,th] = -1/2 dt^2 [u]x,  N[v,th] = -dt [u]x,  N[p,v] = dt I,
//   B_g[th] = -Delta R_i,k+1 J_r dt,  B_a[p] = -1/2 Delta R_ik dt^2,  B_a[v] = -Delta R_ik dt.
void PreintegratedImu::step(const Vec3& acc, const Vec3& gyro, double dt) {
  const Vec3 a = acc - bias_acc_;
  const Vec3 w = gyro - bias_gyro_;
  Mat3 dRk, Jr;
  expAndRightJacobian(w * dt, &dRk, &Jr);
  const Vec3 u = dR_ * a;
  const Mat3 R1 = dR_ * dRk;
  const Mat3 G = R1 * Jr;
  const double dt2 = dt * dt, hdt2 = 0.5 * dt2;

  // Sigma <- A Sigma: the rows of p and v (p first: it reads the old v rows).
  for (int c = 0; c < 9; ++c) {
    const Vec3 uxs = u.cross(Vec3(cov_(0, c), cov_(1, c), cov_(2, c)));
    for (int r = 0; r < 3; ++r) {
      cov_(3 + r, c) += dt * cov_(6 + r, c) - hdt2 * uxs(r);
      cov_(6 + r, c) -= dt * uxs(r);
    }
  }
  // ... then (A Sigma) A^T: the columns of p and v; X [u]x^T has rows u x X_row.
  for (int r = 0; r < 9; ++r) {
    const Vec3 uxs = u.cross(Vec3(cov_(r, 0), cov_(r, 1), cov_(r, 2)));
    for (int c = 0; c < 3; ++c) {
      cov_(r, 3 + c) += dt * cov_(r, 6 + c) - hdt2 * uxs(c);
      cov_(r, 6 + c) -= dt * uxs(c);
    }
  }
  // Noise, discrete sigma^2 = sigma_c^2 / dt; Delta R Delta R^T = I leaves scaled identities for b_a.
  const double qg = params_.gyro_noise_density * params_.gyro_noise_density * dt;  // (sg^2/dt) dt^2
  const double qa = params_.accel_noise_density * params_.accel_noise_density / dt;
  cov_.topLeftCorner<3, 3>().noalias() += qg * (G * G.transpose());
  const double pp = 0.25 * dt2 * dt2 * qa, pv = 0.5 * dt2 * dt * qa, vv = dt2 * qa;
  for (int i = 0; i < 3; ++i) {
    cov_(3 + i, 3 + i) += pp;
    cov_(3 + i, 6 + i) += pv;
    cov_(6 + i, 3 + i) += pv;
    cov_(6 + i, 6 + i) += vv;
  }

  // Bias Jacobians (position first: it uses the velocity Jacobians before their update).
  Mat3 uxJ;
  for (int c = 0; c < 3; ++c) uxJ.col(c) = u.cross(dth_dbg_.col(c));
  dp_dba_ += dt * dv_dba_ - hdt2 * dR_;
  dp_dbg_ += dt * dv_dbg_ - hdt2 * uxJ;
  dv_dba_ -= dt * dR_;
  dv_dbg_ -= dt * uxJ;
  dth_dbg_ -= dt * G;

  // Deltas, eq. (26): position, then velocity, then rotation.
  dp_ += dt * dv_ + hdt2 * u;
  dv_ += dt * u;
  dR_ = R1;
  dt_ += dt;
}

Mat9 PreintegratedImu::covariance() const {
  // Sigma_forster = T Sigma T^T, T = diag(Delta R^T, I, I): dphi = Delta R^T dtheta.
  Mat9 C = cov_;
  const Mat3 Rt = dR_.transpose();
  C.topRows<3>() = Rt * cov_.topRows<3>();
  C.leftCols<3>() = C.leftCols<3>() * dR_;
  return C;
}

Mat96 PreintegratedImu::biasJacobian() const {
  Mat96 J;
  J << Mat3::Zero(), dR_dbg(), dp_dba_, dp_dbg_, dv_dba_, dv_dbg_;
  return J;
}

ImuDeltas PreintegratedImu::corrected(const Vec3& bias_acc, const Vec3& bias_gyro, Mat96* J) const {
  checkBias(bias_acc, bias_gyro);
  return correctedUnchecked(bias_acc, bias_gyro, J);
}

ImuDeltas PreintegratedImu::correctedUnchecked(const Vec3& bias_acc, const Vec3& bias_gyro, Mat96* J) const {
  const Vec3 dba = bias_acc - bias_acc_;
  const Vec3 dbg = bias_gyro - bias_gyro_;
  const Mat3 dR_dbg = this->dR_dbg();
  const Vec3 phi_b = dR_dbg * dbg;  // eq. (36): Delta R Exp(dR/db_g db_g)
  if (J) {
    J->setZero();
    J->block<3, 3>(0, 3) = rightJacobian(phi_b) * dR_dbg;
    J->block<3, 3>(3, 0) = dp_dba_;
    J->block<3, 3>(3, 3) = dp_dbg_;
    J->block<3, 3>(6, 0) = dv_dba_;
    J->block<3, 3>(6, 3) = dv_dbg_;
  }
  return {dR_ * expSO3(phi_b), dv_ + dv_dba_ * dba + dv_dbg_ * dbg, dp_ + dp_dba_ * dba + dp_dbg_ * dbg};
}

// Eq. (37); Jacobians in docs/backend.md ("IMU factor"): with E = Delta R(b)^T R_i^T R_j, d r_R / d phi_j =
// J_r^{-1}(r_R), d r_R / d phi_i = -J_r^{-1}(r_R) R_j^T R_i, and d r / d (corrected deltas) =
// diag(-J_r^{-1}(r_R) E^T, -I, -I) times corrected()'s bias Jacobian.
Vec9 PreintegratedImu::error(const NavState& xi, const Vec3& bias_acc, const Vec3& bias_gyro, const NavState& xj,
                             Mat9x15* Ji, Mat9* Jj) const {
  const double dt = dt_;
  const Vec3 g = params_.gravityVector();
  Mat96 Jb;
  const ImuDeltas d = correctedUnchecked(bias_acc, bias_gyro, Ji ? &Jb : nullptr);
  const Mat3 RiT = xi.R.transpose();
  const Mat3 E = d.R.transpose() * RiT * xj.R;
  const Vec3 pv = RiT * (xj.p - xi.p - xi.v * dt - 0.5 * dt * dt * g);  // the states' Delta p_ij
  const Vec3 vv = RiT * (xj.v - xi.v - g * dt);                         // the states' Delta v_ij
  Vec9 r;
  r << logSO3(E), pv - d.p, vv - d.v;
  if (Ji || Jj) {
    const Mat3 JrInv = rightJacobianInverse(r.head<3>());
    if (Ji) {
      Ji->setZero();
      Ji->block<3, 3>(0, 0) = -JrInv * xj.R.transpose() * xi.R;
      Ji->block<3, 3>(3, 0) = hat(pv);
      Ji->block<3, 3>(3, 3) = -Mat3::Identity();
      Ji->block<3, 3>(3, 6) = -RiT * dt;
      Ji->block<3, 3>(6, 0) = hat(vv);
      Ji->block<3, 3>(6, 6) = -RiT;
      Ji->block<3, 6>(0, 9) = (-JrInv * E.transpose()) * Jb.topRows<3>();
      Ji->block<6, 6>(3, 9) = -Jb.bottomRows<6>();
    }
    if (Jj) {
      Jj->setZero();
      Jj->block<3, 3>(0, 0) = JrInv;
      Jj->block<3, 3>(3, 3) = RiT * xj.R;
      Jj->block<3, 3>(6, 6) = RiT;
    }
  }
  return r;
}

NavState PreintegratedImu::predict(const NavState& xi, const Vec3& bias_acc, const Vec3& bias_gyro) const {
  if (!xi.R.allFinite() || !((xi.R.transpose() * xi.R - Mat3::Identity()).array().abs() <= 1e-6).all() ||
      !(xi.R.determinant() > 0.0))
    throw std::invalid_argument("PreintegratedImu.predict: R is not a rotation (orthonormal to 1e-6, det +1)");
  if (!finite3(xi.p) || !finite3(xi.v)) throw std::invalid_argument("PreintegratedImu.predict: non-finite p or v");
  const ImuDeltas d = corrected(bias_acc, bias_gyro);
  const Vec3 g = params_.gravityVector();
  return NavState(xi.R * d.R, xi.p + xi.v * dt_ + 0.5 * dt_ * dt_ * g + xi.R * d.p, xi.v + g * dt_ + xi.R * d.v);
}

}  // namespace previo

#include "previo/imu/imu_factor.h"

#include <Eigen/Cholesky>
#include <stdexcept>

namespace previo {

ImuFactor::ImuFactor(int i, int j, const PreintegratedImu& pim) : KeyframeFactor({i, j}), pim_(pim) {
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("ImuFactor: empty preintegration (delta_t = 0)");
  Eigen::LLT<Mat9> llt(pim.covariance());
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("ImuFactor: preintegration covariance is not positive definite");
  W_ = llt.matrixL().solve(Mat9::Identity());
}

// Eq. (37) with the deltas of eq. (36); Jacobians in docs/backend.md ("IMU factor").
Vec9 ImuFactor::evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji,
                         FactorJacobian* Jj) const {
  const double dt = pim_.deltaT();
  const Vec3 g = pim_.params().gravityVector();
  const Vec3 dba = xi.ba - pim_.biasAcc();
  const Vec3 dbg = xi.bg - pim_.biasGyro();
  const Vec3 phi_b = pim_.dR_dbg() * dbg;
  const Mat3 dR = pim_.deltaR() * expSO3(phi_b);
  const Vec3 dv = pim_.deltaV() + pim_.dv_dba() * dba + pim_.dv_dbg() * dbg;
  const Vec3 dp = pim_.deltaP() + pim_.dp_dba() * dba + pim_.dp_dbg() * dbg;
  const Mat3 RiT = xi.nav.R.transpose();
  const Mat3 E = dR.transpose() * RiT * xj.nav.R;
  const Vec3 pv = RiT * (xj.nav.p - xi.nav.p - xi.nav.v * dt - 0.5 * dt * dt * g);  // R_i^T (...) of r_dp
  const Vec3 vv = RiT * (xj.nav.v - xi.nav.v - g * dt);
  Vec9 r;
  r << logSO3(E), pv - dp, vv - dv;
  if (Ji || Jj) {
    const Mat3 JrInv = rightJacobianInverse(r.head<3>());
    if (Ji) {
      Ji->setZero(9, 15);
      Ji->block<3, 3>(0, 0) = -JrInv * xj.nav.R.transpose() * xi.nav.R;
      Ji->block<3, 3>(0, 12) = -JrInv * E.transpose() * rightJacobian(phi_b) * pim_.dR_dbg();
      Ji->block<3, 3>(3, 0) = hat(pv);
      Ji->block<3, 3>(3, 3) = -Mat3::Identity();
      Ji->block<3, 3>(3, 6) = -RiT * dt;
      Ji->block<3, 3>(3, 9) = -pim_.dp_dba();
      Ji->block<3, 3>(3, 12) = -pim_.dp_dbg();
      Ji->block<3, 3>(6, 0) = hat(vv);
      Ji->block<3, 3>(6, 6) = -RiT;
      Ji->block<3, 3>(6, 9) = -pim_.dv_dba();
      Ji->block<3, 3>(6, 12) = -pim_.dv_dbg();
    }
    if (Jj) {
      Jj->setZero(9, 15);
      Jj->block<3, 3>(0, 0) = JrInv;
      Jj->block<3, 3>(3, 3) = RiT * xj.nav.R;
      Jj->block<3, 3>(6, 6) = RiT;
    }
  }
  return r;
}

void ImuFactor::linearize(const KeyframeState* const* x, FactorResidual* r, FactorJacobian* J) const {
  *r = W_ * evaluate(*x[0], *x[1], &J[0], &J[1]);
  J[0] = W_ * J[0];
  J[1] = W_ * J[1];
}

FactorResidual ImuFactor::residual(const KeyframeState* const* x) const { return W_ * evaluate(*x[0], *x[1]); }

std::shared_ptr<KeyframeFactor> ImuFactor::cloneWithKeys(const std::vector<int>& keys) const {
  return std::make_shared<ImuFactor>(keys.at(0), keys.at(1), pim_);
}

}  // namespace previo

#include "previo/imu/euler_imu_factor.h"

#include <Eigen/Cholesky>
#include <stdexcept>

#include "previo/geometry/so3.h"

namespace previo {

EulerImuFactor::EulerImuFactor(int i, int j, const EulerPreintegratedImu& pim) : KeyframeFactor({i, j}), pim_(pim) {
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("EulerImuFactor: empty preintegration (delta_t = 0)");
  Eigen::LLT<Mat9> llt(pim.covariance());
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("EulerImuFactor: preintegration covariance is not positive definite");
  W_ = llt.matrixL().solve(Mat9::Identity());
}

// Liu eqs. (15)-(30) for right perturbations (docs/liu.md, "Euler factor Jacobians").
Vec9 EulerImuFactor::evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji,
                              FactorJacobian* Jj) const {
  const double T = pim_.deltaT();
  const Vec3 g = pim_.params().gravityVector();
  const Vec9 pred = pim_.corrected(xi.ba, xi.bg);
  const Mat3 RiT = xi.nav.R.transpose();
  const Vec3 pv = RiT * (xj.nav.p - xi.nav.p - xi.nav.v * T - 0.5 * T * T * g);
  const Vec3 vv = RiT * (xj.nav.v - xi.nav.v - g * T);
  const Mat3 Rji = xj.nav.R.transpose() * xi.nav.R;  // R(A_ij)
  const Vec3 A = rotationToEuler(Rji);
  const Mat3 Einv = eulerRateMatrixInverse(A, pim_.minCosBeta(), "EulerImuFactor (relative rotation of the states)");
  Vec9 r;
  r << pv - pred.head<3>(), vv - pred.segment<3>(3), wrapAngles(A - pred.tail<3>());
  const Mat96& Jb = pim_.biasJacobian();
  if (Ji) {
    Ji->setZero(9, 15);
    Ji->block<3, 3>(0, 0) = hat(pv);
    Ji->block<3, 3>(0, 3) = -Mat3::Identity();
    Ji->block<3, 3>(0, 6) = -RiT * T;
    Ji->block<3, 3>(3, 0) = hat(vv);
    Ji->block<3, 3>(3, 6) = -RiT;
    Ji->block<3, 3>(6, 0) = -Einv * Rji;
    Ji->block<9, 6>(0, 9) = -Jb;
  }
  if (Jj) {
    Jj->setZero(9, 15);
    Jj->block<3, 3>(0, 3) = RiT * xj.nav.R;
    Jj->block<3, 3>(3, 6) = RiT;
    Jj->block<3, 3>(6, 0) = Einv;
  }
  return r;
}

void EulerImuFactor::linearize(const KeyframeState* const* x, FactorResidual* r, FactorJacobian* J) const {
  *r = W_ * evaluate(*x[0], *x[1], &J[0], &J[1]);
  J[0] = W_ * J[0];
  J[1] = W_ * J[1];
}

FactorResidual EulerImuFactor::residual(const KeyframeState* const* x) const { return W_ * evaluate(*x[0], *x[1]); }

std::shared_ptr<KeyframeFactor> EulerImuFactor::cloneWithKeys(const std::vector<int>& keys) const {
  return std::make_shared<EulerImuFactor>(keys.at(0), keys.at(1), pim_);
}

}  // namespace previo

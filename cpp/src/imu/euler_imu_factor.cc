#include "previo/imu/euler_imu_factor.h"

#include <stdexcept>

#include "previo/geometry/so3.h"

namespace previo {

namespace {
const EulerPreintegratedImu& nonEmpty(const EulerPreintegratedImu& pim) {
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("EulerImuFactor: empty preintegration (delta_t = 0)");
  return pim;
}
}  // namespace

EulerImuFactor::EulerImuFactor(int i, int j, const EulerPreintegratedImu& pim)
    : WhitenedFactor(i, j, nonEmpty(pim).covariance(), "EulerImuFactor: preintegration"), pim_(pim) {}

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

std::shared_ptr<KeyframeFactor> EulerImuFactor::cloneWithKeys(const std::vector<int>& keys) const {
  return std::make_shared<EulerImuFactor>(keys.at(0), keys.at(1), pim_);
}

}  // namespace previo

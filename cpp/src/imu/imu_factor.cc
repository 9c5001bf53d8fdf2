#include "previo/imu/imu_factor.h"

#include <stdexcept>

namespace previo {

namespace {
const PreintegratedImu& nonEmpty(const PreintegratedImu& pim) {
  if (!(pim.deltaT() > 0.0)) throw std::invalid_argument("ImuFactor: empty preintegration (delta_t = 0)");
  return pim;
}
}  // namespace

ImuFactor::ImuFactor(int i, int j, const PreintegratedImu& pim)
    : WhitenedFactor(i, j, nonEmpty(pim).covariance(), "ImuFactor: preintegration"), pim_(pim) {}

Vec9 ImuFactor::evaluate(const KeyframeState& xi, const KeyframeState& xj, FactorJacobian* Ji,
                         FactorJacobian* Jj) const {
  if (!Ji && !Jj) return pim_.error(xi.nav, xi.ba, xi.bg, xj.nav);
  Mat9x15 Ai;
  Mat9 Aj;
  const Vec9 r = pim_.error(xi.nav, xi.ba, xi.bg, xj.nav, &Ai, &Aj);
  if (Ji) *Ji = Ai;
  if (Jj) {
    Jj->setZero(9, 15);
    Jj->leftCols<9>() = Aj;
  }
  return r;
}

std::shared_ptr<KeyframeFactor> ImuFactor::cloneWithKeys(const std::vector<int>& keys) const {
  return std::make_shared<ImuFactor>(keys.at(0), keys.at(1), pim_);
}

}  // namespace previo

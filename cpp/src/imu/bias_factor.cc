#include "previo/imu/bias_factor.h"

#include <cmath>
#include <stdexcept>

namespace previo {

BiasRandomWalkFactor::BiasRandomWalkFactor(int i, int j, double dt, const ImuParams& p)
    : BiasRandomWalkFactor(i, j, dt, p.accel_random_walk, p.gyro_random_walk) {}

BiasRandomWalkFactor::BiasRandomWalkFactor(int i, int j, double dt, double accel_rw, double gyro_rw)
    : KeyframeFactor({i, j}), dt_(dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("BiasRandomWalkFactor: dt must be > 0");
  if (!(accel_rw > 0.0) || !(gyro_rw > 0.0))
    throw std::invalid_argument("BiasRandomWalkFactor: random-walk densities must be > 0");
  // Eq. (40): Sigma_bd = sigma_c^2 dt per axis.
  w_ << Vec3::Constant(1.0 / (accel_rw * std::sqrt(dt))), Vec3::Constant(1.0 / (gyro_rw * std::sqrt(dt)));
}

FactorResidual BiasRandomWalkFactor::residual(const KeyframeState* const* x) const {
  Vec6 r;
  r << x[1]->ba - x[0]->ba, x[1]->bg - x[0]->bg;
  return w_.cwiseProduct(r);
}

void BiasRandomWalkFactor::linearize(const KeyframeState* const* x, FactorResidual* r, FactorJacobian* J) const {
  *r = residual(x);
  J[0].setZero(6, 15);
  J[1].setZero(6, 15);
  J[0].block<6, 6>(0, 9) = (-w_).asDiagonal();
  J[1].block<6, 6>(0, 9) = w_.asDiagonal();
}

std::shared_ptr<KeyframeFactor> BiasRandomWalkFactor::cloneWithKeys(const std::vector<int>& keys) const {
  auto f = std::make_shared<BiasRandomWalkFactor>(*this);
  f->keys_ = {keys.at(0), keys.at(1)};
  return f;
}

}  // namespace previo

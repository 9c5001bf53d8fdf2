#include "previo/graph/prior_factor.h"

#include <Eigen/Cholesky>
#include <stdexcept>

namespace previo {

PriorFactor::PriorFactor(int key, const KeyframeState& prior, const FactorJacobian& W)
    : KeyframeFactor({key}), prior_(prior), W_(W) {
  if (W.rows() == 0 || !W.allFinite()) throw std::invalid_argument("PriorFactor: empty or non-finite sqrt information");
}

PriorFactor PriorFactor::pose(int key, const KeyframeState& prior, double sr, double sp) {
  if (!(sr > 0.0) || !(sp > 0.0)) throw std::invalid_argument("PriorFactor::pose: sigmas must be > 0");
  FactorJacobian W = FactorJacobian::Zero(6, 15);
  W.block<3, 3>(0, 0).diagonal().setConstant(1.0 / sr);
  W.block<3, 3>(3, 3).diagonal().setConstant(1.0 / sp);
  return PriorFactor(key, prior, W);
}

PriorFactor PriorFactor::velocity(int key, const KeyframeState& prior, double sv) {
  if (!(sv > 0.0)) throw std::invalid_argument("PriorFactor::velocity: sigma must be > 0");
  FactorJacobian W = FactorJacobian::Zero(3, 15);
  W.block<3, 3>(0, 6).diagonal().setConstant(1.0 / sv);
  return PriorFactor(key, prior, W);
}

PriorFactor PriorFactor::bias(int key, const KeyframeState& prior, double sa, double sg) {
  if (!(sa > 0.0) || !(sg > 0.0)) throw std::invalid_argument("PriorFactor::bias: sigmas must be > 0");
  FactorJacobian W = FactorJacobian::Zero(6, 15);
  W.block<3, 3>(0, 9).diagonal().setConstant(1.0 / sa);
  W.block<3, 3>(3, 12).diagonal().setConstant(1.0 / sg);
  return PriorFactor(key, prior, W);
}

PriorFactor PriorFactor::fromCovariance(int key, const KeyframeState& prior, const Mat15& cov) {
  Eigen::LLT<Mat15> llt(cov);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("PriorFactor::fromCovariance: covariance is not positive definite");
  const Mat15 W = llt.matrixL().solve(Mat15::Identity());
  return PriorFactor(key, prior, FactorJacobian(W));
}

Mat15 localJacobian(const KeyframeState& x0, const KeyframeState& x) {
  Mat15 J = Mat15::Identity();
  J.block<3, 3>(0, 0) = rightJacobianInverse(logSO3(x0.nav.R.transpose() * x.nav.R));
  J.block<3, 3>(3, 3) = x0.nav.R.transpose() * x.nav.R;
  return J;
}

FactorResidual PriorFactor::residual(const KeyframeState* const* x) const { return W_ * prior_.local(*x[0]); }

void PriorFactor::linearize(const KeyframeState* const* x, FactorResidual* r, FactorJacobian* J) const {
  *r = residual(x);
  J[0] = W_ * localJacobian(prior_, *x[0]);
}

std::shared_ptr<KeyframeFactor> PriorFactor::cloneWithKeys(const std::vector<int>& keys) const {
  return std::make_shared<PriorFactor>(keys.at(0), prior_, W_);
}

}  // namespace previo

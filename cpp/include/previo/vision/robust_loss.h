// Robust losses for vision residuals, applied to the squared whitened norm s = |r|^2 as rho(s), with
// the square-root reweighting of the residual and Jacobian by sqrt(rho'(s)) (iteratively reweighted
// least squares, the gtsam convention). Cost reported per observation: rho(s) / 2.
#pragma once
#include <cmath>

namespace previo {

enum class LossKind { kNone, kHuber, kCauchy };

struct RobustLoss {
  LossKind kind = LossKind::kNone;
  double c = 1.0;  // threshold, in sigmas of the whitened residual

  // rho(s) with rho(s) ~ s near 0.
  double rho(double s) const {
    switch (kind) {
      case LossKind::kHuber: {
        const double r = std::sqrt(s);
        return r <= c ? s : 2.0 * c * r - c * c;
      }
      case LossKind::kCauchy: return c * c * std::log1p(s / (c * c));
      default: return s;
    }
  }
  // rho'(s): the weight of the observation.
  double weight(double s) const {
    switch (kind) {
      case LossKind::kHuber: {
        const double r = std::sqrt(s);
        return r <= c ? 1.0 : c / r;
      }
      case LossKind::kCauchy: return 1.0 / (1.0 + s / (c * c));
      default: return 1.0;
    }
  }
};

}  // namespace previo

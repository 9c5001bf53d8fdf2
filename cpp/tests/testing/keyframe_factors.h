// Random keyframe states and the central-difference check of a keyframe factor's whitened Jacobians,
// shared by the factor tests of every layer.
#pragma once
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <random>
#include <vector>

#include "previo/graph/factor.h"

namespace previo::testing {

inline Vec3 randn3(std::mt19937& rng, double s) {
  std::normal_distribution<double> n(0.0, s);
  return Vec3(n(rng), n(rng), n(rng));
}

inline KeyframeState randomKeyframeState(std::mt19937& rng) {
  return KeyframeState(NavState(expSO3(randn3(rng, 1.0)), randn3(rng, 2.0), randn3(rng, 1.0)), randn3(rng, 0.1),
                       randn3(rng, 0.02));
}

// linearize() agrees with residual(), and each key's whitened Jacobian with central differences over
// its 15 tangent directions (right perturbations), to `tol` relative to max(1, max |J|).
inline void expectFactorJacobians(const KeyframeFactor& f, std::vector<KeyframeState> xs, double tol,
                                  double h = 1e-6) {
  std::vector<const KeyframeState*> ptr;
  for (auto& x : xs) ptr.push_back(&x);
  FactorResidual r;
  std::vector<FactorJacobian> J(xs.size());
  f.linearize(ptr.data(), &r, J.data());
  ASSERT_LT((r - f.residual(ptr.data())).norm(), 1e-12 * std::max(1.0, r.norm()));
  for (std::size_t k = 0; k < xs.size(); ++k) {
    Eigen::MatrixXd Jn(f.dim(), 15);
    const KeyframeState x0 = xs[k];
    for (int c = 0; c < 15; ++c) {
      Vec15 d = Vec15::Zero();
      d[c] = h;
      xs[k] = x0.retract(d);
      const FactorResidual rp = f.residual(ptr.data());
      xs[k] = x0.retract(-d);
      const FactorResidual rm = f.residual(ptr.data());
      Jn.col(c) = (rp - rm) / (2 * h);
    }
    xs[k] = x0;
    const double scale = std::max(1.0, Jn.cwiseAbs().maxCoeff());
    EXPECT_LT((Jn - Eigen::MatrixXd(J[k])).cwiseAbs().maxCoeff() / scale, tol) << "key " << k << "\n"
                                                                                 << Jn << "\n\n" << J[k];
  }
}

}  // namespace previo::testing

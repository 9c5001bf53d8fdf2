// The linear system Xi X = S of Martinelli eqs. (13)-(16), with a known camera-IMU transform and the
// optional accelerometer-bias columns. Unknowns X = [G, V, (b_a), lambda_1^1..lambda_1^Nf, ...,
// lambda_ni^1..lambda_ni^Nf]: gravity and velocity in the body frame at t_1 and the depths along the
// bearings. One 3-row block per (frame j >= 2, feature i):
//   -t_j^2/2 G - t_j V [- dS_dba_j b_a] + lambda_1^i mu_1^i - lambda_j^i mu_j^i
//       = S_j [- dS_dba_j b_a0] + (R_j - I) t_BC,        mu_j^i = R_j R_BC bearing_j^i / |.|
// This is eq. (14) per feature instead of "feature 1 minus feature i": the two are related by an
// invertible row operation, so N(Xi) and every resolvability statement are the same (docs/martinelli.md).
#pragma once
#include <Eigen/Core>

#include "previo/init/init_window.h"

namespace previo {

struct XiSystem {
  Eigen::MatrixXd Xi;
  Eigen::VectorXd S;
  int n_frames = 0;
  int n_features = 0;
  bool acc_bias = false;
  int firstDepthColumn() const { return acc_bias ? 9 : 6; }
  int depthColumn(int frame, int feature) const { return firstDepthColumn() + frame * n_features + feature; }
};

// Xi and S at gyro-bias offset dbg from the window's linearization point, first order as Forster eq. (36):
// R_j(dbg) = R_j Exp(dR_dbg_j dbg), S_j(dbg) = S_j + dS_dbg_j dbg.
XiSystem buildXi(const InitWindow& window, const CameraExtrinsics& cam, bool acc_bias,
                 const Vec3& dbg = Vec3::Zero());

// Schur-reduced form of the same least squares, for windows with many features: each lambda_j^i (j >= 2) is
// eliminated from its own 3 rows (projection orthogonal to mu_j^i), then lambda_1^i from the rows of feature
// i, leaving |Xi X - S|^2 = |A y - b|^2 + offset over y = [G, V, (b_a)] at the best depths. O(n_i N_f).
struct ReducedXi {
  Eigen::MatrixXd A;        // k x k with A^T A = N (k = 6, or 9 with b_a)
  Eigen::VectorXd b;
  double offset = 0.0;
  Eigen::MatrixXd N;        // normal matrix of y
  int no_parallax = 0;      // features whose depth column vanishes after the projection (depth free)
  XiSystem layout;          // sizes only: Xi and S are left empty
};
ReducedXi reduceXi(const InitWindow& window, const CameraExtrinsics& cam, bool acc_bias);

// The full X of eq. (16) from y = [G, V, (b_a)]: the depths that minimize the residual for that y.
Eigen::VectorXd expandReduced(const InitWindow& window, const CameraExtrinsics& cam, bool acc_bias,
                              const Eigen::VectorXd& y);

// |Xi X - S|^2 block by block, without forming Xi.
double xiCost(const InitWindow& window, const CameraExtrinsics& cam, bool acc_bias, const Eigen::VectorXd& X);

// d(Xi(dbg) X - S(dbg)) / d dbg, (rows of Xi) x 3.
Eigen::MatrixXd xiResidualGyroBiasJacobian(const InitWindow& window, const CameraExtrinsics& cam, bool acc_bias,
                                           const Eigen::VectorXd& X, const Vec3& dbg);

}  // namespace previo

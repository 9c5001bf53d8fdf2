#include "previo/init/xi_system.h"

#include "previo/geometry/so3.h"

namespace previo {

namespace {
Mat3 rotationAt(const InitFrame& f, const Vec3& dbg) { return f.R * expSO3(f.dR_dbg * dbg); }
}  // namespace

XiSystem buildXi(const InitWindow& w, const CameraImuTransform& cam, bool acc_bias, const Vec3& dbg) {
  validateWindow(w);
  XiSystem s;
  s.n_frames = w.numFrames();
  s.n_features = w.numFeatures();
  s.acc_bias = acc_bias;
  const int rows = 3 * (s.n_frames - 1) * s.n_features;
  const int cols = s.firstDepthColumn() + s.n_frames * s.n_features;
  s.Xi.setZero(rows, cols);
  s.S.setZero(rows);
  for (int j = 1; j < s.n_frames; ++j) {
    const InitFrame& f = w.frames[j];
    const double t = f.t;
    const Mat3 Rj = rotationAt(f, dbg);
    const Vec3 Sj = f.S + f.dS_dbg * dbg;
    for (int i = 0; i < s.n_features; ++i) {
      const int r = 3 * ((j - 1) * s.n_features + i);
      s.Xi.block<3, 3>(r, 0) = -0.5 * t * t * Mat3::Identity();  // T_j of eq. (15)
      s.Xi.block<3, 3>(r, 3) = -t * Mat3::Identity();            // S_j of eq. (15)
      s.S.segment<3>(r) = Sj + (Rj - Mat3::Identity()) * cam.t_BC;
      if (acc_bias) {
        s.Xi.block<3, 3>(r, 6) = -f.dS_dba;
        s.S.segment<3>(r) -= f.dS_dba * w.bias_acc;
      }
      s.Xi.block<3, 1>(r, s.depthColumn(0, i)) = (cam.R_BC * w.frames[0].bearings[i]).normalized();
      s.Xi.block<3, 1>(r, s.depthColumn(j, i)) = -(Rj * cam.R_BC * f.bearings[i].normalized());
    }
  }
  return s;
}

// r_ji = ... - lambda_j R_j(dbg) m - S_j(dbg) - (R_j(dbg) - I) t_BC; with R_j(dbg + d) ~= R_j(dbg) Exp(J_r(phi) J d),
// phi = dR_dbg_j dbg, J = dR_dbg_j: d(R_j v)/dd = -R_j(dbg) [v]x J_r(phi) J.
Eigen::MatrixXd xiResidualGyroBiasJacobian(const InitWindow& w, const CameraImuTransform& cam, bool acc_bias,
                                           const Eigen::VectorXd& X, const Vec3& dbg) {
  validateWindow(w);
  const int nj = w.numFrames(), nf = w.numFeatures();
  const int d0 = acc_bias ? 9 : 6;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3 * (nj - 1) * nf, 3);
  for (int j = 1; j < nj; ++j) {
    const InitFrame& f = w.frames[j];
    const Vec3 phi = f.dR_dbg * dbg;
    const Mat3 Rj = f.R * expSO3(phi);
    const Mat3 Jb = rightJacobian(phi) * f.dR_dbg;
    for (int i = 0; i < nf; ++i) {
      const Vec3 m = cam.R_BC * f.bearings[i].normalized();
      const double lambda = X[d0 + j * nf + i];
      J.block<3, 3>(3 * ((j - 1) * nf + i), 0) = lambda * Rj * hat(m) * Jb - f.dS_dbg + Rj * hat(cam.t_BC) * Jb;
    }
  }
  return J;
}

}  // namespace previo

#include "previo/init/xi_system.h"

#include <cmath>
#include <vector>

#include "previo/geometry/so3.h"
#include "previo/linalg/dense_decompositions.h"

namespace previo {

namespace {
Mat3 rotationAt(const InitFrame& f, const Vec3& dbg) { return f.R * expSO3(f.dR_dbg * dbg); }

// One 3-row block (frame j >= 1, feature i): a y + lambda_1 mu1 - lambda_j muj = s, y = [G, V, (b_a)].
struct Block {
  Eigen::Matrix<double, 3, Eigen::Dynamic> a;
  Vec3 mu1, muj, s;
};

Block blockOf(const InitWindow& w, const CameraExtrinsics& cam, bool acc_bias, int j, int i) {
  const InitFrame& f = w.frames[j];
  const double t = f.t;
  Block b;
  b.a.setZero(3, acc_bias ? 9 : 6);
  b.a.leftCols<3>() = -0.5 * t * t * Mat3::Identity();  // T_j of eq. (15)
  b.a.middleCols<3>(3) = -t * Mat3::Identity();         // S_j of eq. (15)
  b.s = f.S + (f.R - Mat3::Identity()) * cam.t_BC;
  if (acc_bias) {
    b.a.rightCols<3>() = -f.dS_dba;
    b.s -= f.dS_dba * w.bias_acc;
  }
  b.mu1 = (cam.R_BC * w.frames[0].bearings[i]).normalized();
  b.muj = f.R * cam.R_BC * f.bearings[i].normalized();
  return b;
}
}  // namespace

ReducedXi reduceXi(const InitWindow& w, const CameraExtrinsics& cam, bool acc_bias) {
  validateWindow(w);
  ReducedXi red;
  XiSystem& L = red.layout;
  L.n_frames = w.numFrames();
  L.n_features = w.numFeatures();
  L.acc_bias = acc_bias;
  const int k = acc_bias ? 9 : 6;
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(k, k);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(k);
  double c0 = 0.0;
  for (int i = 0; i < L.n_features; ++i) {
    // projected rows of feature i: K y + c lambda_1 = z
    Eigen::MatrixXd KtK = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd Ktc = Eigen::VectorXd::Zero(k), Ktz = Eigen::VectorXd::Zero(k);
    double ctc = 0.0, ctz = 0.0, ztz = 0.0;
    for (int j = 1; j < L.n_frames; ++j) {
      const Block bl = blockOf(w, cam, acc_bias, j, i);
      const Mat3 P = Mat3::Identity() - bl.muj * bl.muj.transpose();
      const Eigen::Matrix<double, 3, Eigen::Dynamic> K = P * bl.a;
      const Vec3 c = P * bl.mu1, z = P * bl.s;
      KtK += K.transpose() * K;
      Ktc += K.transpose() * c;
      Ktz += K.transpose() * z;
      ctc += c.squaredNorm();
      ctz += c.dot(z);
      ztz += z.squaredNorm();
    }
    if (ctc > 1e-20) {
      N += KtK - Ktc * Ktc.transpose() / ctc;
      r += Ktz - Ktc * (ctz / ctc);
      c0 += ztz - ctz * ctz / ctc;
    } else {
      ++red.no_parallax;
      N += KtK;
      r += Ktz;
      c0 += ztz;
    }
  }
  red.N = 0.5 * (N + N.transpose());
  const linalg::SymmetricEigen es = linalg::symmetricEigen(red.N);
  const Eigen::VectorXd d = es.values.cwiseMax(0.0);
  const double dmax = d.maxCoeff();
  red.A = d.cwiseSqrt().asDiagonal() * es.vectors.transpose();
  const Eigen::VectorXd qr = es.vectors.transpose() * r;
  red.b.setZero(k);
  for (int l = 0; l < k; ++l)
    if (d[l] > 1e-15 * dmax && d[l] > 0.0) red.b[l] = qr[l] / std::sqrt(d[l]);
  red.offset = c0 - red.b.squaredNorm();
  return red;
}

Eigen::VectorXd expandReduced(const InitWindow& w, const CameraExtrinsics& cam, bool acc_bias,
                              const Eigen::VectorXd& y) {
  const int nj = w.numFrames(), nf = w.numFeatures(), k = acc_bias ? 9 : 6;
  Eigen::VectorXd X(k + nj * nf);
  X.head(k) = y;
  for (int i = 0; i < nf; ++i) {
    double ctc = 0.0, ct = 0.0;
    std::vector<Block> blocks;
    for (int j = 1; j < nj; ++j) {
      blocks.push_back(blockOf(w, cam, acc_bias, j, i));
      const Block& bl = blocks.back();
      const Mat3 P = Mat3::Identity() - bl.muj * bl.muj.transpose();
      const Vec3 c = P * bl.mu1;
      ctc += c.squaredNorm();
      ct += c.dot(P * (bl.s - bl.a * y));
    }
    const double l1 = ctc > 1e-20 ? ct / ctc : 0.0;
    X[k + i] = l1;
    for (int j = 1; j < nj; ++j) {
      const Block& bl = blocks[j - 1];
      X[k + j * nf + i] = bl.muj.dot(bl.a * y + l1 * bl.mu1 - bl.s);
    }
  }
  return X;
}

double xiCost(const InitWindow& w, const CameraExtrinsics& cam, bool acc_bias, const Eigen::VectorXd& X) {
  const int nj = w.numFrames(), nf = w.numFeatures(), k = acc_bias ? 9 : 6;
  double c = 0.0;
  for (int j = 1; j < nj; ++j)
    for (int i = 0; i < nf; ++i) {
      const Block bl = blockOf(w, cam, acc_bias, j, i);
      c += (bl.a * X.head(k) + X[k + i] * bl.mu1 - X[k + j * nf + i] * bl.muj - bl.s).squaredNorm();
    }
  return c;
}

XiSystem buildXi(const InitWindow& w, const CameraExtrinsics& cam, bool acc_bias, const Vec3& dbg) {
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
Eigen::MatrixXd xiResidualGyroBiasJacobian(const InitWindow& w, const CameraExtrinsics& cam, bool acc_bias,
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

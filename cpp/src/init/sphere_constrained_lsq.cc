#include "previo/init/sphere_constrained_lsq.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "previo/linalg/dense_decompositions.h"

namespace previo {

std::vector<SphereStationaryPoint> sphereConstrainedStationaryPoints(const Eigen::MatrixXd& A,
                                                                     const Eigen::VectorXd& b, double radius) {
  if (A.cols() < 3) throw std::invalid_argument("sphere-constrained lsq: A needs >= 3 columns");
  if (A.rows() != b.size()) throw std::invalid_argument("sphere-constrained lsq: A rows != b size");
  if (!(radius > 0.0) || !std::isfinite(radius)) throw std::invalid_argument("sphere-constrained lsq: radius must be > 0");
  if (!A.allFinite() || !b.allFinite()) throw std::invalid_argument("sphere-constrained lsq: non-finite A or b");
  const Eigen::Index ny = A.cols() - 3;
  const Eigen::MatrixXd AG = A.leftCols(3);
  const Eigen::MatrixXd AY = A.rightCols(ny);

  // Eliminate y: y(G) = A_y^+ (b - A_G G); P = I - A_y A_y^+ applied to A_G and b.
  std::optional<linalg::MinimumNormSolver> cod;
  Eigen::MatrixXd PAG = AG;
  Eigen::VectorXd Pb = b;
  if (ny > 0) {
    cod.emplace(AY, 1e-12);
    PAG -= AY * cod->solve(AG);
    Pb -= AY * cod->solve(b);
  }
  const Mat3 M = PAG.transpose() * PAG;
  const Vec3 m = PAG.transpose() * Pb;
  Eigen::SelfAdjointEigenSolver<Mat3> es(M);
  const Vec3 d = es.eigenvalues();  // ascending
  const Mat3 Q = es.eigenvectors();
  const Vec3 mt = Q.transpose() * m;
  const double r2 = radius * radius;
  const double scale = std::max({std::abs(d[2]), m.norm() / radius, 1e-300});
  const double hard_tol = 1e-9 * scale;

  std::vector<Vec3> candidates;  // G in the eigenbasis of M
  // Secular roots: real eigenvalues of the 6x6 linearization (D - nu)^2 y = mt mt^T y / r^2, in units of
  // `scale` so that the identity block does not swamp a tiny M (short windows, unknown b_a), then polished
  // by Newton on phi(nu) = sum mt_k^2 / (d_k - nu)^2 - r^2.
  const Vec3 ds = d / scale, mts = mt / scale;
  Mat6 B = Mat6::Zero();
  B.topLeftCorner<3, 3>() = ds.asDiagonal();
  B.topRightCorner<3, 3>() = -Mat3::Identity();
  B.bottomLeftCorner<3, 3>() = -mts * mts.transpose() / r2;
  B.bottomRightCorner<3, 3>() = ds.asDiagonal();
  const Eigen::Matrix<std::complex<double>, 6, 1> nus = linalg::eigenvalues6(B);
  for (int k = 0; k < 6; ++k) {
    const std::complex<double> nu = nus[k];
    if (std::abs(nu.imag()) > 1e-6) continue;
    double v = nu.real() * scale;
    if (((d.array() - v).abs() < hard_tol).any()) continue;  // handled as a hard case below
    for (int it = 0; it < 3; ++it) {
      const Eigen::Array3d q = mt.array() / (d.array() - v);
      const double dphi = 2.0 * (q * q / (d.array() - v)).sum();
      if (dphi == 0.0 || !std::isfinite(dphi)) break;
      const double nv = v - ((q * q).sum() - r2) / dphi;
      if (!std::isfinite(nv) || ((d.array() - nv).abs() < hard_tol).any()) break;
      v = nv;
    }
    candidates.push_back((mt.array() / (d.array() - v)).matrix());
  }
  // Hard case nu = d_k: m has (almost) no component along q_k; G = (M - d_k I)^+ m +- s q_k.
  for (int k = 0; k < 3; ++k) {
    Vec3 Gt = Vec3::Zero();
    for (int l = 0; l < 3; ++l)
      if (std::abs(d[l] - d[k]) > hard_tol) Gt[l] = mt[l] / (d[l] - d[k]);
    const double rem = r2 - Gt.squaredNorm();
    if (rem < 0.0) continue;
    Gt[k] = std::sqrt(rem);
    candidates.push_back(Gt);
    Gt[k] = -Gt[k];
    candidates.push_back(Gt);
  }

  std::vector<SphereStationaryPoint> out;
  const double grad_tol = 1e-7 * (std::abs(d[2]) * radius + m.norm()) + 1e-300;
  for (const Vec3& Gt : candidates) {
    if (!Gt.allFinite() || Gt.norm() == 0.0) continue;
    const Vec3 G = radius * (Q * Gt).normalized();  // |G| = radius exactly
    const Vec3 u = G / radius;
    const Vec3 grad = M * G - m;
    if ((grad - u * u.dot(grad)).norm() > grad_tol) continue;  // not a stationary point
    bool duplicate = false;
    for (const auto& p : out) duplicate = duplicate || (p.x.head<3>() - G).norm() < 1e-7 * radius;
    if (duplicate) continue;
    SphereStationaryPoint p;
    p.x.resize(A.cols());
    p.x.head<3>() = G;
    if (ny > 0) p.x.tail(ny) = cod->solve(Eigen::VectorXd(b - AG * G));
    p.cost = (A * p.x - b).squaredNorm();
    p.multiplier = G.dot(grad) / r2;
    const auto T = sphereTangentBasis(u);
    const Eigen::Matrix2d H = T.transpose() * (M - p.multiplier * Mat3::Identity()) * T;
    p.local_minimum = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(H).eigenvalues()[0] >= -1e-9 * scale;
    out.push_back(std::move(p));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.cost < b.cost; });
  return out;
}

}  // namespace previo

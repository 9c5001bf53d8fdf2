#include "previo/init/closed_form.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "previo/init/sphere_constrained_lsq.h"
#include "previo/init/xi_system.h"

namespace previo {

namespace {
constexpr int kDenseResolvabilityColumns = 300;

ClosedFormSolution unpack(const InitWindow& w, const CameraExtrinsics& cam, const XiSystem& s,
                          const Eigen::VectorXd& X, const Vec3& dbg) {
  ClosedFormSolution sol;
  sol.X = X;
  sol.G = X.head<3>();
  sol.V = X.segment<3>(3);
  sol.bias_acc = s.acc_bias ? Vec3(X.segment<3>(6)) : w.bias_acc;
  sol.bias_gyro = w.bias_gyro + dbg;
  sol.depths.resize(s.n_frames, s.n_features);
  for (int j = 0; j < s.n_frames; ++j)
    for (int i = 0; i < s.n_features; ++i) sol.depths(j, i) = X[s.depthColumn(j, i)];
  for (int i = 0; i < s.n_features; ++i)
    sol.features.push_back(sol.depths(0, i) * (cam.R_BC * w.frames[0].bearings[i].normalized()) + cam.t_BC);
  sol.positive_depths = (sol.depths.array() > 0.0).all();
  return sol;
}

// Gauss-Newton over (G on the sphere |G| = g, the other unknowns of X, dbg) on r = Xi(dbg) X - S(dbg),
// from a closed-form stationary point; steps are halved while they do not decrease the cost.
void refineGyroBias(const InitWindow& w, const CameraExtrinsics& cam, const ClosedFormOptions& o,
                    Eigen::VectorXd* X, Vec3* dbg, double* cost) {
  const bool ab = o.estimate_acc_bias;
  auto costAt = [&](const Eigen::VectorXd& x, const Vec3& db) {
    const XiSystem s = buildXi(w, cam, ab, db);
    return (s.Xi * x - s.S).squaredNorm();
  };
  const Eigen::Index n = X->size();
  *cost = costAt(*X, *dbg);
  for (int it = 0; it < o.max_iterations; ++it) {
    const XiSystem s = buildXi(w, cam, ab, *dbg);
    const Eigen::VectorXd r = s.Xi * *X - s.S;
    const auto T = sphereTangentBasis(X->head<3>().normalized());
    Eigen::MatrixXd J(r.size(), n - 1 + 3);
    J.leftCols(2) = s.Xi.leftCols(3) * T;
    J.middleCols(2, n - 3) = s.Xi.rightCols(n - 3);
    J.rightCols(3) = xiResidualGyroBiasJacobian(w, cam, ab, *X, *dbg);
    const Eigen::VectorXd step = -J.colPivHouseholderQr().solve(r);
    double alpha = 1.0;
    bool improved = false;
    for (int h = 0; h < 12 && !improved; ++h, alpha *= 0.5) {
      Eigen::VectorXd x = *X;
      x.head<3>() = o.gravity * (X->head<3>() + alpha * T * step.head<2>()).normalized();
      x.tail(n - 3) += alpha * step.segment(2, n - 3);
      const Vec3 db = *dbg + alpha * step.tail<3>();
      const double c = costAt(x, db);
      if (c <= *cost) {
        improved = true;
        *X = x;
        *dbg = db;
        *cost = c;
      }
    }
    if (!improved || alpha * step.norm() < 1e-12 * (1.0 + X->norm())) break;
  }
}
}  // namespace

ClosedFormResult solveClosedForm(const InitWindow& w, const CameraExtrinsics& cam, const ClosedFormOptions& o) {
  if (!(o.gravity > 0.0) || !std::isfinite(o.gravity))
    throw std::invalid_argument("closed-form init: gravity must be finite and > 0");
  if (!cam.R_BC.allFinite() || !cam.t_BC.allFinite() ||
      (cam.R_BC.transpose() * cam.R_BC - Mat3::Identity()).norm() > 1e-6)
    throw std::invalid_argument("closed-form init: camera-IMU rotation R_BC must be a finite rotation matrix");
  // Depths eliminated block by block (reduceXi); the dense SVD of Xi only decides Theorem 3 for small
  // windows, where it also names degenerate layouts.
  const ReducedXi red = reduceXi(w, cam, o.estimate_acc_bias);
  const XiSystem& s = red.layout;
  const int cols = s.firstDepthColumn() + s.n_frames * s.n_features;
  ClosedFormResult out;
  out.resolvability = cols <= kDenseResolvabilityColumns
                          ? analyzeResolvability(buildXi(w, cam, o.estimate_acc_bias), o.null_tolerance)
                          : analyzeReducedResolvability(red, o.null_tolerance);
  if (out.resolvability.count == SolutionCount::Infinite)
    throw std::invalid_argument("closed-form init: not resolvable: " + out.resolvability.reason);
  for (SphereStationaryPoint p : sphereConstrainedStationaryPoints(red.A, red.b, o.gravity)) {
    p.x = expandReduced(w, cam, o.estimate_acc_bias, p.x);
    p.cost = xiCost(w, cam, o.estimate_acc_bias, p.x);
    ClosedFormSolution sol = unpack(w, cam, s, p.x, Vec3::Zero());
    sol.cost = p.cost;
    sol.multiplier = p.multiplier;
    sol.local_minimum = p.local_minimum;
    out.stationary_points.push_back(sol);
    if (!p.local_minimum) continue;
    if (o.refine_gyro_bias) {
      Eigen::VectorXd X = p.x;
      Vec3 dbg = Vec3::Zero();
      double cost = p.cost;
      refineGyroBias(w, cam, o, &X, &dbg, &cost);
      const double nu = sol.multiplier;
      sol = unpack(w, cam, s, X, dbg);
      sol.cost = cost;
      sol.multiplier = nu;
      sol.local_minimum = true;
    }
    out.solutions.push_back(sol);
  }
  std::stable_sort(out.solutions.begin(), out.solutions.end(), [](const auto& a, const auto& b) {
    if (a.positive_depths != b.positive_depths) return a.positive_depths;
    return a.cost < b.cost;
  });
  return out;
}

}  // namespace previo

#include "previo/graph/frame_refinement.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <stdexcept>
#include <string>

#include "previo/graph/prior_factor.h"
#include "previo/imu/imu_factor.h"
#include "previo/vision/projection.h"

namespace previo {

FrameRefinement refineFrame(const VisionOptions& vision, const KeyframeState& predicted, const Mat9& P,
                            const std::vector<std::pair<int, Vec2>>& obs, const std::vector<Mat2>& whitening,
                            const std::map<int, Vec3>& points, int max_iterations,
                            const std::map<int, Mat3>& point_covariances) {
  if (!whitening.empty() && whitening.size() != obs.size())
    throw std::invalid_argument("refineFrame: " + std::to_string(whitening.size()) + " whitening matrices for " +
                                std::to_string(obs.size()) + " observations");
  const Eigen::LLT<Mat9> llt(P);
  if (llt.info() != Eigen::Success || !P.allFinite())
    throw std::invalid_argument("refineFrame: prior covariance is not positive definite");
  const Mat9 L_inv = llt.matrixL().solve(Mat9::Identity());  // whitening of the prior: P^-1 = L^-T L^-1
  const double min_depth = vision.triangulation.min_depth;

  FrameRefinement out;
  out.x = predicted;
  Mat9 H;
  for (int it = 0; it <= max_iterations; ++it) {
    // Prior: r = L^-1 local(x_pred, x), d r / d x = L^-1 J_local (graph/prior_factor.h localJacobian).
    const Mat9 Jl = L_inv * localJacobian(predicted, out.x).topLeftCorner<9, 9>();
    const Vec9 rp = L_inv * predicted.nav.local(out.x.nav);
    H = Jl.transpose() * Jl;
    Vec9 g = Jl.transpose() * rp;
    out.used = out.inliers = 0;
    for (std::size_t k = 0; k < obs.size(); ++k) {
      const auto pt = points.find(obs[k].first);
      Projection pr;
      if (pt == points.end() || !project(out.x.nav, vision.camera, pt->second, obs[k].second, min_depth, &pr)) continue;
      Mat2 W = (whitening.empty() ? Mat2::Identity() : whitening[k]) / vision.sigma;
      const auto pc = point_covariances.find(obs[k].first);
      if (pc != point_covariances.end()) {  // C = (W^T W)^-1 + J_p Sigma_p J_p^T, whitened by L^-1 (C = L L^T)
        const Mat2 W_inv = W.inverse();
        const Mat2 C = W_inv * W_inv.transpose() + pr.J_point * pc->second * pr.J_point.transpose();
        W = C.llt().matrixL().solve(Mat2::Identity());
      }
      const Vec2 r = W * pr.r;
      const Mat26 J = W * pr.J_pose;
      const double s = r.squaredNorm();
      const double w = vision.loss.weight(s);
      ++out.used;
      out.inliers += s <= vision.loss.c * vision.loss.c;
      H.topLeftCorner<6, 6>() += w * J.transpose() * J;
      g.head<6>() += w * J.transpose() * r;
    }
    if (it == max_iterations) break;
    const Vec9 dx = -H.ldlt().solve(g);
    if (!dx.allFinite()) break;
    out.x.nav = out.x.nav.retract(dx);
    out.iterations = it + 1;
    if (dx.norm() < 1e-10) break;
  }
  out.covariance = H.ldlt().solve(Mat9::Identity());
  return out;
}

Mat3 pointInformation(const VisionOptions& vision, const NavState& x, const Vec2& uv, const Mat2& W, const Vec3& p_W) {
  Projection pr;
  if (!project(x, vision.camera, p_W, uv, 0.0, &pr, ProjectionJacobians::kPoint)) return Mat3::Zero();
  const Mat23 J = W * pr.J_point / vision.sigma;
  return J.transpose() * J;
}

FrameRefinement refineAfterKeyframe(const VisionOptions& vision, const KeyframeState& xi, const Mat15& P_i,
                                    const PreintegratedImu& pim, const std::vector<std::pair<int, Vec2>>& obs,
                                    const std::vector<Mat2>& whitening, const std::map<int, Vec3>& points,
                                    const std::map<int, Mat3>& point_information) {
  const KeyframeState predicted(pim.predict(xi.nav, xi.ba, xi.bg), xi.ba, xi.bg);
  // r(x_i, x_j) ~ J_i d_i + J_j d_j + n, n ~ N(0, Sigma_ij): at r = 0, d_j = -J_j^-1 (J_i d_i + n). The
  // frame is refined relative to the keyframe and the map, which move together: with x_i held, the prior
  // is the IMU noise alone, J_j^-1 Sigma_ij J_j^-T; the keyframe's own uncertainty,
  // J_j^-1 J_i P_i J_i^T J_j^-T, is added to the result's covariance afterwards.
  const ImuFactor imu(0, 1, pim);
  FactorJacobian Ji, Jj;
  imu.evaluate(xi, predicted, &Ji, &Jj);
  const Mat9 W_inv = imu.sqrtInformation().inverse();  // Sigma_ij = W^-1 W^-T, in the residual's own order
  const Mat9 A = Jj.leftCols<9>().inverse();
  const Mat9 C_imu = A * W_inv * W_inv.transpose() * A.transpose();
  const Mat9 C_kf = A * Ji * P_i * Ji.transpose() * A.transpose();
  std::map<int, Mat3> point_cov;
  for (const auto& kv : point_information) {
    const Eigen::LDLT<Mat3> ldlt(kv.second);
    if (ldlt.info() == Eigen::Success && ldlt.vectorD().minCoeff() > 1e-9 * std::max(1.0, ldlt.vectorD().maxCoeff()))
      point_cov[kv.first] = ldlt.solve(Mat3::Identity());
  }
  FrameRefinement r = refineFrame(vision, predicted, 0.5 * (C_imu + C_imu.transpose()), obs, whitening, points, 5, point_cov);
  r.covariance += 0.5 * (C_kf + C_kf.transpose());
  return r;
}

}  // namespace previo

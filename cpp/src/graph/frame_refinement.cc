#include "previo/graph/frame_refinement.h"

#include <Eigen/Cholesky>
#include <stdexcept>
#include <string>

#include "previo/graph/prior_factor.h"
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

}  // namespace previo

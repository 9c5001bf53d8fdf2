#include "previo/vision/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace previo {

const char* toString(TriangulationStatus s) {
  switch (s) {
    case TriangulationStatus::kOk: return "ok";
    case TriangulationStatus::kTooFewViews: return "too few views";
    case TriangulationStatus::kDegenerate: return "degenerate (low parallax)";
    case TriangulationStatus::kBehindCamera: return "behind camera";
  }
  return "?";
}

TriangulationStatus triangulate(const std::vector<const NavState*>& poses, const std::vector<Vec2>& uv,
                                const CameraExtrinsics& cam, const TriangulationOptions& opt, Vec3* p_W,
                                const Vec3* warm_start, const RobustLoss& loss, double sigma,
                                const std::vector<Mat2>* W) {
  const std::size_t n = poses.size();
  if (n < 2) return TriangulationStatus::kTooFewViews;
  if (!hasParallax(poses, uv, cam, opt.min_parallax_deg)) return TriangulationStatus::kDegenerate;
  Vec3 p;
  if (warm_start) {
    p = *warm_start;
  } else {
    std::vector<Vec3> rays(n), centers(n);
    for (std::size_t k = 0; k < n; ++k) {
      rays[k] = (poses[k]->R * cam.R_BC * Vec3(uv[k].x(), uv[k].y(), 1.0)).normalized();
      centers[k] = poses[k]->p + poses[k]->R * cam.t_BC;
    }
    // Midpoint least squares: sum_k (I - r_k r_k^T)(p - c_k) = 0.
    Mat3 A = Mat3::Zero();
    Vec3 b = Vec3::Zero();
    for (std::size_t k = 0; k < n; ++k) {
      const Mat3 P = Mat3::Identity() - rays[k] * rays[k].transpose();
      A += P;
      b += P * centers[k];
    }
    p = A.ldlt().solve(b);
  }
  if (!refinePoint(poses, uv, cam, opt.min_depth, opt.gauss_newton_iterations, &p, loss, sigma, W))
    return TriangulationStatus::kBehindCamera;
  // Rays with parallax can still meet far away (an outlier track): the point is then near infinity.
  if (!pointHasParallax(poses, cam, p, opt.min_parallax_deg)) return TriangulationStatus::kDegenerate;
  *p_W = p;
  return TriangulationStatus::kOk;
}

bool hasParallax(const std::vector<const NavState*>& poses, const std::vector<Vec2>& uv, const CameraExtrinsics& cam,
                 double min_parallax_deg) {
  const std::size_t n = poses.size();
  thread_local std::vector<Vec3> rays;  // reused: this runs per landmark per linearization
  rays.resize(n);
  for (std::size_t k = 0; k < n; ++k) rays[k] = (poses[k]->R * cam.R_BC * Vec3(uv[k].x(), uv[k].y(), 1.0)).normalized();
  const double cos_max = std::cos(min_parallax_deg * M_PI / 180.0);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b)
      if (rays[a].dot(rays[b]) <= cos_max) return true;
  return false;
}

bool pointHasParallax(const std::vector<const NavState*>& poses, const CameraExtrinsics& cam, const Vec3& p_W,
                      double min_parallax_deg) {
  const std::size_t n = poses.size();
  thread_local std::vector<Vec3> dirs;  // reused, as in hasParallax
  dirs.resize(n);
  for (std::size_t k = 0; k < n; ++k) dirs[k] = (poses[k]->p + poses[k]->R * cam.t_BC - p_W).normalized();
  const double cos_max = std::cos(min_parallax_deg * M_PI / 180.0);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b)
      if (dirs[a].dot(dirs[b]) <= cos_max) return true;
  return false;
}

bool refinePoint(const std::vector<const NavState*>& poses, const std::vector<Vec2>& uv,
                 const CameraExtrinsics& cam, double min_depth, int iterations, Vec3* p_W,
                 const RobustLoss& loss, double sigma, const std::vector<Mat2>* W) {
  Vec3& p = *p_W;
  Projection pr;
  for (int it = 0; it < iterations; ++it) {
    Mat3 H = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    for (std::size_t k = 0; k < poses.size(); ++k) {
      if (!project(*poses[k], cam, p, uv[k], min_depth, &pr, ProjectionJacobians::kPoint)) return false;
      const Mat2 Wk = W ? (*W)[k] : Mat2::Identity();
      const Vec2 r = Wk * pr.r;
      const Mat23 J = Wk * pr.J_point;
      const double w = loss.weight(r.squaredNorm() / (sigma * sigma));
      H.noalias() += w * J.transpose() * J;
      g.noalias() += w * J.transpose() * r;
    }
    const Eigen::LDLT<Mat3> ldlt(H);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12 * ldlt.vectorD().maxCoeff()))
      return false;
    const Vec3 dp = -ldlt.solve(g);
    if (!dp.allFinite()) return false;
    p += dp;
    if (dp.norm() < 1e-9 * (1.0 + p.norm())) break;
  }
  for (const NavState* x : poses)
    if (!(pointInCamera(*x, cam, p).z() > min_depth)) return false;
  return true;
}

}  // namespace previo

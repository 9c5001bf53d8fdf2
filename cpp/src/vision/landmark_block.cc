#include "previo/vision/landmark_block.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "previo/vision/rgbd_projection.h"

namespace previo {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The whitened rows of a (u, v) observation, r = W (pi(p_C) - uv) / sigma, and their Jacobians if Jp
// is given: the one path of both linearize() and cost(). False if p_C is not deeper than min_depth.
bool projectionRows(const VisionOptions& vo, const NavState& x, const Observation& o, const Vec3& p,
                    double min_depth, Vec2* r, Mat26* Jp = nullptr, Mat23* Jl = nullptr) {
  Projection pr;
  if (!project(x, vo.camera, p, o.uv, min_depth, &pr,
               Jp ? ProjectionJacobians::kPoseAndPoint : ProjectionJacobians::kNone))
    return false;
  const Mat2 Wo = (1.0 / vo.sigma) * o.W;
  *r = Wo * pr.r;
  if (Jp) {
    *Jp = Wo * pr.J_pose;
    *Jl = Wo * pr.J_point;
  }
  return true;
}

// The whitened rows of a (u, v, d) observation (Liu eqs. 3-14): W (u, v) rows / sigma, depth row / depth_sigma.
bool rgbdRows(const VisionOptions& vo, const NavState& x, const Observation& o, const Vec3& p, double min_depth,
              Vec3* r, Mat36* Jp = nullptr, Mat3* Jl = nullptr) {
  RgbdProjection rd;
  if (!projectRgbd(x, vo.camera, p, Vec3(o.uv.x(), o.uv.y(), o.depth), min_depth, &rd)) return false;
  Mat3 Wd = Mat3::Zero();
  Wd.topLeftCorner<2, 2>() = (1.0 / vo.sigma) * o.W;
  Wd(2, 2) = 1.0 / vo.depth_sigma;
  *r = Wd * rd.r;
  if (Jp) {
    *Jp = Wd * rd.J_pose;
    *Jl = Wd * rd.J_point;
  }
  return true;
}

// Adds observation a's rows under the robust loss (IRLS: rows scaled by sqrt(rho'(s)), s = |r|^2) to the
// blocks; returns its cost 1/2 rho(s).
template <int Rows>
double addRows(const RobustLoss& loss, std::size_t a, const Eigen::Matrix<double, Rows, 1>& r,
               const Eigen::Matrix<double, Rows, 6>& Jpose, const Eigen::Matrix<double, Rows, 3>& Jpoint,
               LandmarkBlocks* b) {
  const double s = r.squaredNorm();
  const double sw = std::sqrt(loss.weight(s));
  const Eigen::Matrix<double, Rows, 6> Jp = sw * Jpose;
  const Eigen::Matrix<double, Rows, 3> Jl = sw * Jpoint;
  const Eigen::Matrix<double, Rows, 1> rr = sw * r;
  b->H_pp[a].noalias() = Jp.transpose() * Jp;
  b->g_p[a].noalias() = Jp.transpose() * rr;
  b->H_pl[a].noalias() = Jp.transpose() * Jl;
  b->H_ll.noalias() += Jl.transpose() * Jl;
  b->g_l.noalias() += Jl.transpose() * rr;
  return 0.5 * loss.rho(s);
}

// Whether every view sees p deeper than the minimum depth (else the landmark is behind the camera).
bool inFront(const VisionOptions& vo, const std::vector<KeyframeState>& states, const Landmark& l) {
  for (const Observation& o : l.obs)
    if (!(pointInCamera(states[o.keyframe].nav, vo.camera, l.point).z() > vo.triangulation.min_depth)) return false;
  return true;
}

}  // namespace

const LandmarkBlock& LandmarkBlock::of(const VisionOptions& vo, const Landmark& l) {
  static const ProjectionLandmark projection;
  static const RgbdLandmark rgbd;
  static const StructurelessLandmark structureless;
  const bool depth = l.hasDepth();
  if (vo.model == VisionModel::kStructureless) {
    if (depth)
      throw std::invalid_argument(
          "LandmarkBlock: a landmark has a depth observation but the vision model is structureless (it has no depth "
          "row)");
    return structureless;
  }
  return depth ? static_cast<const LandmarkBlock&>(rgbd) : projection;
}

bool ProjectionLandmark::activate(const VisionOptions& vo, const std::vector<KeyframeState>& states,
                                  Landmark* l) const {
  if (!l->has_point) return triangulateLandmark(vo, states, l);
  if (l->obs.size() < 2) {
    l->status = LandmarkStatus::kTooFewViews;
    return false;
  }
  if (!inFront(vo, states, *l)) {
    l->status = LandmarkStatus::kBehindCamera;
    return false;
  }
  // The activity rule of triangulation (and so of structureless landmarks), so that both models
  // minimize the same cost.
  thread_local std::vector<const NavState*> poses;
  thread_local std::vector<Vec2> uv;
  poses.clear();
  uv.clear();
  for (const Observation& o : l->obs) {
    poses.push_back(&states[o.keyframe].nav);
    uv.push_back(o.uv);
  }
  if (!(hasParallax(poses, uv, vo.camera, vo.triangulation.min_parallax_deg) &&
        pointHasParallax(poses, vo.camera, l->point, vo.triangulation.min_parallax_deg))) {
    l->status = LandmarkStatus::kDegenerate;
    return false;
  }
  l->status = LandmarkStatus::kActive;
  return true;
}

// Activation checked the depths, so the rows are taken without the cheirality test.
double ProjectionLandmark::linearize(const VisionOptions& vo, const std::vector<KeyframeState>& states,
                                     const Landmark& l, LandmarkBlocks* b) const {
  b->H_ll.setZero();
  b->g_l.setZero();
  double c = 0.0;
  Vec2 r;
  Mat26 Jp;
  Mat23 Jl;
  for (std::size_t a = 0; a < l.obs.size(); ++a) {
    projectionRows(vo, states[l.obs[a].keyframe].nav, l.obs[a], l.point, -kInf, &r, &Jp, &Jl);
    c += addRows<2>(vo.loss, a, r, Jp, Jl, b);
  }
  return c;
}

double ProjectionLandmark::cost(const VisionOptions& vo, const std::vector<KeyframeState>& states, const Landmark& l,
                                const Vec3& p) const {
  double c = 0.0;
  Vec2 r;
  for (const Observation& o : l.obs) {
    if (!projectionRows(vo, states[o.keyframe].nav, o, p, vo.triangulation.min_depth, &r)) return kInf;
    c += 0.5 * vo.loss.rho(r.squaredNorm());
  }
  return c;
}

bool ProjectionLandmark::backSubstitute(const VisionOptions&, const std::vector<KeyframeState>&, const Landmark& l,
                                        const Vec3& dl, Vec3* p) const {
  *p = l.point + dl;
  return true;
}

// A measured depth fixes the range: one view suffices and there is no parallax test.
bool RgbdLandmark::activate(const VisionOptions& vo, const std::vector<KeyframeState>& states, Landmark* l) const {
  if (!l->has_point) {  // back-project the first RGB-D observation (Liu eq. 3 inverted)
    const Observation& o =
        *std::find_if(l->obs.begin(), l->obs.end(), [](const Observation& q) { return q.hasDepth(); });
    const NavState& x = states[o.keyframe].nav;
    l->point = x.R * (vo.camera.R_BC * (o.depth * Vec3(o.uv.x(), o.uv.y(), 1.0)) + vo.camera.t_BC) + x.p;
    l->has_point = true;
  }
  if (!inFront(vo, states, *l)) {
    l->status = LandmarkStatus::kBehindCamera;
    return false;
  }
  l->status = LandmarkStatus::kActive;
  return true;
}

// Liu eqs. (3)-(9): the depth row joins the landmark's rows, so the Schur step has it; one robust term per
// observation over its whitened (u, v, d) rows.
double RgbdLandmark::linearize(const VisionOptions& vo, const std::vector<KeyframeState>& states, const Landmark& l,
                               LandmarkBlocks* b) const {
  b->H_ll.setZero();
  b->g_l.setZero();
  double c = 0.0;
  for (std::size_t a = 0; a < l.obs.size(); ++a) {
    const Observation& o = l.obs[a];
    const NavState& x = states[o.keyframe].nav;
    if (o.hasDepth()) {
      Vec3 r;
      Mat36 Jp;
      Mat3 Jl;
      rgbdRows(vo, x, o, l.point, -kInf, &r, &Jp, &Jl);
      c += addRows<3>(vo.loss, a, r, Jp, Jl, b);
    } else {
      Vec2 r;
      Mat26 Jp;
      Mat23 Jl;
      projectionRows(vo, x, o, l.point, -kInf, &r, &Jp, &Jl);
      c += addRows<2>(vo.loss, a, r, Jp, Jl, b);
    }
  }
  return c;
}

double RgbdLandmark::cost(const VisionOptions& vo, const std::vector<KeyframeState>& states, const Landmark& l,
                          const Vec3& p) const {
  double c = 0.0;
  const double min_depth = vo.triangulation.min_depth;
  for (const Observation& o : l.obs) {
    double s;
    if (o.hasDepth()) {
      Vec3 r;
      if (!rgbdRows(vo, states[o.keyframe].nav, o, p, min_depth, &r)) return kInf;
      s = r.squaredNorm();
    } else {
      Vec2 r;
      if (!projectionRows(vo, states[o.keyframe].nav, o, p, min_depth, &r)) return kInf;
      s = r.squaredNorm();
    }
    c += 0.5 * vo.loss.rho(s);
  }
  return c;
}

bool StructurelessLandmark::activate(const VisionOptions& vo, const std::vector<KeyframeState>& states,
                                     Landmark* l) const {
  return triangulateLandmark(vo, states, l);
}

// Re-triangulation at the stepped poses from the current point (3 Gauss-Newton steps).
bool StructurelessLandmark::backSubstitute(const VisionOptions& vo, const std::vector<KeyframeState>& stepped,
                                           const Landmark& l, const Vec3&, Vec3* p) const {
  thread_local std::vector<const NavState*> poses;
  thread_local std::vector<Vec2> uv;
  thread_local std::vector<Mat2> W;
  poses.clear();
  uv.clear();
  W.clear();
  for (const Observation& o : l.obs) {
    poses.push_back(&stepped[o.keyframe].nav);
    uv.push_back(o.uv);
    W.push_back(o.W);
  }
  *p = l.point;
  return refinePoint(poses, uv, vo.camera, vo.triangulation.min_depth, 3, p, vo.loss, vo.sigma, &W);
}

}  // namespace previo

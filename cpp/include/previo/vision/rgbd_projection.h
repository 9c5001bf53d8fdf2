// RGB-D feature model of Liu's report, eqs. (3)-(6): a landmark seen as (u, v, d), normalized image
// coordinates and depth along the optical axis, p_C = R_BC^T (R_WB^T (p_W - p_WB) - t_BC),
// (u, v) = (x_C / z_C, y_C / z_C), d = z_C (Liu's f, c_x0, c_y0 are removed by working in normalized
// coordinates, as vision/projection.h). Residual r = [u(p_C) - u, v(p_C) - v, z_C - d]; Jacobians
// (Liu eqs. 7-14 for right perturbations) wrt the keyframe pose [dphi, dp] and the landmark p_W.
// Used by the back-end Problem for observations with a depth (Problem::addObservation(..., depth)).
#pragma once
#include "previo/vision/projection.h"

namespace previo {

using Mat36 = Eigen::Matrix<double, 3, 6>;

struct RgbdProjection {
  Vec3 r;        // [u - u_obs, v - v_obs, z - d_obs]
  Mat36 J_pose;  // d r / d [dphi, dp]
  Mat3 J_point;  // d r / d p_W
  double depth;  // z_C; valid only if depth > min_depth
};

// Returns false (Jacobians unset) if the point is not in front of the camera by more than min_depth.
// Throws std::invalid_argument if uvd is not finite or the measured depth is not positive.
bool projectRgbd(const NavState& x, const CameraExtrinsics& cam, const Vec3& p_W, const Vec3& uvd, double min_depth,
                 RgbdProjection* out);

}  // namespace previo

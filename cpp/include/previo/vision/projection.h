// Reprojection of a world landmark into a camera rigidly mounted on the body (T_BC, conventions.md),
// measured in undistorted normalized image coordinates (u, v) = (x_C / z_C, y_C / z_C).
// Residual r = pi(p_C) - uv; Jacobians wrt the keyframe pose [dphi, dp] (right perturbation, eq. 15)
// and the landmark p_W (additive).
#pragma once
#include "previo/geometry/camera_extrinsics.h"
#include "previo/graph/keyframe_state.h"

namespace previo {

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat26 = Eigen::Matrix<double, 2, 6>;

struct Projection {
  Vec2 r;          // pi(p_C) - uv
  Mat26 J_pose;    // d r / d [dphi, dp]
  Mat23 J_point;   // d r / d p_W
  double depth;    // z_C; the residual and Jacobians are valid only if depth > min_depth
};

// Point in the camera frame.
inline Vec3 pointInCamera(const NavState& x, const CameraExtrinsics& cam, const Vec3& p_W) {
  return cam.R_BC.transpose() * (x.R.transpose() * (p_W - x.p) - cam.t_BC);
}

// Which Jacobians project() fills (the others are left unset): triangulation needs the point's only.
enum class ProjectionJacobians { kNone, kPoint, kPoseAndPoint };

// Returns false (and leaves *out's Jacobians unset) if the point is not in front of the camera by
// more than min_depth: cheirality is reported to the caller, never divided through.
bool project(const NavState& x, const CameraExtrinsics& cam, const Vec3& p_W, const Vec2& uv,
             double min_depth, Projection* out,
             ProjectionJacobians jacobians = ProjectionJacobians::kPoseAndPoint);

}  // namespace previo

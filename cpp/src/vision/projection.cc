#include "previo/vision/projection.h"

namespace previo {

bool project(const NavState& x, const CameraExtrinsics& cam, const Vec3& p_W, const Vec2& uv, double min_depth,
             Projection* out, ProjectionJacobians jacobians) {
  const Vec3 p_B = x.R.transpose() * (p_W - x.p);
  const Vec3 p_C = cam.R_BC.transpose() * (p_B - cam.t_BC);
  out->depth = p_C.z();
  if (!(p_C.z() > min_depth)) return false;
  const double iz = 1.0 / p_C.z();
  out->r = Vec2(p_C.x() * iz, p_C.y() * iz) - uv;
  if (jacobians == ProjectionJacobians::kNone) return true;
  // d pi / d p_C, then p_C = R_BC^T (p_B - t_BC) with dp_B = [p_B]x dphi - dp and dp_B = R^T dp_W.
  Mat23 Dpi;
  Dpi << iz, 0.0, -p_C.x() * iz * iz, 0.0, iz, -p_C.y() * iz * iz;
  const Mat23 A = Dpi * cam.R_BC.transpose();
  out->J_point = A * x.R.transpose();
  if (jacobians == ProjectionJacobians::kPoint) return true;
  out->J_pose.leftCols<3>() = A * hat(p_B);
  out->J_pose.rightCols<3>() = -A;
  return true;
}

}  // namespace previo

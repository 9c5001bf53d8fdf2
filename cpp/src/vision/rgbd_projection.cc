#include "previo/vision/rgbd_projection.h"

#include <stdexcept>

#include "previo/geometry/so3.h"

namespace previo {

bool projectRgbd(const NavState& x, const CameraExtrinsics& cam, const Vec3& p_W, const Vec3& uvd, double min_depth,
                 RgbdProjection* out) {
  if (!uvd.allFinite() || !(uvd.z() > 0.0))
    throw std::invalid_argument("projectRgbd: the observation (u, v, d) must be finite with depth d > 0");
  const Vec3 p_B = x.R.transpose() * (p_W - x.p);
  const Vec3 p_C = cam.R_BC.transpose() * (p_B - cam.t_BC);
  out->depth = p_C.z();
  if (!(p_C.z() > min_depth)) return false;
  const double iz = 1.0 / p_C.z();
  out->r << p_C.x() * iz - uvd.x(), p_C.y() * iz - uvd.y(), p_C.z() - uvd.z();
  Mat3 D;  // d (u, v, d) / d p_C, Liu eqs. (7)-(9) with f = 1
  D << iz, 0.0, -p_C.x() * iz * iz, 0.0, iz, -p_C.y() * iz * iz, 0.0, 0.0, 1.0;
  const Mat3 DR = D * cam.R_BC.transpose();
  out->J_pose.leftCols<3>() = DR * hat(p_B);       // p_B <- Exp(-dphi) p_B
  out->J_pose.rightCols<3>() = -DR;                // p <- p + R dp
  out->J_point = DR * x.R.transpose();
  return true;
}

}  // namespace previo

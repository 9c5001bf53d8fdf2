// The camera pose in the body (IMU) frame, T_BC (docs/conventions.md; EuRoC's T_BS): a point maps as
// p_B = R_BC p_C + t_BC. The one home of the extrinsics for the back-end's vision models and the
// closed-form initialization.
#pragma once
#include "previo/geometry/types.h"

namespace previo {

struct CameraExtrinsics {
  Mat3 R_BC = Mat3::Identity();
  Vec3 t_BC = Vec3::Zero();
};

}  // namespace previo

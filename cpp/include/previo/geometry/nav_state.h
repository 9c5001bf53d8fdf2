// NavState x = (R_WB, p_WB, v_WB) with the retraction of Forster eq. (15), perturbations on the right:
//   R <- R Exp(dphi),  p <- p + R dp,  v <- v + dv;  tangent order [dphi, dp, dv].
#pragma once
#include "previo/geometry/so3.h"

namespace previo {

struct NavState {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  Vec3 v = Vec3::Zero();

  NavState() = default;
  NavState(const Mat3& R_, const Vec3& p_, const Vec3& v_) : R(R_), p(p_), v(v_) {}

  NavState retract(const Vec9& d) const {
    return NavState(R * expSO3(d.head<3>()), p + R * d.segment<3>(3), v + d.tail<3>());
  }
  // Inverse of retract: other == this->retract(this->local(other)).
  Vec9 local(const NavState& other) const {
    Vec9 d;
    d << logSO3(R.transpose() * other.R), R.transpose() * (other.p - p), other.v - v;
    return d;
  }
};

}  // namespace previo

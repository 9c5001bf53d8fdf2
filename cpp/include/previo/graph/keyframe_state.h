// Keyframe variable of the back-end: x_i = (R_WB, p_WB, v_WB, b_a, b_g), 15 dof, tangent order
// [dphi, dp, dv, db_a, db_g] (docs/conventions.md). NavState part retracts as Forster eq. (15), biases
// additively.
#pragma once
#include "previo/geometry/nav_state.h"

namespace previo {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;
using Vec15 = Eigen::Matrix<double, 15, 1>;
using Mat15 = Eigen::Matrix<double, 15, 15>;

struct KeyframeState {
  NavState nav;
  Vec3 ba = Vec3::Zero();
  Vec3 bg = Vec3::Zero();

  KeyframeState() = default;
  KeyframeState(const NavState& n, const Vec3& ba_, const Vec3& bg_) : nav(n), ba(ba_), bg(bg_) {}

  KeyframeState retract(const Vec15& d) const {
    return KeyframeState(nav.retract(d.head<9>()), ba + d.segment<3>(9), bg + d.tail<3>());
  }
  // Inverse of retract: other == retract(local(other)).
  Vec15 local(const KeyframeState& other) const {
    Vec15 d;
    d << nav.local(other.nav), other.ba - ba, other.bg - bg;
    return d;
  }
};

}  // namespace previo

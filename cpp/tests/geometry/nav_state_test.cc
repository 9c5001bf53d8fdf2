#include "previo/geometry/nav_state.h"

#include <gtest/gtest.h>

namespace previo {
namespace {

TEST(NavState, RetractLocalRoundTrip) {
  const NavState x(expSO3(Vec3(0.3, -1.0, 2.0)), Vec3(1, 2, 3), Vec3(-0.5, 0.2, 0.1));
  Vec9 d;
  d << 0.1, -0.2, 0.3, 1.0, -2.0, 0.5, 0.01, 0.02, -0.03;
  const NavState y = x.retract(d);
  EXPECT_LT((x.local(y) - d).norm(), 1e-14);
  EXPECT_LT(x.local(x).norm(), 1e-15);
}

TEST(NavState, RetractionIsTheRightPerturbationOfEq15) {
  const NavState x(expSO3(Vec3(0.3, -1.0, 2.0)), Vec3(1, 2, 3), Vec3(-0.5, 0.2, 0.1));
  Vec9 d = Vec9::Zero();
  d.segment<3>(3) = Vec3(1, 0, 0);  // body-frame position step
  EXPECT_LT((x.retract(d).p - (x.p + x.R.col(0))).norm(), 1e-15);
  d.setZero();
  d.tail<3>() = Vec3(0, 0, 1);  // world-frame velocity step
  EXPECT_LT((x.retract(d).v - (x.v + Vec3(0, 0, 1))).norm(), 1e-15);
  d.setZero();
  d.head<3>() = Vec3(0, 0, 0.2);
  EXPECT_LT((x.retract(d).R - x.R * expSO3(Vec3(0, 0, 0.2))).norm(), 1e-15);
}

}  // namespace
}  // namespace previo

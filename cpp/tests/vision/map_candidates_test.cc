// The candidates of the map search (previo/vision/map_candidates.h): points behind, too near, not finite,
// live, seen at too large an angle or bearing are left out, in map order; one candidate per free grid
// cell, the best viewed first, inside the margin, at most n.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

#include "previo/vision/map_candidates.h"

namespace previo {
namespace {

TEST(MapCandidates, PointsInViewKeepsTheVisibleInMapOrder) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Camera at the origin looking along +z (R_WC = I); reference views from (0, 0, 0) except the last.
  const std::vector<double> X = {0.2, 0.1, 3.0,   // 0: visible
                                 0.0, 0.0, -2.0,  // 1: behind
                                 0.0, 0.0, 0.05,  // 2: nearer than 0.1 m
                                 nan, 0.0, 1.0,   // 3: not finite
                                 0.1, 0.1, 2.0,   // 4: live
                                 9.0, 0.0, 2.0,   // 5: bearing 4.5
                                 0.0, 0.0, 2.0,   // 6: seen 90 degrees from its reference view
                                 -0.3, 0.2, 1.5};  // 7: visible
  std::vector<double> ref(X.size(), 0.0);
  ref[18] = 2.0, ref[20] = 2.0;  // point 6's reference camera at (2, 0, 2)
  const bool live[8] = {false, false, false, false, true, false, false, false};
  const PointsInView v = pointsInView(X.data(), ref.data(), live, 8, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(),
                                      std::cos(40.0 * M_PI / 180.0));
  ASSERT_EQ(v.rows, (std::vector<std::int64_t>{0, 7}));
  EXPECT_LT((v.X_C[1] - Eigen::Vector3d(-0.3, 0.2, 1.5)).norm(), 1e-15);
  EXPECT_NEAR(v.cos_view[0], 1.0, 1e-12);
  // A moved and turned camera: X_C = R_WC^T (X - p_WC).
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  const Eigen::Vector3d p(0.1, -0.2, 0.3);
  const PointsInView w = pointsInView(X.data(), ref.data(), live, 1, R, p, 0.0);
  ASSERT_EQ(w.rows.size(), 1u);
  EXPECT_LT((w.X_C[0] - R.transpose() * (Eigen::Vector3d(0.2, 0.1, 3.0) - p)).norm(), 1e-14);
}

TEST(MapCandidates, OnePerFreeCellBestViewedFirst) {
  const CellGrid grid{24.0, 480 / 24 + 1, 752 / 24 + 1, 752, 480};
  // Two in cell (2, 1) (the better viewed wins), one in a cell with a live track, one too near the border,
  // one not finite, two in their own cells.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> uv = {50.0, 30.0, 60.0, 40.0, 100.0, 100.0, 5.0, 200.0, nan, 100.0, 300.0, 300.0, 200.0, 50.0};
  const std::vector<double> cos = {0.90, 0.95, 0.99, 0.99, 0.99, 0.80, 0.97};
  const std::vector<double> live = {110.0, 110.0};  // cell (4, 4), the third point's
  const std::vector<std::int64_t> pick = pickOnePerCell(uv.data(), cos.data(), 7, live.data(), 1, grid, 12.0, 10);
  EXPECT_EQ(pick, (std::vector<std::int64_t>{6, 1, 5}));
  EXPECT_EQ(pickOnePerCell(uv.data(), cos.data(), 7, live.data(), 1, grid, 12.0, 2), (std::vector<std::int64_t>{6, 1}));
  // A live pixel beyond the grid blocks the nearest cell; none at all leaves the third point free.
  const std::vector<double> far = {-30.0, 1e9};
  EXPECT_EQ(pickOnePerCell(uv.data(), cos.data(), 7, far.data(), 1, grid, 12.0, 10), (std::vector<std::int64_t>{2, 6, 1, 5}));
}

}  // namespace
}  // namespace previo

// The candidates of the map search (docs/frontend.md, Re-observation, step 2), in two passes around the
// projection, which the caller does with its camera model:
// - pointsInView: the rows of the map points that no live track covers, with a finite position, more than
//   min_depth in front of the camera, seen at most at the angle acos(cos_max) from their reference view
//   and within a bearing of max_tan (|x/z|, |y/z|); their camera-frame points and that cosine.
// - pickOnePerCell: of the projected points, those at least `margin` px inside the image whose grid cell
//   holds no live track, one per cell (the best viewed: largest cosine), best viewed first, at most n.
// Every test keeps the points in order, so the result does not depend on the order of the tests.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace previo {

struct PointsInView {
  std::vector<std::int64_t> rows;  // map rows, ascending
  std::vector<Eigen::Vector3d> X_C;  // the points in the camera frame
  std::vector<double> cos_view;  // cosine of the angle between the current and the reference viewing ray
};

// X_W, ref_centre: (N, 3) row-major; live: (N,) nonzero where a live track covers the point.
PointsInView pointsInView(const double* X_W, const double* ref_centre, const bool* live, std::size_t N,
                          const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& p_WC, double cos_max,
                          double min_depth = 0.1, double max_tan = 4.0);

struct CellGrid {
  double cell_px = 24.0;
  int rows = 0, cols = 0;          // cells (a live pixel beyond the grid counts in the nearest cell)
  int image_width = 0, image_height = 0;
};

// uv (M, 2) row-major projections of the points with their cos_view (M,); live_px (L, 2). Returns indices
// into the M points.
std::vector<std::int64_t> pickOnePerCell(const double* uv, const double* cos_view, std::size_t M, const double* live_px,
                                         std::size_t L, const CellGrid& grid, double margin, std::size_t n);

}  // namespace previo

#include "previo/vision/map_candidates.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace previo {

namespace {

// floor(a / b) as numpy's floor_divide computes it (exact where a / b would round to an integer).
double floorDivide(double a, double b) {
  const double mod = std::fmod(a, b);
  double div = (a - mod) / b;
  if (mod != 0.0 && ((b < 0) != (mod < 0))) div -= 1.0;
  double f = std::floor(div);
  if (div - f > 0.5) f += 1.0;
  return f;
}

// A cell index kept inside [0, n - 1] (NaN to 0).
int clampedCell(double v, int n) { return static_cast<int>(std::fmin(std::fmax(v, 0.0), n - 1.0)); }

}  // namespace

PointsInView pointsInView(const double* X_W, const double* ref_centre, const bool* live, std::size_t N,
                          const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& p_WC, double cos_max, double min_depth,
                          double max_tan) {
  PointsInView out;
  for (std::size_t r = 0; r < N; ++r) {
    if (live[r]) continue;
    const Eigen::Vector3d X(X_W[3 * r], X_W[3 * r + 1], X_W[3 * r + 2]);
    if (!X.allFinite()) continue;
    const Eigen::Vector3d d = X - p_WC;
    Eigen::Vector3d Xc;
    for (int j = 0; j < 3; ++j) Xc(j) = d(0) * R_WC(0, j) + d(1) * R_WC(1, j) + d(2) * R_WC(2, j);
    if (!(Xc.z() > min_depth)) continue;
    const Eigen::Vector3d d_ref = X - Eigen::Vector3d(ref_centre[3 * r], ref_centre[3 * r + 1], ref_centre[3 * r + 2]);
    const double norms = std::sqrt(d(0) * d(0) + d(1) * d(1) + d(2) * d(2)) *
                         std::sqrt(d_ref(0) * d_ref(0) + d_ref(1) * d_ref(1) + d_ref(2) * d_ref(2));
    const double cos = (d(0) * d_ref(0) + d(1) * d_ref(1) + d(2) * d_ref(2)) / std::max(norms, 1e-12);
    const double tan = std::max(std::abs(Xc.x() / Xc.z()), std::abs(Xc.y() / Xc.z()));
    if (!(cos >= cos_max) || !(tan < max_tan)) continue;
    out.rows.push_back(static_cast<std::int64_t>(r));
    out.X_C.push_back(Xc);
    out.cos_view.push_back(cos);
  }
  return out;
}

std::vector<std::int64_t> pickOnePerCell(const double* uv, const double* cos_view, std::size_t M, const double* live_px,
                                         std::size_t L, const CellGrid& grid, double margin, std::size_t n) {
  std::vector<bool> taken(static_cast<std::size_t>(grid.rows) * grid.cols, false);  // blocked or picked
  for (std::size_t k = 0; k < L; ++k) {
    const int cx = clampedCell(floorDivide(live_px[2 * k], grid.cell_px), grid.cols);
    const int cy = clampedCell(floorDivide(live_px[2 * k + 1], grid.cell_px), grid.rows);
    taken[static_cast<std::size_t>(cy) * grid.cols + cx] = true;
  }
  std::vector<std::int64_t> cell(M, -1);  // -1: not a candidate
  std::vector<std::int64_t> order;
  for (std::size_t k = 0; k < M; ++k) {
    const double u = uv[2 * k], v = uv[2 * k + 1];
    if (!(u >= margin && v >= margin && u <= grid.image_width - 1 - margin && v <= grid.image_height - 1 - margin))
      continue;
    const int cx = clampedCell(floorDivide(u, grid.cell_px), grid.cols);
    const int cy = clampedCell(floorDivide(v, grid.cell_px), grid.rows);
    cell[k] = static_cast<std::int64_t>(cy) * grid.cols + cx;
    if (!taken[cell[k]]) order.push_back(static_cast<std::int64_t>(k));
  }
  std::stable_sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) { return cos_view[a] > cos_view[b]; });
  std::vector<std::int64_t> pick;
  for (const std::int64_t k : order) {
    if (pick.size() >= n) break;
    if (taken[cell[k]]) continue;
    taken[cell[k]] = true;
    pick.push_back(k);
  }
  return pick;
}

}  // namespace previo

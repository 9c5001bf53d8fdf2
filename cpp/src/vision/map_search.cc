#include "previo/vision/map_search.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace previo {

namespace {

constexpr double kTileCentre = 0.5 * (kTile - 1);

// Level-0 pixels <-> coordinates at `level` (pyrDown halves about pixel centres).
Eigen::Vector2d toLevel(const Eigen::Vector2d& px, int level) {
  return (px.array() + 0.5) * std::exp2(-level) - 0.5;
}

Eigen::Vector2d fromLevel(const Eigen::Vector2d& u, int level) { return (u.array() + 0.5) * std::exp2(level) - 0.5; }

PatchAlignment alignAtLevel(const PyramidView& pyramid, const PatchTemplate& tpl, const Eigen::Vector2d& px, int level,
                            int iterations) {
  const GreyImageView& img = pyramid[level];
  const PatchRegion region{0.0, img.width - 1.0, 0.0, img.height - 1.0};
  PatchAlignment r = alignPatch(img, tpl, toLevel(px, level), region, iterations);
  r.u = fromLevel(r.u, level);
  return r;
}

}  // namespace

Eigen::Matrix3d patchPlanePoints(const Eigen::Vector3d& X_W, const Eigen::Matrix3d& R_ref, const Eigen::Vector3d& c_ref,
                                 const Eigen::Matrix<double, 3, 2>& xn, const Eigen::Matrix3d& R_cur,
                                 const Eigen::Vector3d& p_cur) {
  const Eigen::Vector3d d = X_W - c_ref;
  const double z_ref = d(0) * R_ref(0, 2) + d(1) * R_ref(1, 2) + d(2) * R_ref(2, 2);  // depth in the reference
  Eigen::Matrix3d out;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d X_ref(xn(k, 0) * z_ref, xn(k, 1) * z_ref, z_ref);
    Eigen::Vector3d X_W_k;
    for (int i = 0; i < 3; ++i)
      X_W_k(i) = R_ref(i, 0) * X_ref(0) + R_ref(i, 1) * X_ref(1) + R_ref(i, 2) * X_ref(2) + c_ref(i);
    const Eigen::Vector3d e = X_W_k - p_cur;
    for (int j = 0; j < 3; ++j) out(k, j) = e(0) * R_cur(0, j) + e(1) * R_cur(1, j) + e(2) * R_cur(2, j);
  }
  return out;
}

bool affineWarp(const Eigen::Matrix<double, 3, 2>& neighbour_px, double step, Eigen::Matrix2d* A) {
  A->col(0) = (neighbour_px.row(1) - neighbour_px.row(0)).transpose() / step;
  A->col(1) = (neighbour_px.row(2) - neighbour_px.row(0)).transpose() / step;
  return A->allFinite() && std::abs(A->determinant()) > 1e-3;
}

int searchLevel(const Eigen::Matrix2d& A, int max_level) {
  double D = std::abs(A.determinant());
  int level = 0;
  for (; level < max_level && D > 3.0; ++level) D *= 0.25;
  return level;
}

bool warpedTemplate(const float* tiles, int n_levels, const Eigen::Matrix2d& A, int level, BorderedPatch* P) {
  const Eigen::Matrix2d Ainv = A.inverse();
  const double lr_real = std::nearbyint(0.5 * std::log2(std::abs(Ainv.determinant())) + level);
  const int lr = static_cast<int>(std::fmin(std::fmax(lr_real, 0.0), n_levels - 1.0));  // fmax maps NaN to 0
  const Eigen::Matrix2d M = Ainv * std::exp2(level - lr);  // current-level offsets -> tile-level offsets
  const float* tile = tiles + static_cast<std::ptrdiff_t>(lr) * kTile * kTile;
  bool inside = true;
  for (int i = 0; i < kBorderedPatch; ++i)
    for (int j = 0; j < kBorderedPatch; ++j) {
      const double ox = j - 0.5 * (kBorderedPatch - 1), oy = i - 0.5 * (kBorderedPatch - 1);
      const double x = kTileCentre + M(0, 0) * ox + M(0, 1) * oy;
      const double y = kTileCentre + M(1, 0) * ox + M(1, 1) * oy;
      inside = inside && x >= 0 && y >= 0 && x <= kTile - 1 && y <= kTile - 1;
      (*P)(i, j) = sampleClamped(tile, kTile, kTile, x, y);
    }
  return inside;
}

MapPointFound searchMapPoint(const PyramidView& pyramid, const MapPointQuery& q, const MapSearchSettings& s) {
  MapPointFound out;
  Eigen::Matrix2d A;
  if (!affineWarp(q.neighbour_px, s.warp_step_px, &A)) return out;
  const int level = searchLevel(A, s.top_level);
  const double border = 0.5 * kPatch;
  auto accept = [&](const PatchAlignment& r) {
    return r.converged && r.ncc >= s.min_ncc && r.u.x() >= border && r.u.y() >= border &&
           r.u.x() <= s.image_width - 1 - border && r.u.y() <= s.image_height - 1 - border &&
           (r.u - q.predicted).norm() <= s.max_shift_px;
  };
  BorderedPatch P;
  const bool inside = warpedTemplate(q.tiles, q.n_levels, A, level, &P);
  const PatchTemplate tpl = prepareTemplate(P, s.min_texture);
  if (inside) {
    const PatchAlignment r = alignAtLevel(pyramid, tpl, q.predicted, level, s.iterations);
    if (accept(r)) return {true, r.u};
  }
  if (level >= s.top_level) return out;
  // One level up (a larger basin), then again at the search level from where that converged.
  const bool inside_up = warpedTemplate(q.tiles, q.n_levels, A, level + 1, &P);
  if (!inside_up) return out;
  const PatchAlignment up = alignAtLevel(pyramid, prepareTemplate(P, s.min_texture), q.predicted, level + 1, s.iterations);
  if (!up.converged || !inside) return out;
  const PatchAlignment r = alignAtLevel(pyramid, tpl, up.u, level, s.iterations);
  if (accept(r)) return {true, r.u};
  return out;
}

}  // namespace previo

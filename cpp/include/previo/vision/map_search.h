// The search for one map point in a new image (SVO's reprojection and feature alignment; docs/frontend.md,
// Re-observation): the affine warp A = d px_cur / d px_ref of its reference patch from the projections of
// the reference pixel and two neighbours on the point's fronto-parallel plane (the caller projects them
// with its camera model); the search level, the lowest pyramid level at which the warped patch is
// magnified at most sqrt(3) times (det A <= 3 per level, SVO's rule); the template, the reference patch
// warped by A^-1 into that level from the stored reference tile nearest its footprint; alignment there
// (patch_alignment.h), and where that fails, once more from the result of an alignment one level up when
// that converged. Accepted: converged, zero-mean NCC at least min_ncc, at least half a patch inside the
// image and within max_shift_px of the prediction. A point whose warp is not finite or degenerate, whose
// template leaves its tile, or whose patch has no texture is not found, never an error.
#pragma once
#include <vector>

#include "previo/vision/patch_alignment.h"

namespace previo {

constexpr int kTile = 32;  // side of a stored reference tile per pyramid level [px]

// An image pyramid: level l + 1 halves level l about pixel centres (as cv2.pyrDown).
using PyramidView = std::vector<GreyImageView>;

struct MapSearchSettings {
  int top_level = 2;          // coarsest level searched (the pyramid must hold it)
  double warp_step_px = 4.0;  // of the neighbours of the reference pixel (+x, +y) [level-0 px]
  double min_texture = 4.0;   // patchTexture of the template
  double min_ncc = 0.93;
  double max_shift_px = 6.0;  // from the prediction [level-0 px]
  int image_width = 0, image_height = 0;  // level 0
  int iterations = 10;
};

struct MapPointQuery {
  // n_levels tiles of kTile x kTile, row-major: tile pixel (i, j) of level l at level-l coordinates
  // c_l + (j, i) - (kTile - 1) / 2, c_l the reference pixel at that level.
  const float* tiles = nullptr;
  int n_levels = 0;
  // Rows: the projections [px] of the reference pixel and of its neighbours warp_step_px to the right and
  // below, back-projected to the point's reference depth (NaN when behind the current camera).
  Eigen::Matrix<double, 3, 2> neighbour_px;
  Eigen::Vector2d predicted;  // the point's projection: where the search starts [level-0 px]
};

struct MapPointFound {
  bool found = false;
  Eigen::Vector2d px = Eigen::Vector2d::Zero();  // level-0 pixel where found
};

// The reference pixel and its two neighbours (rows of xn: undistorted normalized coordinates in the
// reference camera) on the plane through X_W parallel to the reference image plane, in the current camera
// frame (rows; the caller projects them). R_ref, c_ref: the reference camera's attitude and centre.
Eigen::Matrix3d patchPlanePoints(const Eigen::Vector3d& X_W, const Eigen::Matrix3d& R_ref, const Eigen::Vector3d& c_ref,
                                 const Eigen::Matrix<double, 3, 2>& xn, const Eigen::Matrix3d& R_cur,
                                 const Eigen::Vector3d& p_cur);

// A from the neighbours' projections; false when a value is not finite or |det A| <= 1e-3.
bool affineWarp(const Eigen::Matrix<double, 3, 2>& neighbour_px, double step, Eigen::Matrix2d* A);

int searchLevel(const Eigen::Matrix2d& A, int max_level);

// Template pixel o (offset at `level`) samples the reference tile at A^-1 (o 2^level) (level-0 pixels),
// read bilinearly from the tile level nearest that footprint. Returns false when a sample falls outside
// the tile (then *P holds clamped samples).
bool warpedTemplate(const float* tiles, int n_levels, const Eigen::Matrix2d& A, int level, BorderedPatch* P);

MapPointFound searchMapPoint(const PyramidView& pyramid, const MapPointQuery& q, const MapSearchSettings& s);

}  // namespace previo

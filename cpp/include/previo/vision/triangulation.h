// Multi-view triangulation of a landmark from normalized observations at known keyframe poses:
// linear (DLT on the stacked cross-product constraints), then Gauss-Newton on the reprojection error.
// Degenerate geometry (too little parallax: a landmark near infinity) and cheirality failures are
// reported, not returned as points.
#pragma once
#include <vector>

#include "previo/vision/projection.h"
#include "previo/vision/robust_loss.h"

namespace previo {

enum class TriangulationStatus { kOk, kTooFewViews, kDegenerate, kBehindCamera };

struct TriangulationOptions {
  double min_parallax_deg = 1.0;  // largest angle between bearing rays below this: degenerate
  double min_depth = 0.05;        // [m] in every camera
  int gauss_newton_iterations = 5;
};

const char* toString(TriangulationStatus s);

// poses[k] and uv[k] for each view. On kOk writes *p_W. If `warm_start` is given, the linear step is
// skipped and Gauss-Newton starts from it.
// The Gauss-Newton steps minimize the robust cost sum rho(|W_k r_k / sigma|^2) (IRLS weights rho'; W_k
// the per-view whitening of graph/problem.h's Observation, identity if W is null), the cost the solver
// evaluates, so a structureless landmark's point is the minimizer of that cost.
TriangulationStatus triangulate(const std::vector<const NavState*>& poses, const std::vector<Vec2>& uv,
                                const CameraExtrinsics& cam, const TriangulationOptions& opt, Vec3* p_W,
                                const Vec3* warm_start = nullptr, const RobustLoss& loss = RobustLoss(),
                                double sigma = 1.0, const std::vector<Mat2>* W = nullptr);

// True if the largest angle between the world bearing rays of the views reaches min_parallax_deg.
bool hasParallax(const std::vector<const NavState*>& poses, const std::vector<Vec2>& uv, const CameraExtrinsics& cam,
                 double min_parallax_deg);

// True if the largest angle subtended at p_W by the camera centres reaches min_parallax_deg (the
// point's own parallax: small for a point near infinity even when the rays are not parallel, e.g. the
// rays of an outlier track). The Schur complement of such a point loses positive semi-definiteness
// to round-off (its information is ~1/depth^2), so it is not used.
bool pointHasParallax(const std::vector<const NavState*>& poses, const CameraExtrinsics& cam, const Vec3& p_W,
                      double min_parallax_deg);

// Gauss-Newton on the reprojection error from *p_W with fixed poses, without the parallax test (the
// re-triangulation of a structureless landmark after a pose update). False if a view ends up behind
// the camera or the normal equations are singular; *p_W is then unspecified.
bool refinePoint(const std::vector<const NavState*>& poses, const std::vector<Vec2>& uv,
                 const CameraExtrinsics& cam, double min_depth, int iterations, Vec3* p_W,
                 const RobustLoss& loss = RobustLoss(), double sigma = 1.0,
                 const std::vector<Mat2>* W = nullptr);

}  // namespace previo

// Motion-only refinement of a camera frame between keyframes (docs/backend.md, "The online estimate"):
// the navigation state of the frame (R, p, v; biases held) from its IMU prediction, with the prediction's
// covariance as a prior, and the frame's observations of landmarks whose points the window has
// triangulated (as SVO and ORB-SLAM track a frame against their map). The points are not re-estimated;
// their uncertainty (a 3x3 covariance per point, when given) joins each observation's noise,
// C_k = sigma^2 W_k^-1 W_k^-T + J_p,k Sigma_p,k J_p,k^T. Minimizes
//   |local(x_pred, x)|^2_P + sum_k rho(|C_k^-1/2 (pi(p_C,k) - uv_k)|^2)
// by Gauss-Newton on the retraction of Forster eq. (15).
#pragma once
#include <map>
#include <utility>
#include <vector>

#include "previo/graph/problem.h"
#include "previo/imu/preintegrated_imu.h"

namespace previo {

struct FrameRefinement {
  KeyframeState x;       // refined (biases as predicted)
  Mat9 covariance;       // of [dphi, dp, dv] at x, points taken as exact
  int used = 0;          // observations of triangulated points in front of the camera
  int inliers = 0;       // of those, whitened residual within the loss threshold
  int iterations = 0;
};

// `prior_covariance` (9x9, [dphi, dp, dv]) must be positive definite; observations of landmarks absent
// from `points` are skipped. Throws std::invalid_argument on a non-positive-definite covariance or a
// whitening list of the wrong length.
FrameRefinement refineFrame(const VisionOptions& vision, const KeyframeState& predicted, const Mat9& prior_covariance,
                            const std::vector<std::pair<int, Vec2>>& observations, const std::vector<Mat2>& whitening,
                            const std::map<int, Vec3>& points, int max_iterations = 5,
                            const std::map<int, Mat3>& point_covariances = {});

// Information on a point p_W from one view, the camera state held: J_p^T W^T W J_p / sigma^2 (zero if the
// point is not in front of the camera).
Mat3 pointInformation(const VisionOptions& vision, const NavState& x, const Vec2& uv, const Mat2& W, const Vec3& p_W);

// The online estimate of a frame after the keyframe x_i whose marginal covariance is P_i (docs/backend.md,
// "The online estimate"): the IMU prediction `pim` from x_i refined against the frame's observations of
// `points` relative to the keyframe and the map (the prior is the IMU noise alone), each point's
// uncertainty from its information (`point_information`, when well determined) joining its observation
// noise; the keyframe's uncertainty carried through the IMU factor's linearization is added to the
// result's covariance afterwards. Throws std::invalid_argument as refineFrame().
FrameRefinement refineAfterKeyframe(const VisionOptions& vision, const KeyframeState& x_i, const Mat15& P_i,
                                    const PreintegratedImu& pim, const std::vector<std::pair<int, Vec2>>& observations,
                                    const std::vector<Mat2>& whitening, const std::map<int, Vec3>& points,
                                    const std::map<int, Mat3>& point_information);

}  // namespace previo

// The vision part of the MAP problem's data: the options of the measurement models, one observation
// (normalized coordinates, optional whitening and depth) and a landmark (its observations, its point and
// whether it takes part). The models that turn them into residuals are in vision/landmark_block.h.
#pragma once
#include <vector>

#include "previo/graph/keyframe_state.h"
#include "previo/vision/projection.h"
#include "previo/vision/robust_loss.h"
#include "previo/vision/triangulation.h"

namespace previo {

// kLandmark: the point is a variable of the step, eliminated by the Schur complement; kStructureless:
// Forster et al. section VI, re-triangulated at the current poses and eliminated by the null-space
// projection of eqs. (45)-(46) (docs/backend.md).
enum class VisionModel { kLandmark, kStructureless };

struct VisionOptions {
  CameraExtrinsics camera;
  double sigma = 1.0 / 460.0;  // std of a normalized coordinate (1 px at f = 460 px)
  RobustLoss loss{LossKind::kCauchy, 3.0};
  VisionModel model = VisionModel::kStructureless;
  TriangulationOptions triangulation;
  double depth_sigma = 0.01;  // std of a measured depth [m] (RGB-D observations, Liu eq. 6)
};

struct Observation {
  int keyframe;
  Vec2 uv;  // undistorted normalized image coordinates
  // Whitening relative to VisionOptions::sigma: the residual r (normalized coordinates) enters as W r / sigma.
  // Identity for isotropic noise in normalized coordinates; for noise that is isotropic in *pixels* of a
  // distorted image, W = diag(fx, fy) / f J_d(uv) with J_d = d distorted / d undistorted (docs/backend.md).
  Mat2 W = Mat2::Identity();
  double depth = 0.0;  // measured depth z_C [m] of an RGB-D observation (Liu eqs. 3-6); 0: none
  bool hasDepth() const { return depth > 0.0; }
};

enum class LandmarkStatus { kActive, kTooFewViews, kDegenerate, kBehindCamera };
const char* toString(LandmarkStatus s);

struct Landmark {
  std::vector<Observation> obs;  // sorted by keyframe, one per keyframe
  Vec3 point = Vec3::Zero();
  bool has_point = false;
  LandmarkStatus status = LandmarkStatus::kTooFewViews;
  bool hasDepth() const {
    for (const Observation& o : obs)
      if (o.hasDepth()) return true;
    return false;
  }
};

// (Re)triangulates the landmark at the given keyframe states (warm start from its point if it has one)
// and sets its status. Returns true if it is active.
bool triangulateLandmark(const VisionOptions& vision, const std::vector<KeyframeState>& states, Landmark* l);

}  // namespace previo

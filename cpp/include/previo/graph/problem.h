// A MAP problem over keyframes: keyframe variables, keyframe factors (IMU, bias, priors), an optional
// dense linear prior from marginalization, and vision tracks (landmark -> observations, vision/landmark.h).
// Each landmark's residuals are those of its measurement model (vision/landmark_block.h: projection,
// RGB-D or structureless); docs/backend.md.
#pragma once
#include <memory>
#include <unordered_map>
#include <vector>

#include "previo/graph/factor.h"
#include "previo/vision/landmark.h"

namespace previo {

// Gaussian factor over several keyframes in information form, quadratic in the tangent spaces at its
// linearization points: with d = [local(x0_k, x_k)]_k, cost = 1/2 d^T H d + b^T d (the prior left by
// marginalization: H and b are the Schur complement's Hessian and gradient; H is positive
// semi-definite with b in its range).
struct LinearPrior {
  std::vector<int> keys;
  std::vector<KeyframeState> linearization;
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
};

class Problem {
 public:
  explicit Problem(const VisionOptions& vision = VisionOptions());

  int addKeyframe(const KeyframeState& initial);
  // Throws std::invalid_argument if a key is out of range.
  void addFactor(std::shared_ptr<KeyframeFactor> f);
  // Throws std::invalid_argument on an unknown keyframe, non-finite uv, or a second observation of
  // the same landmark in the same keyframe, or a whitening W that is not finite and invertible.
  void addObservation(int landmark_id, int keyframe, const Vec2& uv, const Mat2& W = Mat2::Identity());
  // RGB-D observation (u, v, d): adds the depth row r_d = (z_C - d) / depth_sigma to the landmark's
  // residual (vision/rgbd_projection.h). A landmark with a depth is determined by one view. Throws
  // std::invalid_argument as above, on a depth that is not finite and > 0, or with the structureless
  // model (which eliminates the point by the null space of the (u, v) rows only).
  void addObservation(int landmark_id, int keyframe, const Vec2& uv, double depth);
  // Initial point of a landmark (kLandmark model; otherwise a warm start for triangulation).
  void setLandmarkPoint(int landmark_id, const Vec3& p_W);
  void setLinearPrior(const LinearPrior& prior);
  // The same, shared without a copy (problems built one after another over the same prior).
  void setLinearPrior(std::shared_ptr<const LinearPrior> prior);
  void clearLinearPrior() { prior_.reset(); }

  int numKeyframes() const { return static_cast<int>(states_.size()); }
  const KeyframeState& state(int k) const { return states_.at(k); }
  void setState(int k, const KeyframeState& x) { states_.at(k) = x; }
  const std::vector<KeyframeState>& states() const { return states_; }
  std::vector<KeyframeState>& mutableStates() { return states_; }
  const std::vector<std::shared_ptr<KeyframeFactor>>& factors() const { return factors_; }
  const std::unordered_map<int, Landmark>& landmarks() const { return landmarks_; }
  std::unordered_map<int, Landmark>& mutableLandmarks() { return landmarks_; }
  const LinearPrior* linearPrior() const { return prior_.get(); }
  const VisionOptions& vision() const { return vision_; }
  VisionOptions& mutableVision() { return vision_; }

  // (Re)triangulates one landmark at the current poses (warm start from its point if it has one)
  // and sets its status. Returns true if it is active.
  bool triangulateLandmark(Landmark* l) const;

  // Total cost 1/2 sum |r|^2 (robust rho for vision) at the current states and landmark points;
  // landmarks that are not active contribute nothing. +inf if an active observation is behind the
  // camera.
  double cost() const;
  double keyframeFactorCost() const;
  // The landmark's cost by its model (LandmarkBlock::cost) at the current states and its point.
  double visionCost(const Landmark& l) const;
  double priorCost() const;

 private:
  VisionOptions vision_;
  std::vector<KeyframeState> states_;
  std::vector<std::shared_ptr<KeyframeFactor>> factors_;
  std::unordered_map<int, Landmark> landmarks_;
  std::shared_ptr<const LinearPrior> prior_;
};

// Keeps a marginalization's prior positive semi-definite. The Schur complement of a positive
// semi-definite system is positive semi-definite; round-off (an ill-conditioned landmark or keyframe
// block) can leave negative directions, along which the prior's cost would be unbounded below and a
// window would run away. A cheap LDL^T test of H; only when it finds a clearly negative pivot are H's
// negative eigenvalues dropped, with b's components along them.
void projectPositiveSemidefinite(LinearPrior* prior);

// Gauss-Newton Hessian and gradient of a linear prior wrt the right perturbations of its keys at the
// given states (the chart Jacobians of local() applied to H and b); returns its cost there.
double linearizePrior(const LinearPrior& p, const std::vector<KeyframeState>& states, Eigen::MatrixXd* H,
                      Eigen::VectorXd* g);

}  // namespace previo

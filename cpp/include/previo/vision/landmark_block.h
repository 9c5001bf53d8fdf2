// One landmark as the back-end solver sees it (docs/backend.md, "Solver"; cf. Basalt's landmark block):
// a measurement model that decides whether the landmark takes part, linearizes its observations to the
// Gauss-Newton blocks H_pp, H_pl, H_ll and g (whitened, robust-weighted: IRLS with sqrt(rho'(s)), see
// vision/robust_loss.h), evaluates its cost at given states through the same whitened rows, and updates
// its point after a step. The solver (graph/levenberg_marquardt.h) only assembles these blocks: it
// eliminates each landmark by the Schur complement and back-substitutes its part of the step.
// Three models:
//   ProjectionLandmark     the point is a variable; rows W (pi(p_C) - uv) / sigma (vision/projection.h)
//   RgbdLandmark           as projection, plus the depth row (z_C - d) / depth_sigma of each observation
//                          with a depth (Liu eqs. 3-14, vision/rgbd_projection.h)
//   StructurelessLandmark  the point is re-triangulated at every linearization and after every step,
//                          so it is no variable: its Schur complement is the null-space projection of
//                          Forster et al. eqs. (45)-(46)
#pragma once
#include <vector>

#include "previo/vision/landmark.h"

namespace previo {

using Mat63 = Eigen::Matrix<double, 6, 3>;

// The Gauss-Newton blocks of one landmark in arrays of one entry per observation (the landmark's
// observation order), provided by the caller; with the whitened rows r_a, J_pose,a, J_point,a:
struct LandmarkBlocks {
  Mat6* H_pp = nullptr;   // J_pose,a^T J_pose,a: the 6x6 pose block of keyframe a (rotation, position)
  Vec6* g_p = nullptr;    // J_pose,a^T r_a
  Mat63* H_pl = nullptr;  // J_pose,a^T J_point,a
  Mat3 H_ll = Mat3::Zero();  // sum_a J_point,a^T J_point,a
  Vec3 g_l = Vec3::Zero();   // sum_a J_point,a^T r_a
};

class LandmarkBlock {
 public:
  virtual ~LandmarkBlock() = default;

  // The model of landmark l under the options: structureless, RGB-D (l has a depth) or projection.
  // Throws std::invalid_argument if l has a depth and the options ask for the structureless model.
  static const LandmarkBlock& of(const VisionOptions& vision, const Landmark& l);

  // Whether l takes part at these states; (re)initializes its point as the model needs and sets its status.
  virtual bool activate(const VisionOptions& vision, const std::vector<KeyframeState>& states, Landmark* l) const = 0;
  // The blocks at the states and l.point (an active landmark); returns the cost sum 1/2 rho(|r_a|^2).
  virtual double linearize(const VisionOptions& vision, const std::vector<KeyframeState>& states, const Landmark& l,
                           LandmarkBlocks* out) const = 0;
  // The cost at the states with the point p, by the rows of linearize(); +inf if an observation is not
  // in front of the camera by more than the minimum depth.
  virtual double cost(const VisionOptions& vision, const std::vector<KeyframeState>& states, const Landmark& l,
                      const Vec3& p) const = 0;
  // The point after a step to the states `stepped`, given the landmark's part dl of the step (the Schur
  // back-substitution): l.point + dl for a point variable, re-triangulated at `stepped` otherwise (dl
  // unused). False if that fails (the step is then rejected).
  virtual bool backSubstitute(const VisionOptions& vision, const std::vector<KeyframeState>& stepped,
                              const Landmark& l, const Vec3& dl, Vec3* p) const = 0;
  // True if the point is a variable of the step (damped, stepped by dl); false if re-triangulated.
  virtual bool isVariable() const = 0;
};

class ProjectionLandmark : public LandmarkBlock {
 public:
  bool activate(const VisionOptions& vision, const std::vector<KeyframeState>& states, Landmark* l) const override;
  double linearize(const VisionOptions& vision, const std::vector<KeyframeState>& states, const Landmark& l,
                   LandmarkBlocks* out) const override;
  double cost(const VisionOptions& vision, const std::vector<KeyframeState>& states, const Landmark& l,
              const Vec3& p) const override;
  bool backSubstitute(const VisionOptions& vision, const std::vector<KeyframeState>& stepped, const Landmark& l,
                      const Vec3& dl, Vec3* p) const override;
  bool isVariable() const override { return true; }
};

class RgbdLandmark final : public ProjectionLandmark {
 public:
  bool activate(const VisionOptions& vision, const std::vector<KeyframeState>& states, Landmark* l) const override;
  double linearize(const VisionOptions& vision, const std::vector<KeyframeState>& states, const Landmark& l,
                   LandmarkBlocks* out) const override;
  double cost(const VisionOptions& vision, const std::vector<KeyframeState>& states, const Landmark& l,
              const Vec3& p) const override;
};

class StructurelessLandmark final : public ProjectionLandmark {
 public:
  bool activate(const VisionOptions& vision, const std::vector<KeyframeState>& states, Landmark* l) const override;
  bool backSubstitute(const VisionOptions& vision, const std::vector<KeyframeState>& stepped, const Landmark& l,
                      const Vec3& dl, Vec3* p) const override;
  bool isVariable() const override { return false; }
};

}  // namespace previo

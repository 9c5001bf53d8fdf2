// Fixed-lag sliding-window smoother over keyframes (Forster et al. section VI formulation, solved over a
// bounded window instead of by iSAM2). Each update adds a keyframe with the preintegrated IMU since
// the previous one and its feature observations, solves the window with Levenberg-Marquardt, and, when
// the window is full, marginalizes the oldest keyframe by the Schur complement into a dense linear
// prior (graph/problem.h LinearPrior) linearized at the current estimates. Consistency (no first-
// estimate Jacobians; the prior keeps its Jacobian in the tangent space of its linearization point),
// landmark handling at marginalization and the divergence reset: docs/backend.md.
#pragma once
#include <deque>
#include <map>
#include <set>
#include <memory>
#include <utility>
#include <vector>

#include "previo/graph/frame_refinement.h"
#include "previo/graph/levenberg_marquardt.h"
#include "previo/imu/bias_factor.h"
#include "previo/imu/imu_factor.h"

namespace previo {

struct FixedLagOptions {
  int window = 10;  // keyframes in the window (>= 2)
  // No marginalization until the window spans this long [s] (0: from the start): a start whose tilt and
  // accelerometer bias are not yet separated (in motion, from the closed form: docs/martinelli.md
  // section 9) keeps relinearizing its first keyframes while the window grows, then marginalizes down to
  // `window` keyframes in one update. Applies again after a divergence reset.
  double initial_span_s = 0.0;
  SolverOptions solver;
  // At marginalization, the landmarks seen by the oldest keyframe are marginalized with it (all their
  // window observations go into the prior and the track restarts: consistent), or (false) only the
  // oldest keyframe's observations are dropped (less information, tracks stay whole).
  bool marginalize_landmarks = true;
  // Divergence: a solve that fails, or a speed above this [m/s], resets the window.
  double max_speed = 30.0;
  // Prior kept on the latest keyframe after a reset.
  double reset_sigma_rot = 0.01, reset_sigma_pos = 0.01, reset_sigma_vel = 0.5;
  double reset_sigma_acc_bias = 0.1, reset_sigma_gyro_bias = 0.01;
  // Velocity sigma [m/s] of the zero-velocity factor on a keyframe added as stationary (docs/backend.md,
  // "Standstill and motion onset").
  double zero_velocity_sigma = 0.01;
  FixedLagOptions() {
    solver.max_iterations = 8;
    solver.relative_cost_tol = 1e-4;
  }
};

struct KeyframeEstimate {
  int id;
  double t;
  KeyframeState x;
};

struct FixedLagUpdate {
  SolveReport report;
  bool reset = false;            // the window was reset after this update (divergence)
  double marginalize_time_s = 0.0;
};

class FixedLagSmoother {
 public:
  FixedLagSmoother(const VisionOptions& vision, const FixedLagOptions& options = FixedLagOptions());

  // First keyframe, its estimate, the covariance (15x15, tangent order) of the prior on it and its
  // observations (used once later keyframes see the same landmarks). `whitening`: empty, or one W per
  // observation (graph/problem.h, Observation::W).
  void initialize(double t, const KeyframeState& x0, const Mat15& prior_covariance,
                  const std::vector<std::pair<int, Vec2>>& observations = {},
                  const std::vector<Mat2>& whitening = {});
  // Next keyframe: IMU preintegrated since the previous keyframe (any bias linearization point) and its
  // observations (landmark id, undistorted normalized uv). The initial guess is the IMU prediction.
  // `stationary`: the data say the body is at rest at this keyframe: a zero-velocity factor joins it
  // (with the IMU factor from a stationary predecessor, no motion between them).
  // Throws std::logic_error before initialize() and std::invalid_argument on bad input.
  FixedLagUpdate addKeyframe(double t, const PreintegratedImu& pim,
                             const std::vector<std::pair<int, Vec2>>& observations,
                             const std::vector<Mat2>& whitening = {}, bool stationary = false);
  // Takes the zero-velocity factors off the window's keyframes at or after time t (a motion onset
  // detected late: those keyframes were already moving) and re-solves the window; returns how many
  // were released. Factors already marginalized into the prior stay.
  int releaseStationary(double t);
  bool isStationary(int keyframe_id) const { return stationary_.count(keyframe_id) > 0; }

  const KeyframeEstimate& latest() const { return window_.back(); }
  std::vector<KeyframeEstimate> window() const { return {window_.begin(), window_.end()}; }
  // Every keyframe so far: marginalized ones at their estimate when they left the window, the others
  // at the current window estimate.
  std::vector<KeyframeEstimate> history() const;
  // The estimate of each keyframe right after the update that added it (causal).
  const std::vector<KeyframeEstimate>& causalHistory() const { return causal_; }
  // Marginal covariance (15x15) of the latest keyframe in the current window (cached until the window
  // changes). Throws std::runtime_error when the window's information matrix is singular.
  Mat15 latestCovariance();
  // The online estimate of a frame after the latest keyframe (docs/backend.md, "The online estimate"):
  // the IMU prediction `pim` from the latest keyframe refined against the frame's observations of the
  // window's triangulated points (graph/frame_refinement.h), relative to the keyframe and the map; its
  // covariance adds the latest keyframe's marginal carried through the IMU factor's linearization.
  FrameRefinement refineFrame(const PreintegratedImu& pim, const std::vector<std::pair<int, Vec2>>& observations,
                              const std::vector<Mat2>& whitening = {});
  // Points of the window's active landmarks, world frame, at the last solve.
  const std::map<int, Vec3>& points() const { return points_; }
  int numResets() const { return resets_; }

 private:
  struct Edge {  // IMU and bias factors from the previous window keyframe to this one
    std::shared_ptr<ImuFactor> imu;
    std::shared_ptr<BiasRandomWalkFactor> bias;
  };
  Problem buildProblem(bool only_oldest) const;
  // Solves the window from its current estimates; on divergence resets the window to `fallback` (the
  // latest keyframe only) and returns false.
  bool solveWindow(const KeyframeState& fallback, FixedLagUpdate* up);
  void marginalizeOldest();
  void setPrior(LinearPrior prior);
  void resetWindow(const KeyframeState& x);

  VisionOptions vision_;
  FixedLagOptions opt_;
  std::deque<KeyframeEstimate> window_;
  std::deque<Edge> edges_;  // edges_[k] connects window_[k] to window_[k + 1]
  // landmark id -> observations (keyframe id, uv), and its last point
  struct TrackObservation {
    int keyframe_id;
    Vec2 uv;
    Mat2 W;
  };
  void addTrackObservations(int keyframe_id, const std::vector<std::pair<int, Vec2>>& obs,
                            const std::vector<Mat2>& whitening);
  std::map<int, std::vector<TrackObservation>> tracks_;
  std::map<int, Vec3> points_;
  std::set<int> stationary_;  // window keyframe ids with a zero-velocity factor
  // Prior over keyframe ids (keys are ids, not window positions), and the same with its keys as window
  // positions, shared by the problems built until the prior or the window's first keyframe changes
  // (both set by setPrior).
  LinearPrior prior_;
  mutable std::shared_ptr<const LinearPrior> window_prior_;
  std::vector<KeyframeEstimate> done_, causal_;
  int next_id_ = 0;
  int resets_ = 0;
  bool have_latest_cov_ = false;  // latest_cov_ is the latest keyframe's marginal at the current window
  Mat15 latest_cov_;
  bool grown_ = false;  // the initial span is over
};

}  // namespace previo

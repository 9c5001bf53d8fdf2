// Incremental smoothing over the whole run (Forster et al. section VII, by iSAM2; docs/incremental_smoothing.md):
// every keyframe and landmark of the run stays a variable. Each update linearizes the new factors (IMU
// and bias random walk to the previous keyframe, zero velocity at rest, the new observations), hands
// them to the Bayes tree (graph/bayes_tree.h), which re-eliminates only the part that they touch, and
// back-substitutes. Fluid relinearization: a variable whose step exceeds the threshold moves its
// linearization point, and the factors on it are linearized again. Landmark identity is kept for the
// run: an observation of an old landmark id joins its old variable (projection model: a point node and
// one factor per observation) or its factor (structureless model: one factor over all its views,
// replaced as it gains views, the null-space elimination of Forster eqs. (45)-(46)).
// The API mirrors FixedLagSmoother's, so the pipeline runs either.
#pragma once
#include <map>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "previo/graph/bayes_tree.h"
#include "previo/graph/fixed_lag_smoother.h"
#include "previo/graph/frame_refinement.h"
#include "previo/graph/problem.h"

namespace previo {

struct IncrementalOptions {
  // Fluid relinearization: a keyframe or point whose step exceeds this in any tangent component (rad, m,
  // m/s, bias units) is relinearized at its estimate.
  double relinearize_threshold = 0.05;
  // An older point (first seen before the cache horizon below) that the new keyframe sees again is
  // relinearized when its step exceeds this [m]: its factors on old views are replaced with it, which
  // re-eliminates those views' cliques, so only a larger step is worth it.
  double reobserved_relinearize_threshold = 0.1;
  // Partial back-substitution: below the re-eliminated cliques, a clique is solved again only when a
  // separator variable's step changed by more than this (0: the whole tree every update).
  double wildfire_threshold = 1e-3;
  // Relinearize-eliminate-solve passes per update (each pass after the first only when a variable
  // crossed the threshold).
  int passes = 1;
  // Velocity sigma [m/s] of the zero-velocity factor on a keyframe added as stationary.
  double zero_velocity_sigma = 0.01;
  // Memory: cliques that no update eliminated in this many keyframes' updates keep no cached separator
  // information (BayesTree::setCacheHorizon), and the updates relinearize only the variables of this
  // many latest keyframes, the points first seen there and the points the new keyframe sees again
  // (converge() relinearizes the whole run); 0 keeps everything and relinearizes everything.
  int cached_keyframes = 100;
  // Keyframes whose factors' cost the update reports (IncrementalUpdate.report.final_cost; 0: none,
  // the cost is then 0). The pipeline's consistency monitor asks for its window.
  int report_keyframes = 0;
};

struct IncrementalUpdate {
  // As FixedLagUpdate's: status converged, final_cost the cost of the factors of the last
  // IncrementalOptions.report_keyframes keyframes at the new estimate (the consistency monitor's window),
  // time_s as below. A full smoother is never reset.
  SolveReport report;
  bool reset = false;
  EliminationStats elimination;  // summed over the passes
  int relinearized = 0;          // keyframes and points whose linearization point moved
  int solved = 0;                // nodes back-substituted
  int passes = 0;
  double time_s = 0.0;
};

class IncrementalSmoother {
 public:
  IncrementalSmoother(const VisionOptions& vision, const IncrementalOptions& options = IncrementalOptions());

  // As FixedLagSmoother::initialize / addKeyframe / releaseStationary (same arguments, same checks).
  void initialize(double t, const KeyframeState& x0, const Mat15& prior_covariance,
                  const std::vector<std::pair<int, Vec2>>& observations = {}, const std::vector<Mat2>& whitening = {});
  IncrementalUpdate addKeyframe(double t, const PreintegratedImu& pim,
                                const std::vector<std::pair<int, Vec2>>& observations,
                                const std::vector<Mat2>& whitening = {}, bool stationary = false);
  int releaseStationary(double t);
  bool isStationary(int keyframe_id) const { return zero_velocity_.count(keyframe_id) > 0; }

  // Relinearizes every variable whose step exceeds `tol` and re-solves the whole tree, until none does
  // or after max_passes; returns the passes made. Converged, the estimate is the batch solution of the
  // same graph.
  int converge(int max_passes = 20, double tol = 1e-10);

  int numKeyframes() const { return static_cast<int>(theta_.size()); }
  KeyframeEstimate latest() const { return estimateOf(numKeyframes() - 1); }
  // Every keyframe at the current estimate (the smoothed trajectory).
  std::vector<KeyframeEstimate> history() const;
  const std::vector<KeyframeEstimate>& causalHistory() const { return causal_; }
  // Marginal covariance (15x15) of the latest keyframe, read off the root of the tree (at the current
  // linearization points).
  Mat15 latestCovariance() const;
  // The online estimate of a frame after the latest keyframe (graph/frame_refinement.h refineAfterKeyframe),
  // against the points of the landmarks the latest keyframe sees.
  FrameRefinement refineFrame(const PreintegratedImu& pim, const std::vector<std::pair<int, Vec2>>& observations,
                              const std::vector<Mat2>& whitening = {});
  // Points of the active landmarks seen by the latest keyframe, world frame.
  const std::map<int, Vec3>& points() const;  // computed on first use after an update
  int numResets() const { return 0; }  // the full smoother never resets (API parity with the fixed-lag one)

  // The same graph as a batch Problem at the current estimates (for the batch solver and its marginals):
  // the keyframe factors and the landmarks that take part (inactive ones are left out).
  Problem problem() const;
  int numLandmarks() const { return static_cast<int>(tracks_.size()); }
  const BayesTree& tree() const { return tree_; }

 private:
  struct Track {
    Landmark l;
    int factor = -1;      // structureless: its factor's handle
    int point = -1;       // projection: its point node
    int hold = -1;        // projection: the prior holding the point while it fails the activity rule
    Vec3 theta = Vec3::Zero();  // projection: the point's linearization point
    std::vector<int> obs_factors;  // projection: one handle per observation (-1 before the point exists)
  };
  struct KfFactor {
    std::shared_ptr<KeyframeFactor> f;
    int handle;
  };

  KeyframeEstimate estimateOf(int k) const;
  KeyframeState estimate(int k) const;
  void addKeyframeNodes(double t, const KeyframeState& x);
  int addKfFactor(std::shared_ptr<KeyframeFactor> f);
  HessianFactor linearize(const KeyframeFactor& f) const;
  void addObservations(int k, const std::vector<std::pair<int, Vec2>>& obs, const std::vector<Mat2>& whitening);
  // Relinearizes a landmark's vision factors at the current linearization points (structureless: all
  // views; projection: the views in `keyframes`, all if empty).
  void relinearizeLandmark(int id, Track& tr, const std::set<int>* keyframes = nullptr);
  bool observationFactor(const Track& tr, std::size_t a, HessianFactor* f) const;
  // Moves the linearization point of every variable whose step exceeds tol (of the cached keyframes,
  // the points first seen there and the points of `seen_now`, or of the whole run); relinearizes their
  // factors.
  int relinearize(double tol, bool whole_run, const std::vector<std::pair<int, Vec2>>* seen_now = nullptr);
  void eliminateAndSolve(double wildfire, IncrementalUpdate* up);
  bool pointAtEstimates(const Track& tr, Vec3* p) const;
  // Cost at the current estimates of the keyframe factors within the last `keyframes` keyframes and of
  // their observations (robust loss).
  double recentCost(int keyframes) const;

  VisionOptions vision_;
  IncrementalOptions opt_;
  BayesTree tree_;
  std::vector<double> t_;
  std::vector<KeyframeState> theta_;  // linearization points
  std::vector<int> pose_node_, motion_node_;
  std::vector<KfFactor> kf_factors_;
  std::vector<std::vector<int>> kf_factors_of_;  // per keyframe: indices into kf_factors_
  std::map<int, Track> tracks_;
  std::vector<std::vector<int>> landmarks_of_;  // per keyframe: landmark ids it observes
  std::map<int, int> point_track_;              // point node -> landmark id
  std::map<int, int> zero_velocity_;            // keyframe -> index into kf_factors_
  std::vector<KeyframeEstimate> causal_;
  mutable std::map<int, Vec3> points_;
  mutable bool points_valid_ = false;
};

}  // namespace previo

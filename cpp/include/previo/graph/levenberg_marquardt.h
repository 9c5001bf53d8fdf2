// Levenberg-Marquardt (or Gauss-Newton) on the manifold for a Problem: lift-solve-retract (Forster et
// al. section II-C) on the keyframe tangent spaces, landmarks eliminated per landmark by the Schur
// complement (kLandmark) or by the null-space projection after re-triangulation (kStructureless),
// reduced keyframe system solved by graph/block_system.h; on its sparse path long tracks stay point
// variables of the factorization instead (the same step, schur_max_views). Damping: H + lambda D with
// Nielsen's update from the gain ratio. Stopping rules and the report: below.
#pragma once
#include <string>
#include <vector>

#include "previo/graph/problem.h"

namespace previo {

struct SolverOptions {
  int max_iterations = 50;
  bool gauss_newton = false;        // undamped steps, always accepted
  double initial_lambda = 1e-4;     // damping H + lambda D (D below)
  bool diagonal_damping = false;    // D = diag(H) (Marquardt) instead of D = I (Levenberg, gtsam's default):
                                    // diag(H) is dominated by the stiff IMU position rows, which damps the
                                    // soft drift modes of a keyframe chain ~1e8x more than the rest
  double max_lambda = 1e12;         // no acceptable step below this: stop (kNoDecrease)
  double relative_cost_tol = 1e-5;  // stop when (F - F_new) < tol * F on an accepted step (gtsam LM default),
                                    // or when a rejected step's predicted decrease is below tol * F
  double step_tol = 1e-9;           // stop when max |delta| < tol
  double min_diagonal = 1e-6;       // floor of the damping diagonal
  int dense_max_dim = 450;          // reduced systems up to this size solved densely
  int schur_max_views = 30;         // larger systems: landmarks seen more often stay 3-dim variables of the
                                    // sparse factorization instead of being eliminated first (the same
                                    // step with fewer operations, docs/backend.md)
};

enum class SolveStatus { kConverged, kMaxIterations, kNoDecrease, kFailed };
const char* toString(SolveStatus s);

struct SolveReport {
  SolveStatus status = SolveStatus::kFailed;
  int iterations = 0;           // accepted + rejected steps
  int linearizations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double time_s = 0.0;
  int active_landmarks = 0;     // at the last linearization
  int inactive_landmarks = 0;   // degenerate, behind the camera or too few views
  std::string message;
};

SolveReport solve(Problem& problem, const SolverOptions& options = SolverOptions());

// Gauss-Newton system of the problem at its current values with the landmarks eliminated:
// H (15n x 15n, dense) and gradient g = J^T r over the keyframes; returns the cost. Structureless
// landmarks are re-triangulated first. Used for marginalization.
double linearizeDense(Problem& problem, Eigen::MatrixXd* H, Eigen::VectorXd* g);

// Marginal covariance (15k x 15k, keyframe tangent order) of the given keyframes at the current values
// (the landmarks marginalized out). Throws std::runtime_error if the information is singular.
Eigen::MatrixXd marginalCovariance(Problem& problem, const std::vector<int>& keyframes,
                                   const SolverOptions& options = SolverOptions());

}  // namespace previo

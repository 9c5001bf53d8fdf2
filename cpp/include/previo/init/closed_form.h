// Martinelli's closed-form visual-inertial initialization (IROS 2013, section IV): gravity G, velocity V
// and the feature positions F^i in the body frame at t_1 from n_i bearing frames and the IMU, as every
// admissible stationary point of min |Xi X - S|^2 s.t. |G| = g (eqs. 16-17). Optional accelerometer-bias
// columns; optional gyro-bias refinement by Gauss-Newton on the same residual over (G on the sphere,
// V, b_a, depths, b_g) with the preintegration's first-order bias model (docs/martinelli.md).
#pragma once
#include <vector>

#include <Eigen/Core>

#include "previo/init/init_window.h"
#include "previo/init/resolvability.h"

namespace previo {

struct ClosedFormOptions {
  double gravity = 9.81;
  bool estimate_acc_bias = false;
  bool refine_gyro_bias = false;
  int max_iterations = 20;          // Gauss-Newton iterations of the gyro-bias refinement
  double null_tolerance = 1e-9;     // relative singular-value threshold of the resolvability analysis
};

struct ClosedFormSolution {
  Vec3 G = Vec3::Zero();             // gravity in the body frame at t_1, |G| = g
  Vec3 V = Vec3::Zero();             // velocity in the body frame at t_1
  Vec3 bias_acc = Vec3::Zero();      // estimated, or the window's linearization point
  Vec3 bias_gyro = Vec3::Zero();     // refined, or the window's linearization point
  std::vector<Vec3> features;        // F^i: feature positions in the body frame at t_1
  Eigen::MatrixXd depths;            // n_i x N_f, lambda_j^i along mu_j^i (camera-frame distances)
  Eigen::VectorXd X;                 // the unknown vector of eq. (16)
  double cost = 0.0;                 // |Xi X - S|^2 [m^2]
  double multiplier = 0.0;           // Lagrange multiplier nu
  bool local_minimum = false;        // second-order condition on the sphere |G| = g
  bool positive_depths = false;      // every lambda_j^i > 0 (features in front of the camera)
};

struct ClosedFormResult {
  Resolvability resolvability;
  // Admissible solutions (local minima of the constrained problem), best first: positive depths before
  // negative ones, then by cost. Noise-free data in a "two solutions" case gives two with cost ~ 0.
  std::vector<ClosedFormSolution> solutions;
  std::vector<ClosedFormSolution> stationary_points;  // every stationary point, by cost
};

// Throws std::invalid_argument when the input is malformed (validateWindow), when n_i < 3, or when the
// resolvability analysis says the problem has infinitely many solutions (the message is its reason).
ClosedFormResult solveClosedForm(const InitWindow& window, const CameraExtrinsics& cam,
                                 const ClosedFormOptions& options = {});

}  // namespace previo

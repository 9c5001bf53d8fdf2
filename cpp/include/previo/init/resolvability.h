// Number of solutions of the Vi-SfM problem from the null space of Xi (Martinelli Theorem 3):
// unique iff N(Xi) = {0}; two iff dim N(Xi) = 1 and |Pi n| != 0 for n in N(Xi); infinite otherwise.
#pragma once
#include <string>

#include <Eigen/Core>

#include "previo/init/xi_system.h"

namespace previo {

enum class SolutionCount { Unique, Two, Infinite };

struct Resolvability {
  int nullity = 0;                    // dim N(Xi), singular values <= rel_tol * sigma_max (plus missing rows)
  SolutionCount count = SolutionCount::Infinite;
  std::string reason;                 // which condition decided the case
  Eigen::VectorXd singular_values;    // descending
  Eigen::MatrixXd null_space;         // orthonormal basis, columns
  double gravity_component = 0.0;     // |Pi n| of the unit null vector when nullity == 1
};

Resolvability analyzeResolvability(const XiSystem& system, double rel_tol = 1e-9);

// The same decision from the reduced normal equations (large windows): dim N(Xi) = (features without
// parallax) + dim N(N); singular_values are those of the reduced system (sqrt of the eigenvalues of N),
// null_space its null vectors in y = [G, V, (b_a)], gravity_component the G part of the unit null vector in y.
// The threshold is max(rel_tol, 1e-7): the normal equations square the condition number.
Resolvability analyzeReducedResolvability(const ReducedXi& reduced, double rel_tol = 1e-9);

}  // namespace previo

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

}  // namespace previo

// Central differences on manifolds for the Jacobian tests: J(:, k) = (f(x [+] h e_k) [-] f(x [+] -h e_k)) / 2h.
#pragma once
#include <Eigen/Core>
#include <functional>

namespace previo::testing {

// f maps a tangent perturbation d (size N) of the input to a residual-like vector (size M) already
// expressed in the output's local coordinates around f(0).
template <int M, int N>
Eigen::Matrix<double, M, N> numericalJacobian(
    const std::function<Eigen::Matrix<double, M, 1>(const Eigen::Matrix<double, N, 1>&)>& f,
    double h = 1e-6) {
  Eigen::Matrix<double, M, N> J;
  for (int k = 0; k < N; ++k) {
    Eigen::Matrix<double, N, 1> d = Eigen::Matrix<double, N, 1>::Zero();
    d(k) = h;
    J.col(k) = (f(d) - f(-d)) / (2.0 * h);
  }
  return J;
}

}  // namespace previo::testing

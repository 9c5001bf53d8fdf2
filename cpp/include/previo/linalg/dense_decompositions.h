// Eigen's dense decompositions that cost the most to compile (5-40 s each with GCC), each compiled once
// in its own translation unit under cpp/src/linalg/ and called through these functions, so that no
// caller instantiates them again and the build spreads over the cores (docs/measurements/build.md).
// Each runs exactly the Eigen decomposition named, on the same matrix types as before.
#pragma once
#include <complex>
#include <memory>

#include <Eigen/Core>

#include "previo/geometry/types.h"

namespace previo::linalg {

// Eigen::SelfAdjointEigenSolver<MatrixXd>: eigenvalues ascending, eigenvectors as columns.
struct SymmetricEigen {
  Eigen::VectorXd values;
  Eigen::MatrixXd vectors;
};
SymmetricEigen symmetricEigen(const Eigen::MatrixXd& A);

// Eigen::BDCSVD<MatrixXd> with ComputeFullV: singular values (descending) and V.
struct SingularValuesAndV {
  Eigen::VectorXd values;
  Eigen::MatrixXd V;
};
SingularValuesAndV singularValuesAndV(const Eigen::MatrixXd& A);

// Eigen::EigenSolver<Matrix<double, 6, 6>> without eigenvectors: the eigenvalues of B.
Eigen::Matrix<std::complex<double>, 6, 1> eigenvalues6(const Mat6& B);

// Eigen::CompleteOrthogonalDecomposition<MatrixXd> of A with the given rank threshold: minimum-norm
// least-squares solutions A^+ B.
class MinimumNormSolver {
 public:
  MinimumNormSolver(const Eigen::MatrixXd& A, double threshold);
  ~MinimumNormSolver();
  MinimumNormSolver(MinimumNormSolver&&) noexcept;
  MinimumNormSolver& operator=(MinimumNormSolver&&) noexcept;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace previo::linalg

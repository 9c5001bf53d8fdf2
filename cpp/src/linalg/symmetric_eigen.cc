#include <Eigen/Eigenvalues>

#include "previo/linalg/dense_decompositions.h"

namespace previo::linalg {

SymmetricEigen symmetricEigen(const Eigen::MatrixXd& A) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
  return {es.eigenvalues(), es.eigenvectors()};
}

}  // namespace previo::linalg

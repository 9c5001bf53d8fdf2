#include <Eigen/Eigenvalues>

#include "previo/linalg/dense_decompositions.h"

namespace previo::linalg {

Eigen::Matrix<std::complex<double>, 6, 1> eigenvalues6(const Mat6& B) {
  return Eigen::EigenSolver<Mat6>(B, false).eigenvalues();
}

}  // namespace previo::linalg

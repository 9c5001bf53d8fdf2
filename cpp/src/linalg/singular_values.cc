#include <Eigen/SVD>

#include "previo/linalg/dense_decompositions.h"

namespace previo::linalg {

SingularValuesAndV singularValuesAndV(const Eigen::MatrixXd& A) {
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  return {svd.singularValues(), svd.matrixV()};
}

}  // namespace previo::linalg

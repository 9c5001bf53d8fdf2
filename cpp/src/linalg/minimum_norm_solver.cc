#include <Eigen/QR>

#include "previo/linalg/dense_decompositions.h"

namespace previo::linalg {

struct MinimumNormSolver::Impl {
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
};

MinimumNormSolver::MinimumNormSolver(const Eigen::MatrixXd& A, double threshold) : impl_(std::make_unique<Impl>()) {
  impl_->cod.setThreshold(threshold);
  impl_->cod.compute(A);
}
MinimumNormSolver::~MinimumNormSolver() = default;
MinimumNormSolver::MinimumNormSolver(MinimumNormSolver&&) noexcept = default;
MinimumNormSolver& MinimumNormSolver::operator=(MinimumNormSolver&&) noexcept = default;

Eigen::MatrixXd MinimumNormSolver::solve(const Eigen::MatrixXd& B) const { return impl_->cod.solve(B); }
Eigen::VectorXd MinimumNormSolver::solve(const Eigen::VectorXd& b) const { return impl_->cod.solve(b); }

}  // namespace previo::linalg

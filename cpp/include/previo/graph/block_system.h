// Symmetric block-sparse normal equations over keyframes (15x15 blocks, upper block triangle stored),
// with a fixed pattern per solve. Solved by dense Cholesky (LLT) for small windows and otherwise by a
// supernodal Cholesky over 6 (pose) and 9 (velocity, biases) dimensional nodes (BlockCholesky, AMD
// ordering and symbolic analysis once per pattern).
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <memory>
#include <unordered_map>
#include <utility>
#include <vector>

#include "previo/graph/block_cholesky.h"
#include "previo/graph/keyframe_state.h"

namespace previo {

class BlockSystem {
 public:
  // n keyframes; pairs (i, j) of blocks that may be non-zero (any order, duplicates allowed; the
  // diagonal is always included); pose_pairs: blocks that are non-zero only in their top-left 6x6 pose
  // part (vision co-visibility), which the sparse factorization then stores alone.
  // dense_max_dim: largest 15 n solved densely.
  BlockSystem(int n, const std::vector<std::pair<int, int>>& pairs, int dense_max_dim = 450,
              const std::vector<std::pair<int, int>>& pose_pairs = {});

  int numKeyframes() const { return n_; }
  int dim() const { return 15 * n_; }
  // Index of block (i, j), i <= j; -1 if not in the pattern.
  int index(int i, int j) const;
  Mat15& block(int idx) { return blocks_[idx]; }
  const Mat15& block(int idx) const { return blocks_[idx]; }
  // Adds M to H_ij (and so M^T to H_ji); i and j in any order.
  void add(int i, int j, const Mat15& M);
  void setZero();
  std::vector<Mat15>& blocks() { return blocks_; }
  const std::vector<Mat15>& blocks() const { return blocks_; }
  Eigen::VectorXd diagonal() const;

  // Solves (H + diag(damping)) x = rhs. Returns false if the matrix is not positive definite.
  bool solve(const Eigen::VectorXd& damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* x);
  // Columns of H^{-1} for the given keyframes (15 each), i.e. marginal covariance blocks when H is the
  // information matrix. Returns false if H is not positive definite.
  bool inverseColumns(const std::vector<int>& keyframes, Eigen::MatrixXd* cols);
  Eigen::MatrixXd dense() const;
  void fillDense(Eigen::MatrixXd* H) const;

 private:
  bool factorize(const Eigen::VectorXd& damping);
  Eigen::MatrixXd solveFactored(const Eigen::MatrixXd& rhs) const;

  int n_;
  int dense_max_dim_;
  std::vector<Mat15> blocks_;
  std::vector<std::pair<int, int>> block_ij_;
  std::unordered_map<long long, int> lookup_;
  // Sparse path: nodes 2k (pose, 6) and 2k + 1 (velocity and biases, 9) of keyframe k.
  std::vector<char> pose_only_;  // block stored as its 6x6 pose part in the factorization
  std::vector<int> slot_;        // per block: slots of its node blocks [pose-pose, pose-rest, rest-pose, rest-rest]
  std::unique_ptr<BlockCholesky> chol_;
  // Dense path.
  Eigen::MatrixXd dense_;
  std::unique_ptr<Eigen::LLT<Eigen::MatrixXd>> llt_;
};

}  // namespace previo

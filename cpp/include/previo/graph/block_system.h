// Symmetric block-sparse normal equations over keyframes (15x15 blocks, upper block triangle stored),
// with a fixed pattern per solve. Solved by dense Cholesky (LLT) for small windows and otherwise by a
// supernodal Cholesky over 6 (pose) and 9 (velocity, biases) dimensional nodes (BlockCholesky, AMD
// ordering and symbolic analysis once per pattern). The sparse path can also carry 3-dim point
// variables coupled to the poses that observe them (long feature tracks: eliminating such a point first
// would fill its whole co-visibility clique; kept, it is 3 dimensions in the fronts instead of 6 per
// pose, docs/backend.md).
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <memory>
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
  // dense_max_dim: largest 15 n solved densely. points: per point variable, the keyframes observing it
  // (one entry per observation); only on the sparse path (std::invalid_argument otherwise).
  BlockSystem(int n, const std::vector<std::pair<int, int>>& pairs, int dense_max_dim = 450,
              const std::vector<std::pair<int, int>>& pose_pairs = {},
              const std::vector<std::vector<int>>& points = {});
  // Whether n keyframes are solved densely under dense_max_dim.
  static bool isDense(int n, int dense_max_dim) { return 15 * n <= dense_max_dim; }

  // Per point variable of one solve: its (damped) information block, its right-hand side and the
  // couplings H_(pose k, point) (6x3) of its observations in the constructor's order.
  struct Point {
    Mat3 H;
    Vec3 rhs;
    const Eigen::Matrix<double, 6, 3>* H_pose_point;
  };

  // Block values: full 15x15 blocks (diagonal, IMU, prior) and pose-only blocks as their 6x6 part.
  struct Values {
    std::vector<Mat15> full;
    std::vector<Mat6> pose;
  };
  using PoseBlock = Eigen::Map<Mat6, 0, Eigen::OuterStride<>>;

  int numKeyframes() const { return n_; }
  int numBlocks() const { return static_cast<int>(where_.size()); }
  int dim() const { return 15 * n_; }  // keyframe dimensions (point variables not included)
  int numPoints() const { return point_slot0_.empty() ? 0 : static_cast<int>(point_slot0_.size()) - 1; }
  // Index of block (i, j), i <= j; -1 if not in the pattern.
  int index(int i, int j) const;
  bool poseOnly(int idx) const { return where_[idx] < 0; }
  // A full block (throws std::logic_error for a pose-only one).
  Mat15& block(int idx);
  const Mat15& block(int idx) const { return const_cast<BlockSystem*>(this)->block(idx); }
  // The top-left 6x6 (pose) part of any block.
  PoseBlock pose(int idx) {
    const int w = where_[idx];
    return w >= 0 ? PoseBlock(v_.full[w].data(), 6, 6, Eigen::OuterStride<>(15))
                  : PoseBlock(v_.pose[-1 - w].data(), 6, 6, Eigen::OuterStride<>(6));
  }
  // Adds M to H_ij (and so M^T to H_ji); i and j in any order. Of a pose-only block only the 6x6 part
  // is kept.
  void add(int i, int j, const Mat15& M);
  void setZero();
  Values& values() { return v_; }
  const Values& values() const { return v_; }
  Eigen::VectorXd diagonal() const;

  // Solves (H + P + diag(damping)) x = rhs, where P adds pose_addend[idx] (symmetric for a diagonal
  // block) to the pose part of block idx (none if empty): a Schur complement that changes per solve
  // while H is kept. With point variables, `points` (one per point) joins the system and their steps
  // go to *dpoints. Returns false if the matrix is not positive definite.
  bool solve(const Eigen::VectorXd& damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* x,
             const std::vector<Mat6>& pose_addend = {}, const std::vector<Point>& points = {},
             std::vector<Vec3>* dpoints = nullptr);
  // Columns of H^{-1} for the given keyframes (15 each), i.e. marginal covariance blocks when H is the
  // information matrix (a system without point variables). Returns false if H is not positive definite.
  bool inverseColumns(const std::vector<int>& keyframes, Eigen::MatrixXd* cols);
  // The marginal covariance block (15k x 15k, symmetric) of the given keyframes: the rows of
  // inverseColumns, or, on the dense path for the last k keyframes in order, from the trailing block
  // of the Cholesky factor alone (no solves over the whole system). False if H is not positive definite.
  bool marginal(const std::vector<int>& keyframes, Eigen::MatrixXd* C);
  Eigen::MatrixXd dense() const;
  void fillDense(Eigen::MatrixXd* H) const;

 private:
  bool factorize(const Eigen::VectorXd& damping, const std::vector<Mat6>& pose_addend,
                 const std::vector<Point>& points);
  Eigen::MatrixXd solveFactored(const Eigen::MatrixXd& rhs) const;

  int n_;
  int dense_max_dim_;
  Values v_;
  std::vector<int> where_;  // per block: index in v_.full (>= 0) or -1 - index in v_.pose
  std::vector<std::pair<int, int>> block_ij_;
  std::vector<int> col_start_, rows_;  // blocks by column j: rows i of blocks col_start_[j] .. col_start_[j + 1] - 1
  // Sparse path: nodes 2k (pose, 6) and 2k + 1 (velocity and biases, 9) of keyframe k.
  std::vector<int> slot_;        // per block: slots of its node blocks [pose-pose, pose-rest, rest-pose, rest-rest]
  // Point variables: nodes 2n + p; per point its diagonal slot, then per observation its coupling slot.
  std::vector<int> point_slot0_;  // per point: first entry in point_slots_; one more at the end
  std::vector<int> point_slots_;
  std::unique_ptr<BlockCholesky> chol_;
  // Dense path: the assembled matrix, its lower triangle overwritten by the Cholesky factor.
  Eigen::MatrixXd dense_;
};

}  // namespace previo

// Supernodal sparse Cholesky H = L L^T over small dense blocks ("nodes", e.g. the 6 pose and 9
// velocity/bias dimensions of a keyframe). The symbolic structure (ordering, elimination tree, column
// structures, relaxed supernodes, scatter maps) is computed once per pattern; each factorization
// then works in preallocated dense column panels: per supernode a dense Cholesky of its diagonal
// block, a triangular solve of the panel below it and one dense rank update L_B L_B^T, scattered
// into the panels of its ancestors (right-looking supernodal Cholesky, e.g. Davis, "Direct Methods
// for Sparse Linear Systems", ch. 4 and 9).
#pragma once
#include <Eigen/Core>
#include <stdexcept>
#include <utility>
#include <vector>

namespace previo {

class BlockCholesky {
 public:
  enum class Ordering { kNatural, kAmd };
  // sizes: dimension of each node (scalar ordering: nodes in order, each contiguous); pattern: node
  // pairs (a, b), a != b, that may be non-zero (any order, duplicates allowed).
  BlockCholesky(const std::vector<int>& sizes, const std::vector<std::pair<int, int>>& pattern,
                Ordering ordering = Ordering::kAmd);

  int dim() const { return dim_; }
  int numNodes() const { return static_cast<int>(size_.size()); }
  // Handle of the node block H_ab (a == b allowed) for add(); throws if (a, b) is not in the pattern.
  int slot(int a, int b) const;
  void setZero();
  // H_ab += M for the slot of (a, b) (M is size(a) x size(b); for a == b only its upper triangle is
  // read, as the symmetric matrix it defines).
  template <typename Derived>
  void add(int slot, const Eigen::MatrixBase<Derived>& M) {
    const Slot& s = slots_.at(slot);
    if (M.rows() != s.rows || M.cols() != s.cols) throw std::invalid_argument("BlockCholesky::add: block size does not match the nodes");
    double* p = val_.data() + s.offset;
    constexpr int R = Derived::RowsAtCompileTime, C = Derived::ColsAtCompileTime;
    if (s.transposed || s.diagonal) {
      Eigen::Map<Eigen::Matrix<double, C, R>, 0, Eigen::OuterStride<>> B(p, M.cols(), M.rows(), Eigen::OuterStride<>(s.ld));
      if (s.diagonal)
        B.template triangularView<Eigen::Lower>() += M.transpose();  // lower triangle from M's upper one
      else
        B += M.transpose();
    } else {
      Eigen::Map<Eigen::Matrix<double, R, C>, 0, Eigen::OuterStride<>> B(p, M.rows(), M.cols(), Eigen::OuterStride<>(s.ld));
      B += M;
    }
  }
  // Adds d to the diagonal of H (scalar ordering).
  void addDiagonal(const Eigen::VectorXd& d);

  // Factorizes the values added since setZero(); false if the matrix is not positive definite.
  bool factorize();
  // X <- H^{-1} X (rows in the scalar ordering), after a successful factorize().
  void solveInPlace(Eigen::Ref<Eigen::MatrixXd> X) const;
  // Multiply-adds of one factorization (from the symbolic structure, explicit zeros included), and the
  // number of supernodes, for benchmarks and tests.
  double flops() const { return flops_; }
  int numSupernodes() const { return static_cast<int>(sn_.size()); }

 private:
  struct Supernode {
    int first = 0, last = 0;  // nodes [first, last] in elimination order
    int width = 0, rows = 0;  // scalar columns, scalar rows of the panel (diagonal block included)
    long long val0 = 0;       // first value of the column-major panel (leading dimension rows)
    int row0 = 0;             // first entry of its below-diagonal rows in row_nodes_
    int nrow_nodes = 0;
  };
  // Per node row of a supernode's below-diagonal part, with its scalar offset in that part.
  struct RowNode {
    int node, offset;
  };
  struct Slot {
    long long offset;  // first value of the block in the panel of the earlier node
    int ld;
    int rows, cols;   // size(a) x size(b)
    bool transposed;  // the stored block is (b, a)
    bool diagonal;
  };

  std::vector<int> size_, perm_, iperm_;  // perm_[new] = old node, iperm_[old] = new
  std::vector<int> start_;                // scalar offset of each node (old numbering)
  std::vector<int> snode_of_;             // supernode of each node (new numbering)
  std::vector<int> col_off_;              // scalar column offset of each node inside its supernode
  int dim_ = 0;
  std::vector<Supernode> sn_;
  std::vector<RowNode> row_nodes_;
  // Scatter map of the rank update of supernode s: for each of its below-diagonal row nodes c (a
  // column of the target supernode t = snode_of_(c)), the rows below c as runs that are contiguous
  // both in the update and in t's panel.
  struct Run {
    int src, dst, len;  // first row in the update, first row in t's panel, rows
  };
  std::vector<long long> map0_;  // per below-diagonal row node (in row_nodes_ order): first run; one more at the end
  std::vector<Run> runs_;
  std::vector<int> scalar_rows_;  // per supernode: scalar indices (new order) of its below-diagonal rows
  std::vector<int> new_start_;    // scalar offset of each node in the new order
  std::vector<long long> srow0_;  // per supernode: first entry in scalar_rows_
  std::vector<Slot> slots_;
  std::vector<std::pair<long long, int>> slot_keys_;  // (a * n + b, slot), sorted
  std::vector<double> val_;
  Eigen::MatrixXd update_;  // dense rank-update scratch
  double flops_ = 0.0;
};

}  // namespace previo

#include "previo/graph/block_system.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <stdexcept>

#include "previo/graph/dense_elimination.h"

namespace previo {

BlockSystem::BlockSystem(int n, const std::vector<std::pair<int, int>>& pairs, int dense_max_dim,
                         const std::vector<std::pair<int, int>>& pose_pairs,
                         const std::vector<std::vector<int>>& points)
    : n_(n), dense_max_dim_(dense_max_dim) {
  if (n <= 0) throw std::invalid_argument("BlockSystem: no keyframes");
  if (!points.empty() && isDense(n, dense_max_dim))
    throw std::invalid_argument("BlockSystem: point variables need the sparse path");
  // Blocks (i, j), i <= j, bucketed by column j (counting sort), deduplicated per column with a marker
  // (a full entry wins over a pose-only one), rows sorted within each column.
  std::vector<int> count(n + 1, 0);
  for (int pose = 0; pose < 2; ++pose)
    for (const auto& p : pose ? pose_pairs : pairs) {
      if (std::min(p.first, p.second) < 0 || std::max(p.first, p.second) >= n)
        throw std::invalid_argument("BlockSystem: block index out of range");
      ++count[std::max(p.first, p.second) + 1];
    }
  for (int j = 0; j < n; ++j) count[j + 1] += count[j];
  std::vector<std::pair<int, char>> bucket(count[n]);  // (i, pose_only)
  std::vector<int> fillpos(count.begin(), count.end() - 1);
  for (int pose = 0; pose < 2; ++pose)
    for (const auto& p : pose ? pose_pairs : pairs) {
      const int i = std::min(p.first, p.second), j = std::max(p.first, p.second);
      bucket[fillpos[j]++] = {i, static_cast<char>(pose && i != j)};
    }
  std::vector<int> mark(n, -1), at(n);
  std::vector<std::pair<int, char>> column;
  col_start_.assign(n + 1, 0);
  int npose = 0, nfull = 0;  // the value blocks are allocated once at the end (no regrowth)
  for (int j = 0; j < n; ++j) {
    column.assign(1, {j, 0});
    mark[j] = j;
    at[j] = 0;
    for (int q = count[j]; q < count[j + 1]; ++q) {
      const int i = bucket[q].first;
      if (mark[i] != j) {
        mark[i] = j;
        at[i] = static_cast<int>(column.size());
        column.push_back(bucket[q]);
      } else if (!bucket[q].second) {
        column[at[i]].second = 0;
      }
    }
    std::sort(column.begin(), column.end());
    for (const auto& e : column) {
      block_ij_.emplace_back(e.first, j);
      where_.push_back(e.second ? -1 - npose++ : nfull++);
      rows_.push_back(e.first);
    }
    col_start_[j + 1] = static_cast<int>(rows_.size());
  }
  v_.pose.assign(npose, Mat6::Zero());
  v_.full.assign(nfull, Mat15::Zero());
  if (!isDense(n, dense_max_dim_)) {
    std::vector<int> sizes;
    std::vector<std::pair<int, int>> nodes;
    for (int k = 0; k < n; ++k) {
      sizes.push_back(6);
      sizes.push_back(9);
    }
    for (std::size_t q = 0; q < points.size(); ++q) {
      sizes.push_back(3);
      for (int k : points[q]) {
        if (k < 0 || k >= n) throw std::invalid_argument("BlockSystem: point observed by an unknown keyframe");
        nodes.emplace_back(2 * k, 2 * n + static_cast<int>(q));
      }
    }
    for (std::size_t b = 0; b < block_ij_.size(); ++b) {
      const int i = block_ij_[b].first, j = block_ij_[b].second;
      for (int x = 0; x < 2; ++x)
        for (int y = 0; y < 2; ++y)
          if (!(poseOnly(b) && (x || y)) && 2 * i + x != 2 * j + y) nodes.emplace_back(2 * i + x, 2 * j + y);
    }
    chol_ = std::make_unique<BlockCholesky>(sizes, nodes, BlockCholesky::Ordering::kAmd);
    slot_.assign(4 * block_ij_.size(), -1);
    for (std::size_t b = 0; b < block_ij_.size(); ++b) {
      const int i = block_ij_[b].first, j = block_ij_[b].second;
      for (int x = 0; x < 2; ++x)
        for (int y = 0; y < 2; ++y)
          if (!(poseOnly(b) && (x || y)) && !(i == j && x > y)) slot_[4 * b + 2 * x + y] = chol_->slot(2 * i + x, 2 * j + y);
    }
    for (std::size_t q = 0; q < points.size(); ++q) {
      const int node = 2 * n + static_cast<int>(q);
      point_slot0_.push_back(static_cast<int>(point_slots_.size()));
      point_slots_.push_back(chol_->slot(node, node));
      for (int k : points[q]) point_slots_.push_back(chol_->slot(2 * k, node));
    }
    point_slot0_.push_back(static_cast<int>(point_slots_.size()));
  }
}

int BlockSystem::index(int i, int j) const {
  if (i > j) std::swap(i, j);
  if (i < 0 || j >= n_) return -1;
  const int* b = rows_.data() + col_start_[j];
  const int* e = rows_.data() + col_start_[j + 1];
  const int* it = std::lower_bound(b, e, i);
  return it != e && *it == i ? static_cast<int>(it - rows_.data()) : -1;
}

Mat15& BlockSystem::block(int idx) {
  if (where_[idx] < 0) throw std::logic_error("BlockSystem::block: a pose-only block has no 15x15 storage");
  return v_.full[where_[idx]];
}

void BlockSystem::add(int i, int j, const Mat15& M) {
  const int idx = index(i, j);
  if (idx < 0) throw std::logic_error("BlockSystem::add: block not in the pattern");
  if (where_[idx] < 0 && i <= j)
    pose(idx) += M.topLeftCorner<6, 6>();
  else if (where_[idx] < 0)
    pose(idx) += M.topLeftCorner<6, 6>().transpose();
  else if (i <= j)
    v_.full[where_[idx]] += M;
  else
    v_.full[where_[idx]] += M.transpose();
}

void BlockSystem::setZero() {
  for (Mat15& B : v_.full) B.setZero();
  for (Mat6& B : v_.pose) B.setZero();
}

Eigen::VectorXd BlockSystem::diagonal() const {
  Eigen::VectorXd d(dim());
  for (int k = 0; k < n_; ++k) d.segment<15>(15 * k) = block(index(k, k)).diagonal();
  return d;
}

Eigen::MatrixXd BlockSystem::dense() const {
  Eigen::MatrixXd H(dim(), dim());
  fillDense(&H);
  return H;
}

// Lower triangle from the stored upper blocks (the diagonal blocks are accumulated symmetric up to
// round-off; their lower halves are taken from the upper ones so the result is exactly symmetric).
void BlockSystem::fillDense(Eigen::MatrixXd* H) const {
  H->setZero(dim(), dim());
  for (std::size_t b = 0; b < block_ij_.size(); ++b) {
    const int i = block_ij_[b].first, j = block_ij_[b].second;
    if (poseOnly(b)) {
      const Mat6& P = v_.pose[-1 - where_[b]];
      H->block<6, 6>(15 * i, 15 * j) = P;
      H->block<6, 6>(15 * j, 15 * i) = P.transpose();
    } else if (i != j) {
      H->block<15, 15>(15 * i, 15 * j) = v_.full[where_[b]];
      H->block<15, 15>(15 * j, 15 * i) = v_.full[where_[b]].transpose();
    } else {
      H->block<15, 15>(15 * i, 15 * i).triangularView<Eigen::Upper>() = v_.full[where_[b]];
      H->block<15, 15>(15 * i, 15 * i).triangularView<Eigen::StrictlyLower>() = v_.full[where_[b]].transpose();
    }
  }
}

bool BlockSystem::factorize(const Eigen::VectorXd& damping, const std::vector<Mat6>& pose_addend,
                            const std::vector<Point>& points) {
  const bool add = !pose_addend.empty();
  if (isDense(n_, dense_max_dim_)) {
    fillDense(&dense_);
    for (std::size_t b = 0; add && b < block_ij_.size(); ++b) {
      const int i = block_ij_[b].first, j = block_ij_[b].second;
      if (i == j) {
        dense_.block<6, 6>(15 * i, 15 * i) += Mat6(pose_addend[b].selfadjointView<Eigen::Upper>());
      } else {
        dense_.block<6, 6>(15 * i, 15 * j) += pose_addend[b];
        dense_.block<6, 6>(15 * j, 15 * i) += pose_addend[b].transpose();
      }
    }
    dense_.diagonal() += damping;
    // The lower triangle becomes the Cholesky factor L (the AVX2 kernel where the CPU has it).
    return dense::kernels().factorFrontal(dense_.data(), dim(), dim());
  }
  chol_->setZero();
  for (std::size_t b = 0; b < block_ij_.size(); ++b) {
    const int* sl = &slot_[4 * b];
    const Mat6 P = add ? Mat6(pose(b) + pose_addend[b]) : Mat6(pose(b));
    chol_->add(sl[0], P);
    if (poseOnly(b)) continue;
    const Mat15& B = v_.full[where_[b]];
    chol_->add(sl[1], B.topRightCorner<6, 9>());
    if (sl[2] >= 0) chol_->add(sl[2], B.bottomLeftCorner<9, 6>());
    chol_->add(sl[3], B.bottomRightCorner<9, 9>());
  }
  for (std::size_t q = 0; q < points.size(); ++q) {
    const int* sl = &point_slots_[point_slot0_[q]];
    chol_->add(sl[0], points[q].H);
    for (int a = 0; a < point_slot0_[q + 1] - point_slot0_[q] - 1; ++a) chol_->add(sl[1 + a], points[q].H_pose_point[a]);
  }
  Eigen::VectorXd d = Eigen::VectorXd::Zero(chol_->dim());
  d.head(dim()) = damping;
  chol_->addDiagonal(d);
  return chol_->factorize();
}

Eigen::MatrixXd BlockSystem::solveFactored(const Eigen::MatrixXd& rhs) const {
  Eigen::MatrixXd x = rhs;
  if (isDense(n_, dense_max_dim_)) {
    const auto L = dense_.triangularView<Eigen::Lower>();
    L.solveInPlace(x);
    L.transpose().solveInPlace(x);
  } else {
    chol_->solveInPlace(x);
  }
  return x;
}

bool BlockSystem::solve(const Eigen::VectorXd& damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* x,
                        const std::vector<Mat6>& pose_addend, const std::vector<Point>& points,
                        std::vector<Vec3>* dpoints) {
  if (!pose_addend.empty() && pose_addend.size() != where_.size())
    throw std::invalid_argument("BlockSystem::solve: pose_addend needs one block per block of the pattern");
  const std::size_t np = numPoints();
  if (points.size() != np || (np > 0 && !dpoints))
    throw std::invalid_argument("BlockSystem::solve: one Point per point variable, and dpoints, are needed");
  if (!factorize(damping, pose_addend, points)) return false;
  if (np == 0) {
    *x = solveFactored(rhs);
    return x->allFinite();
  }
  Eigen::VectorXd full(chol_->dim());
  full.head(dim()) = rhs;
  for (std::size_t q = 0; q < np; ++q) full.segment<3>(dim() + 3 * q) = points[q].rhs;
  chol_->solveInPlace(full);
  *x = full.head(dim());
  dpoints->resize(np);
  for (std::size_t q = 0; q < np; ++q) (*dpoints)[q] = full.segment<3>(dim() + 3 * q);
  return full.allFinite();
}

bool BlockSystem::inverseColumns(const std::vector<int>& keyframes, Eigen::MatrixXd* cols) {
  if (numPoints() > 0) throw std::logic_error("BlockSystem::inverseColumns: not for a system with point variables");
  if (!factorize(Eigen::VectorXd::Zero(dim()), {}, {})) return false;
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(dim(), 15 * keyframes.size());
  for (std::size_t k = 0; k < keyframes.size(); ++k) {
    if (keyframes[k] < 0 || keyframes[k] >= n_) throw std::invalid_argument("inverseColumns: unknown keyframe");
    E.block<15, 15>(15 * keyframes[k], 15 * k).setIdentity();
  }
  *cols = solveFactored(E);
  return cols->allFinite();
}

bool BlockSystem::marginal(const std::vector<int>& keyframes, Eigen::MatrixXd* C) {
  const int k = static_cast<int>(keyframes.size()), m = 15 * k;
  bool trailing = isDense(n_, dense_max_dim_) && numPoints() == 0;
  for (int a = 0; a < k && trailing; ++a) trailing = keyframes[a] == n_ - k + a;
  if (!trailing) {
    Eigen::MatrixXd cols;
    if (!inverseColumns(keyframes, &cols)) return false;
    C->resize(m, m);
    for (int a = 0; a < k; ++a) C->middleRows<15>(15 * a) = cols.middleRows<15>(15 * keyframes[a]);
    *C = (0.5 * (*C + C->transpose())).eval();
    return true;
  }
  // H = L L^T with the keyframes last: the trailing block of H^-1 is (L_22 L_22^T)^-1 = L_22^-T L_22^-1.
  if (!factorize(Eigen::VectorXd::Zero(dim()), {}, {})) return false;
  Eigen::MatrixXd Linv = Eigen::MatrixXd::Identity(m, m);
  dense_.bottomRightCorner(m, m).triangularView<Eigen::Lower>().solveInPlace(Linv);
  const Eigen::MatrixXd LtL = Linv.transpose() * Linv;
  *C = 0.5 * (LtL + LtL.transpose());
  return C->allFinite();
}

}  // namespace previo

#include "previo/graph/block_cholesky.h"

#include <Eigen/Cholesky>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <algorithm>
#include <stdexcept>
#include <string>

namespace previo {

namespace {
using PanelMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
}  // namespace

BlockCholesky::BlockCholesky(const std::vector<int>& sizes, const std::vector<std::pair<int, int>>& pattern,
                             Ordering ordering)
    : size_(sizes) {
  const int N = static_cast<int>(sizes.size());
  if (N == 0) throw std::invalid_argument("BlockCholesky: no nodes");
  start_.resize(N);
  for (int a = 0; a < N; ++a) {
    if (sizes[a] <= 0) throw std::invalid_argument("BlockCholesky: node " + std::to_string(a) + " has size <= 0");
    start_[a] = dim_;
    dim_ += sizes[a];
  }
  std::vector<std::vector<int>> adj(N);
  for (const auto& p : pattern) {
    if (p.first < 0 || p.first >= N || p.second < 0 || p.second >= N)
      throw std::invalid_argument("BlockCholesky: pattern node out of range");
    if (p.first == p.second) continue;
    adj[p.first].push_back(p.second);
    adj[p.second].push_back(p.first);
  }
  for (auto& a : adj) {
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }

  // Fill-reducing ordering of the node graph (perm_[new] = old).
  perm_.resize(N);
  if (ordering == Ordering::kAmd) {
    std::vector<Eigen::Triplet<int>> t;
    for (int a = 0; a < N; ++a) {
      t.emplace_back(a, a, 1);
      for (int b : adj[a]) t.emplace_back(b, a, 1);
    }
    Eigen::SparseMatrix<int> A(N, N);
    A.setFromTriplets(t.begin(), t.end());
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P;
    Eigen::AMDOrdering<int>()(A, P);
    for (int v = 0; v < N; ++v) perm_[v] = P.indices()[v];
  } else {
    for (int v = 0; v < N; ++v) perm_[v] = v;
  }
  iperm_.resize(N);
  for (int v = 0; v < N; ++v) iperm_[perm_[v]] = v;

  // Column structures of L (nodes below the diagonal) from the elimination tree: the structure of
  // column v is its own pattern below v and its children's structures without v.
  std::vector<std::vector<int>> st(N), children(N);
  std::vector<int> parent(N, -1);
  for (int v = 0; v < N; ++v) {
    std::vector<int>& s = st[v];
    for (int u : adj[perm_[v]])
      if (iperm_[u] > v) s.push_back(iperm_[u]);
    for (int c : children[v])
      for (int x : st[c])
        if (x != v) s.push_back(x);
    std::sort(s.begin(), s.end());
    s.erase(std::unique(s.begin(), s.end()), s.end());
    if (!s.empty()) {
      parent[v] = s.front();
      children[s.front()].push_back(v);
    }
  }

  // Relaxed supernodes: v joins the supernode of v - 1 when it is v - 1's parent (then the supernode's
  // rows below v are v - 1's rows below it, plus some that are explicit zeros for its earlier columns)
  // and the explicit zeros stay a small share of the panel, a larger one for narrow panels (CHOLMOD's
  // relaxed amalgamation rule): few wide panels instead of many narrow ones, whose scatter costs
  // about as much as their dense update (Davis, ch. 9).
  std::vector<int> new_size(N);
  for (int v = 0; v < N; ++v) new_size[v] = size_[perm_[v]];
  new_start_.resize(N);
  for (int v = 0, off = 0; v < N; ++v) {
    new_start_[v] = off;
    off += new_size[v];
  }
  std::vector<long long> below_rows(N, 0);  // scalar rows of column structure v
  for (int v = 0; v < N; ++v)
    for (int x : st[v]) below_rows[v] += new_size[x];
  snode_of_.resize(N);
  col_off_.resize(N);
  long long zeros = 0;  // explicit zeros of the current supernode's panel
  for (int v = 0; v < N; ++v) {
    bool join = false;
    if (v > 0 && parent[v - 1] == v) {
      const long long w = sn_.back().width, extra = new_size[v] + below_rows[v] - below_rows[v - 1];
      const long long z = zeros + w * extra, w_new = w + new_size[v];
      const double share = static_cast<double>(z) / (static_cast<double>(w_new) * (w_new + below_rows[v]));
      join = extra == 0 || share <= (w_new <= 16 ? 0.8 : w_new <= 48 ? 0.1 : 0.05);
      if (join) zeros = z;
    }
    if (!join) {
      Supernode s;
      s.first = v;
      sn_.push_back(s);
      zeros = 0;
    }
    Supernode& s = sn_.back();
    s.last = v;
    snode_of_[v] = static_cast<int>(sn_.size()) - 1;
    col_off_[v] = s.width;
    s.width += new_size[v];
  }
  long long val = 0;
  for (Supernode& s : sn_) {
    s.row0 = static_cast<int>(row_nodes_.size());
    int below = 0;
    for (int x : st[s.last]) {
      row_nodes_.push_back({x, below});
      below += new_size[x];
    }
    s.nrow_nodes = static_cast<int>(row_nodes_.size()) - s.row0;
    s.rows = s.width + below;
    s.val0 = val;
    val += static_cast<long long>(s.rows) * s.width;
    const double w = s.width;
    flops_ += w * w * w / 6.0 + below * w * w / 2.0 + 0.5 * below * (below + 1.0) * w;
  }
  val_.assign(static_cast<std::size_t>(val), 0.0);

  // Panel row of node x in supernode t (x in t or in t's below-diagonal structure).
  auto panelRow = [&](int t, int x) {
    const Supernode& T = sn_[t];
    if (snode_of_[x] == t) return col_off_[x];
    const RowNode* b = row_nodes_.data() + T.row0;
    const RowNode* e = b + T.nrow_nodes;
    const RowNode* it = std::lower_bound(b, e, x, [](const RowNode& r, int n) { return r.node < n; });
    if (it == e || it->node != x) throw std::logic_error("BlockCholesky: inconsistent symbolic structure");
    return T.width + it->offset;
  };
  std::size_t nscalar = 0;
  for (const Supernode& s : sn_) nscalar += s.rows - s.width;
  scalar_rows_.reserve(nscalar);
  map0_.reserve(row_nodes_.size() + 1);
  for (const Supernode& s : sn_) {
    srow0_.push_back(static_cast<long long>(scalar_rows_.size()));
    const RowNode* rn = row_nodes_.data() + s.row0;
    for (int r = 0; r < s.nrow_nodes; ++r)
      for (int i = 0; i < new_size[rn[r].node]; ++i) scalar_rows_.push_back(new_start_[rn[r].node] + i);
    for (int c = 0; c < s.nrow_nodes; ++c) {
      map0_.push_back(static_cast<long long>(runs_.size()));
      const int t = snode_of_[rn[c].node];
      for (int r = c + 1; r < s.nrow_nodes; ++r) {
        const Run run{rn[r].offset, panelRow(t, rn[r].node), new_size[rn[r].node]};
        if (runs_.size() > static_cast<std::size_t>(map0_.back()) && runs_.back().src + runs_.back().len == run.src &&
            runs_.back().dst + runs_.back().len == run.dst)
          runs_.back().len += run.len;  // contiguous in both panels: one longer run
        else
          runs_.push_back(run);
      }
    }
  }
  map0_.push_back(static_cast<long long>(runs_.size()));

  // Slots of the pattern's node blocks (both orders) and of the diagonal.
  auto addSlot = [&](int a, int b) {
    const int va = iperm_[a], vb = iperm_[b];
    const int c = std::min(va, vb), r = std::max(va, vb);
    const Supernode& s = sn_[snode_of_[c]];
    Slot sl;
    sl.ld = s.rows;
    sl.offset = s.val0 + static_cast<long long>(col_off_[c]) * s.rows + panelRow(snode_of_[c], r);
    sl.rows = size_[a];
    sl.cols = size_[b];
    sl.transposed = va < vb;
    sl.diagonal = a == b;
    slot_keys_.emplace_back(static_cast<long long>(a) * N + b, static_cast<int>(slots_.size()));
    slots_.push_back(sl);
  };
  for (int a = 0; a < N; ++a) {
    addSlot(a, a);
    for (int b : adj[a]) addSlot(a, b);
  }
  std::sort(slot_keys_.begin(), slot_keys_.end());
}

int BlockCholesky::slot(int a, int b) const {
  const long long key = static_cast<long long>(a) * numNodes() + b;
  auto it = std::lower_bound(slot_keys_.begin(), slot_keys_.end(), std::make_pair(key, -1));
  if (a < 0 || b < 0 || a >= numNodes() || b >= numNodes() || it == slot_keys_.end() || it->first != key)
    throw std::invalid_argument("BlockCholesky::slot: node block not in the pattern");
  return it->second;
}

void BlockCholesky::setZero() { std::fill(val_.begin(), val_.end(), 0.0); }

void BlockCholesky::addDiagonal(const Eigen::VectorXd& d) {
  if (d.size() != dim_) throw std::invalid_argument("BlockCholesky::addDiagonal: wrong size");
  for (int a = 0; a < numNodes(); ++a) {
    const int v = iperm_[a];
    const Supernode& s = sn_[snode_of_[v]];
    double* p = val_.data() + s.val0 + static_cast<long long>(col_off_[v]) * (s.rows + 1);
    for (int i = 0; i < size_[a]; ++i) p[static_cast<long long>(i) * (s.rows + 1)] += d[start_[a] + i];
  }
}

bool BlockCholesky::factorize() {
  for (const Supernode& s : sn_) {
    PanelMap P(val_.data() + s.val0, s.rows, s.width, Eigen::OuterStride<>(s.rows));
    auto D = P.topRows(s.width);
    Eigen::Ref<Eigen::MatrixXd> Dr(D);
    if (Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>>(Dr).info() != Eigen::Success) return false;  // in place
    const int below = s.rows - s.width;
    if (below == 0) continue;
    auto B = P.bottomRows(below);
    D.transpose().triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(B);  // B <- B L_D^{-T}
    if (update_.size() < static_cast<Eigen::Index>(below) * below) update_.resize(below, below);
    PanelMap U(update_.data(), below, below, Eigen::OuterStride<>(below));
    U.triangularView<Eigen::Lower>() = B * B.transpose();
    // Scatter U into the ancestors' panels: column node c of the structure updates supernode
    // snode_of_(c) at its column: the lower triangle of its own node block, then the runs of rows below.
    const RowNode* rn = row_nodes_.data() + s.row0;
    for (int c = 0; c < s.nrow_nodes; ++c) {
      const int u = rn[c].node, wu = size_[perm_[u]], cu = rn[c].offset;
      const Supernode& T = sn_[snode_of_[u]];
      double* Pt = val_.data() + T.val0 + static_cast<long long>(col_off_[u]) * T.rows;
      for (int j = 0; j < wu; ++j) {
        double* out = Pt + static_cast<long long>(j) * T.rows + col_off_[u];
        const double* in = update_.data() + static_cast<long long>(cu + j) * below + cu;
        for (int i = j; i < wu; ++i) out[i] -= in[i];
      }
      for (long long q = map0_[s.row0 + c]; q < map0_[s.row0 + c + 1]; ++q) {
        const Run& run = runs_[q];
        for (int j = 0; j < wu; ++j) {
          double* out = Pt + static_cast<long long>(j) * T.rows + run.dst;
          const double* in = update_.data() + static_cast<long long>(cu + j) * below + run.src;
          for (int i = 0; i < run.len; ++i) out[i] -= in[i];
        }
      }
    }
  }
  return true;
}

void BlockCholesky::solveInPlace(Eigen::Ref<Eigen::MatrixXd> X) const {
  if (X.rows() != dim_) throw std::invalid_argument("BlockCholesky::solveInPlace: wrong number of rows");
  const int N = numNodes();
  Eigen::MatrixXd Y(dim_, X.cols());
  for (int v = 0; v < N; ++v) Y.middleRows(new_start_[v], size_[perm_[v]]) = X.middleRows(start_[perm_[v]], size_[perm_[v]]);
  Eigen::MatrixXd T;
  for (std::size_t k = 0; k < sn_.size(); ++k) {  // L y = x
    const Supernode& s = sn_[k];
    const PanelMap P(const_cast<double*>(val_.data()) + s.val0, s.rows, s.width, Eigen::OuterStride<>(s.rows));
    auto Ys = Y.middleRows(new_start_[s.first], s.width);
    P.topRows(s.width).triangularView<Eigen::Lower>().solveInPlace(Ys);
    const int below = s.rows - s.width;
    if (below == 0) continue;
    T.noalias() = P.bottomRows(below) * Ys;
    const int* rows = scalar_rows_.data() + srow0_[k];
    for (int i = 0; i < below; ++i) Y.row(rows[i]) -= T.row(i);
  }
  for (std::size_t k = sn_.size(); k-- > 0;) {  // L^T x = y
    const Supernode& s = sn_[k];
    const PanelMap P(const_cast<double*>(val_.data()) + s.val0, s.rows, s.width, Eigen::OuterStride<>(s.rows));
    auto Ys = Y.middleRows(new_start_[s.first], s.width);
    const int below = s.rows - s.width;
    if (below > 0) {
      T.resize(below, X.cols());
      const int* rows = scalar_rows_.data() + srow0_[k];
      for (int i = 0; i < below; ++i) T.row(i) = Y.row(rows[i]);
      Ys.noalias() -= P.bottomRows(below).transpose() * T;
    }
    P.topRows(s.width).transpose().triangularView<Eigen::Upper>().solveInPlace(Ys);
  }
  for (int v = 0; v < N; ++v) X.middleRows(start_[perm_[v]], size_[perm_[v]]) = Y.middleRows(new_start_[v], size_[perm_[v]]);
}

}  // namespace previo

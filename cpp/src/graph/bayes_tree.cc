#include "previo/graph/bayes_tree.h"

#include "previo/graph/dense_elimination.h"
#include "previo/graph/minimum_degree.h"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace previo {

int BayesTree::addNode(int dim) {
  if (dim < 1) throw std::invalid_argument("BayesTree::addNode: dimension " + std::to_string(dim) + " < 1");
  dim_.push_back(dim);
  step_.push_back(Eigen::VectorXd::Zero(dim));
  clique_of_.push_back(-1);
  touched_.push_back(0);
  order_pos_.push_back(-1);
  offset_.push_back(-1);
  return numNodes() - 1;
}

void BayesTree::checkFactor(const HessianFactor& f) const {
  int d = 0;
  for (std::size_t i = 0; i < f.nodes.size(); ++i) {
    const int n = f.nodes[i];
    if (n < 0 || n >= numNodes()) throw std::invalid_argument("BayesTree: factor on unknown node " + std::to_string(n));
    for (std::size_t j = 0; j < i; ++j)
      if (f.nodes[j] == n) throw std::invalid_argument("BayesTree: factor repeats node " + std::to_string(n));
    d += dim_[n];
  }
  const bool low_rank = f.H.size() == 0 && !f.D.empty();
  bool sizes = f.g.size() == d;
  if (low_rank) {
    sizes = sizes && f.D.size() == f.nodes.size() && f.W.rows() == d;
    for (std::size_t i = 0; i < f.D.size() && sizes; ++i)
      sizes = f.D[i].rows() == dim_[f.nodes[i]] && f.D[i].cols() == dim_[f.nodes[i]];
  } else {
    sizes = sizes && f.H.rows() == d && f.H.cols() == d && f.D.empty() && f.W.size() == 0;
  }
  if (!sizes)
    throw std::invalid_argument("BayesTree: factor of dimension " + std::to_string(low_rank ? f.W.rows() : f.H.rows()) +
                                " on nodes of dimension " + std::to_string(d));
  bool finite = f.g.allFinite() && f.W.allFinite();
  for (const Eigen::MatrixXd& D : f.D) finite = finite && D.allFinite();
  for (int j = 0; j < f.H.cols() && finite; ++j) finite = f.H.col(j).tail(d - j).allFinite();  // the lower triangle
  if (!finite) throw std::invalid_argument("BayesTree: non-finite factor");
}

void BayesTree::touch(const std::vector<int>& nodes) {
  for (int n : nodes)
    if (!touched_[n]) {
      touched_[n] = 1;
      touched_list_.push_back(n);
    }
}

int BayesTree::addFactor(HessianFactor f) {
  checkFactor(f);
  touch(f.nodes);
  factors_.push_back({std::move(f), -1, true, true});
  pending_.push_back(static_cast<int>(factors_.size()) - 1);
  return static_cast<int>(factors_.size()) - 1;
}

bool BayesTree::hasFactor(int handle) const {
  return handle >= 0 && handle < static_cast<int>(factors_.size()) && factors_[handle].alive;
}

void BayesTree::replaceFactor(int handle, HessianFactor f) {
  if (!hasFactor(handle)) throw std::invalid_argument("BayesTree::replaceFactor: no factor " + std::to_string(handle));
  checkFactor(f);
  Factor& old = factors_[handle];
  touch(old.f.nodes);
  touch(f.nodes);
  old.f = std::move(f);
  old.clique = -1;
  if (!old.queued) pending_.push_back(handle);
  old.queued = true;
}

void BayesTree::removeFactor(int handle) {
  if (!hasFactor(handle)) throw std::invalid_argument("BayesTree::removeFactor: no factor " + std::to_string(handle));
  Factor& old = factors_[handle];
  touch(old.f.nodes);
  old = Factor();
}

int BayesTree::newClique() {
  if (!free_cliques_.empty()) {
    const int c = free_cliques_.back();
    free_cliques_.pop_back();
    cliques_[c] = Clique();
    cliques_[c].alive = true;
    return c;
  }
  cliques_.emplace_back();
  cliques_.back().alive = true;
  return static_cast<int>(cliques_.size()) - 1;
}

int BayesTree::numCliques() const {
  return static_cast<int>(cliques_.size() - free_cliques_.size());
}

std::size_t BayesTree::storedValues() const {
  std::size_t n = 0;
  for (const Clique& c : cliques_)
    if (c.alive) n += c.block.capacity + static_cast<std::size_t>(c.b.size());
  for (const Factor& f : factors_) {
    n += f.f.H.size() + f.f.g.size() + f.f.W.size();
    for (const Eigen::MatrixXd& D : f.f.D) n += D.size();
  }
  return n;
}

EliminationStats BayesTree::eliminate(const std::vector<int>& last, const std::vector<int>& recent) {
  for (const std::vector<int>* list : {&last, &recent})
    for (int n : *list)
      if (n < 0 || n >= numNodes()) throw std::invalid_argument("BayesTree::eliminate: unknown node " + std::to_string(n));
  touch(last);
  touch(recent);
  ++eliminations_;
  EliminationStats stats;
  // The top of the tree: the cliques of the touched nodes and their ancestors.
  std::vector<char> affected(cliques_.size(), 0);
  std::vector<int> top;
  for (int n : touched_list_)
    for (int c = clique_of_[n]; c >= 0 && !affected[c]; c = cliques_[c].parent) {
      affected[c] = 1;
      top.push_back(c);
    }
  std::vector<int> V, F, orphans;
  for (int c : top) {
    V.insert(V.end(), cliques_[c].frontals.begin(), cliques_[c].frontals.end());
    for (int h : cliques_[c].factors)
      if (factors_[h].alive && factors_[h].clique == c) F.push_back(h);
    for (int ch : cliques_[c].children)
      if (!affected[ch]) orphans.push_back(ch);
  }
  for (int n : touched_list_)
    if (clique_of_[n] < 0) V.push_back(n);
  for (int h : pending_) {
    if (factors_[h].alive && factors_[h].clique == -1) F.push_back(h);
    factors_[h].queued = false;
  }
  pending_.clear();
  for (int n : touched_list_) touched_[n] = 0;
  touched_list_.clear();
  if (!top.empty())
    roots_.erase(std::remove_if(roots_.begin(), roots_.end(), [&](int c) { return affected[c] != 0; }), roots_.end());
  for (int c : top) {
    releaseBlock(std::move(cliques_[c].block));
    cliques_[c] = Clique();
    free_cliques_.push_back(c);
  }
  if (V.empty()) {
    keepSpares(0);
    return stats;
  }

  // Local graph of the top's nodes (the factors' and the orphans' separators' couplings), ordered by
  // constrained minimum degree: the unconstrained nodes, then the `recent` ones, the `last` at the end.
  const int n = static_cast<int>(V.size());
  for (int i = 0; i < n; ++i) order_pos_[V[i]] = i;  // local index for now
  std::vector<int> weight(n), local;
  for (int i = 0; i < n; ++i) weight[i] = dim_[V[i]];
  ordering_.reset(weight);
  auto couple = [&](const std::vector<int>& nodes) {
    local.clear();
    for (int v : nodes) local.push_back(order_pos_[v]);
    ordering_.addClique(local);
  };
  for (int h : F) couple(factors_[h].f.nodes);
  for (int o : orphans) couple(cliques_[o].separator);
  std::vector<int> group(n, 0), last_local;
  for (int v : recent) group[order_pos_[v]] = 1;
  for (int v : last) group[order_pos_[v]] = -1, last_local.push_back(order_pos_[v]);
  std::vector<int> order;
  std::vector<std::vector<int>> structure;
  ordering_.eliminate(group, last_local, &order, &structure);
  std::vector<int> pos(n);
  for (int p = 0; p < n; ++p) pos[order[p]] = p;
  for (int i = 0; i < n; ++i) order_pos_[V[i]] = pos[i];

  // Cliques: a node joins its predecessor's clique when that adds no fill (its structure is the
  // predecessor's without it: fundamental supernodes).
  std::vector<int> fresh;
  for (int p = 0; p < n; ++p) {
    const int i = order[p];
    std::vector<int>& s = structure[i];
    std::sort(s.begin(), s.end(), [&](int a, int b) { return pos[a] < pos[b]; });
    const int node = V[i];
    bool join = false;
    if (p > 0) {
      const std::vector<int>& sp = structure[order[p - 1]];
      join = !sp.empty() && sp.front() == i && sp.size() == s.size() + 1;
    }
    if (join) {
      Clique& c = cliques_[clique_of_[V[order[p - 1]]]];
      c.frontals.push_back(node);
      c.separator.clear();
    } else {
      fresh.push_back(newClique());
    }
    Clique& c = cliques_[fresh.back()];
    if (!join) c.frontals = {node};
    c.separator.clear();
    for (int j : s) c.separator.push_back(V[j]);
    clique_of_[node] = fresh.back();
  }
  for (int c : fresh) {
    Clique& q = cliques_[c];
    if (q.separator.empty()) {
      roots_.push_back(c);
    } else {
      q.parent = clique_of_[q.separator.front()];
      cliques_[q.parent].children.push_back(c);
    }
  }
  for (int o : orphans) {
    Clique& q = cliques_[o];
    int first = q.separator.front();
    for (int s : q.separator)
      if (order_pos_[s] < order_pos_[first]) first = s;
    q.parent = clique_of_[first];
    cliques_[q.parent].children.push_back(o);
  }
  for (int h : F) {
    int first = factors_[h].f.nodes.front();
    for (int v : factors_[h].f.nodes)
      if (order_pos_[v] < order_pos_[first]) first = v;
    factors_[h].clique = clique_of_[first];
    cliques_[clique_of_[first]].factors.push_back(h);
  }
  for (int v : V) order_pos_[v] = -1;

  // Numeric: children before parents (the cliques were made in elimination order). A leaf keeps no
  // separator information (it is recomputed from its factors when its parent needs it again: the
  // Schur complement of a point over its views is most of the tree's memory otherwise), nor does a
  // clique beyond the cache horizon.
  for (int c : fresh) {
    for (int ch : cliques_[c].children)
      if (!cliques_[ch].holdsU() && !cliques_[ch].separator.empty()) restoreSeparatorInformation(ch);
    eliminateClique(cliques_[c], &stats);
    for (int ch : cliques_[c].children) dropIfNotKept(cliques_[ch]);
  }
  for (int c : fresh) listCached(c);
  if (cache_horizon_ > 0) {  // cliques that went beyond the horizon since the last update
    // An id can be listed twice (a clique freed with the top and its id reused): the first entry
    // consumes the flag, the second is skipped.
    std::size_t keep = 0;
    for (int c : cached_) {
      Clique& q = cliques_[c];
      if (!q.alive || !q.listed) continue;
      q.listed = false;
      dropIfNotKept(q);
      if (q.holdsU()) cached_[keep++] = c;
    }
    cached_.resize(keep);
    for (int c : cached_) cliques_[c].listed = true;
  }
  keepSpares(static_cast<std::size_t>(stats.max_dim) * stats.max_dim);
  stats.cliques = static_cast<int>(fresh.size());
  stats.nodes = n;
  stats.factors = static_cast<int>(F.size());
  return stats;
}

BayesTree::Block BayesTree::takeBlock(std::size_t size) {
  // The smallest spare block that holds `size` values without wasting more than half of it (a clique's
  // block is kept after the update); else a new one.
  std::size_t best = spare_.size();
  for (std::size_t i = 0; i < spare_.size(); ++i)
    if (spare_[i].capacity >= size && 2 * spare_[i].capacity <= 3 * size &&
        (best == spare_.size() || spare_[i].capacity < spare_[best].capacity))
      best = i;
  if (best == spare_.size()) return {std::unique_ptr<double[]>(new double[size]), size};
  Block b = std::move(spare_[best]);
  spare_[best] = std::move(spare_.back());
  spare_.pop_back();
  return b;
}

void BayesTree::keepSpares(std::size_t largest) {
  // The next update's top is mostly this one's again: up to twice this update's largest block stays
  // for it, the largest spares first.
  std::sort(spare_.begin(), spare_.end(), [](const Block& a, const Block& b) { return a.capacity > b.capacity; });
  std::size_t kept = 0, total = 0;
  while (kept < spare_.size() && total + spare_[kept].capacity <= 2 * largest) total += spare_[kept++].capacity;
  spare_.resize(kept);
}

void BayesTree::releaseBlock(Block&& b) {
  // Small blocks come from the allocator's free lists anyway; large ones would be mapped and zeroed by
  // the kernel again.
  if (b.capacity >= (std::size_t{1} << 14)) spare_.push_back(std::move(b));
}

// Assembles the clique's factors and its children's separator information into the clique's block, and
// eliminates the frontal nodes in place: F_ff = R^T R, S = R^-T F_fs, d = R^-T b_f, U = F_ss - S^T S,
// u = b_s - S^T d (b = -g). Only lower triangles are formed; U is a rank update of its lower triangle.
void BayesTree::eliminateClique(Clique& c, EliminationStats* stats) {
  int D = 0;
  for (int v : c.frontals) offset_[v] = D, D += dim_[v];
  const int nf = D;
  for (int v : c.separator) offset_[v] = D, D += dim_[v];
  const int ns = D - nf;
  const std::size_t size = static_cast<std::size_t>(D) * D;
  if (c.block.capacity < size) {
    releaseBlock(std::move(c.block));
    c.block = takeBlock(size);
  }
  c.nf = nf;
  c.ns = ns;
  c.has_U = true;
  Eigen::Map<Eigen::MatrixXd> F(c.block.data.get(), D, D);
  c.b.resize(D);
  auto& b = c.b;
  // Runs of nodes that are consecutive both in the source and in the clique are added as one block (a
  // child's separator is mostly in the clique's order).
  auto makeRuns = [&](const std::vector<int>& nodes) {
    runs_.clear();
    int src = 0;
    for (int a : nodes) {
      if (!runs_.empty() && runs_.back().dst + runs_.back().len == offset_[a] && runs_.back().src + runs_.back().len == src)
        runs_.back().len += dim_[a];
      else
        runs_.push_back({src, offset_[a], dim_[a]});
      src += dim_[a];
    }
  };
  using ConstRef = Eigen::Ref<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
  // Adds H (or, with assign, writes it: the blocks it covers are then not read) at runs_, in any order.
  auto scatterRuns = [&](const ConstRef& H, const Eigen::Ref<const Eigen::VectorXd>& rhs, double sign, bool assign) {
    // H's lower triangle is read: the block of runs (r, q) is H(r, q) below the diagonal, else H(q, r)^T.
    for (const Run& r : runs_) {
      for (const Run& q : runs_) {
        if (q.dst >= r.dst) continue;  // F's lower triangle only
        auto Frq = F.block(r.dst, q.dst, r.len, q.len);
        if (r.src > q.src && assign)
          Frq = H.block(r.src, q.src, r.len, q.len);
        else if (r.src > q.src)
          Frq += H.block(r.src, q.src, r.len, q.len);
        else if (assign)
          Frq = H.block(q.src, r.src, q.len, r.len).transpose();
        else
          Frq += H.block(q.src, r.src, q.len, r.len).transpose();
      }
      auto Frr = F.block(r.dst, r.dst, r.len, r.len).triangularView<Eigen::Lower>();
      if (assign)
        Frr = H.block(r.src, r.src, r.len, r.len);
      else
        Frr += H.block(r.src, r.src, r.len, r.len);
      b.segment(r.dst, r.len) += sign * rhs.segment(r.src, r.len);
    }
  };
  auto scatter = [&](const std::vector<int>& nodes, const ConstRef& H, const Eigen::Ref<const Eigen::VectorXd>& rhs,
                     double sign) {
    makeRuns(nodes);
    scatterRuns(H, rhs, sign, false);
  };
  // Zeroes F's lower triangle but for the blocks that scatterRuns covers (runs_ sorted here): in a column
  // of run q, the rows of q from the diagonal on and those of every run after q.
  auto zeroUncovered = [&] {
    std::sort(runs_.begin(), runs_.end(), [](const Run& x, const Run& y) { return x.dst < y.dst; });
    const int nr = static_cast<int>(runs_.size());
    auto zeroGapsFrom = [&](int j, int from, int k) {  // rows from `from` on, outside runs k, k + 1, ...
      for (; k < nr; from = runs_[k].dst + runs_[k].len, ++k)
        if (runs_[k].dst > from) F.col(j).segment(from, runs_[k].dst - from).setZero();
      if (from < D) F.col(j).segment(from, D - from).setZero();
    };
    int k = 0;  // the first run that ends after column j
    for (int j = 0; j < D; ++j) {
      while (k < nr && runs_[k].dst + runs_[k].len <= j) ++k;
      if (k < nr && runs_[k].dst <= j)
        zeroGapsFrom(j, runs_[k].dst + runs_[k].len, k + 1);
      else
        F.col(j).tail(D - j).setZero();
    }
  };
  // A low-rank factor, H = blockdiag(D) - W W^T: its blocks are formed where they are added.
  auto scatterLowRank = [&](const HessianFactor& f) {
    makeRuns(f.nodes);
    for (std::size_t i = 0; i < f.nodes.size(); ++i) {
      const int o = offset_[f.nodes[i]], n = dim_[f.nodes[i]];
      F.block(o, o, n, n).triangularView<Eigen::Lower>() += f.D[i];
    }
    for (const Run& r : runs_) {
      const auto Wr = f.W.middleRows(r.src, r.len);
      for (const Run& q : runs_)
        if (q.dst < r.dst) F.block(r.dst, q.dst, r.len, q.len).noalias() -= Wr * f.W.middleRows(q.src, q.len).transpose();
      F.block(r.dst, r.dst, r.len, r.len).selfadjointView<Eigen::Lower>().rankUpdate(Wr, -1.0);
      b.segment(r.dst, r.len) -= f.g.segment(r.src, r.len);
    }
  };
  // The largest child's U is written into the block rather than added to zeros: the block's largest
  // share is a memory pass less (docs/incremental_smoothing.md, "Dense kernels").
  int largest = -1;
  for (int ch : c.children)
    if (largest < 0 || cliques_[ch].ns > cliques_[largest].ns) largest = ch;
  auto assemble = [&] {
    b.setZero();
    if (largest >= 0) {
      const Clique& q = cliques_[largest];
      makeRuns(q.separator);
      zeroUncovered();
      scatterRuns(q.U(), q.b.tail(q.ns), 1.0, true);
    } else {
      for (int j = 0; j < D; ++j) F.col(j).tail(D - j).setZero();
    }
    for (int h : c.factors) {
      const HessianFactor& f = factors_[h].f;
      if (f.H.size() == 0 && !f.D.empty())
        scatterLowRank(f);
      else
        scatter(f.nodes, f.H, f.g, -1.0);
    }
    for (int ch : c.children) {
      if (ch == largest) continue;
      const Clique& q = cliques_[ch];
      scatter(q.separator, q.U(), q.b.tail(q.ns), 1.0);
    }
  };
  assemble();

  auto Fff = F.topLeftCorner(nf, nf);
  const dense::Kernels& kernel = dense::kernels();
  if (!kernel.factorFrontal(F.data(), D, nf)) {  // in place: the lower triangle becomes L
    // A direction that no factor determines (e.g. a node whose factors were all removed): the smallest
    // regularization that makes the block definite, from 1e-9 of its scale up, on the block assembled
    // again (the failed factorization overwrote it; this is rare, so the common path keeps no copy).
    ++stats->regularized;
    assemble();
    if (!Fff.allFinite()) throw std::runtime_error("BayesTree: a clique's information is not finite");
    const double scale = std::max(1.0, Fff.diagonal().cwiseAbs().maxCoeff());
    for (double eps = 1e-9 * scale;; eps *= 100.0) {
      if (eps > 1e3 * scale) throw std::runtime_error("BayesTree: a clique's information is not finite");
      Fff.diagonal().array() += eps;
      if (kernel.factorFrontal(F.data(), D, nf)) break;
      assemble();
    }
  }
  kernel.eliminateSeparator(F.data(), D, nf, ns, b.data());
  for (int v : c.frontals) offset_[v] = -1;
  for (int v : c.separator) offset_[v] = -1;
  c.fresh = true;
  c.stamp = eliminations_;
  stats->max_dim = std::max(stats->max_dim, D);
}

void BayesTree::dropIfNotKept(Clique& c) {
  const bool stale = cache_horizon_ > 0 && eliminations_ - c.stamp > cache_horizon_;
  if (c.parent >= 0 && c.holdsU() && (c.children.empty() || stale)) {
    // The conditional is the block's first nf columns: they move to a block of their own.
    const std::size_t keep = static_cast<std::size_t>(c.nf + c.ns) * c.nf;
    Block small{std::unique_ptr<double[]>(new double[keep]), keep};
    std::copy_n(c.block.data.get(), keep, small.data.get());
    releaseBlock(std::move(c.block));
    c.block = std::move(small);
    c.has_U = false;
    c.b.conservativeResize(c.nf);
  }
}

void BayesTree::listCached(int c) {
  Clique& q = cliques_[c];
  if (q.holdsU() && !q.listed) {
    q.listed = true;
    cached_.push_back(c);
  }
}

void BayesTree::restoreSeparatorInformation(int c0) {
  EliminationStats unused;
  std::vector<std::pair<int, bool>> stack{{c0, false}};  // (clique, its dropped children restored)
  while (!stack.empty()) {
    const auto [c, ready] = stack.back();
    stack.pop_back();
    if (ready) {
      // A restore is not a use: the clique keeps its stamp, so that a restored subtree beyond the
      // horizon drops its information again once its parent has consumed it.
      const int stamp = cliques_[c].stamp;
      eliminateClique(cliques_[c], &unused);
      cliques_[c].stamp = stamp;
      for (int ch : cliques_[c].children) dropIfNotKept(cliques_[ch]);
      listCached(c);
      continue;
    }
    stack.push_back({c, true});
    for (int ch : cliques_[c].children)
      if (!cliques_[ch].holdsU()) stack.push_back({ch, false});
  }
}

int BayesTree::solve(double wildfire) {
  std::vector<char> changed(numNodes(), 0);
  std::vector<int> stack(roots_.begin(), roots_.end());
  int solved = 0;
  Eigen::VectorXd ds;
  while (!stack.empty()) {
    Clique& c = cliques_[stack.back()];
    stack.pop_back();
    bool need = c.fresh || wildfire <= 0.0;
    for (std::size_t k = 0; k < c.separator.size() && !need; ++k) need = changed[c.separator[k]] != 0;
    if (!need) continue;
    ds.resize(c.ns);
    int o = 0;
    for (int s : c.separator) ds.segment(o, dim_[s]) = step_[s], o += dim_[s];
    Eigen::VectorXd rhs = c.b.head(c.nf);
    rhs.noalias() -= c.St().transpose() * ds;
    const BlockView L = c.L();
    const Eigen::VectorXd df = L.triangularView<Eigen::Lower>().transpose().solve(rhs);
    o = 0;
    for (int v : c.frontals) {
      const auto nv = df.segment(o, dim_[v]);
      changed[v] = (nv - step_[v]).cwiseAbs().maxCoeff() > wildfire;
      step_[v] = nv;
      o += dim_[v];
      ++solved;
    }
    c.fresh = false;
    stack.insert(stack.end(), c.children.begin(), c.children.end());
  }
  return solved;
}

bool BayesTree::inRoot(const std::vector<int>& nodes) const {
  if (nodes.empty()) return false;
  const int c = clique_of_.at(nodes.front());
  if (c < 0 || cliques_[c].parent >= 0) return false;
  for (int v : nodes)
    if (clique_of_.at(v) != c) return false;
  return true;
}

Eigen::MatrixXd BayesTree::rootMarginal(const std::vector<int>& nodes) const {
  if (!inRoot(nodes)) throw std::logic_error("BayesTree::rootMarginal: the nodes are not frontal nodes of one root clique");
  const Clique& c = cliques_[clique_of_[nodes.front()]];
  const int nf = c.nf;
  std::vector<int> at;  // each node's offset among the root's frontals
  int d = 0, first = nf;
  for (int v : nodes) {
    int o = 0;
    for (int f : c.frontals) {
      if (f == v) break;
      o += dim_[f];
    }
    at.push_back(o);
    first = std::min(first, o);
    d += dim_[v];
  }
  // The root's information is L L^T, so the covariance is L^-T L^-1, and its block on the nodes is
  // X^T X with X = L^-1 E (E: their identity columns). E has no rows above the first node's offset, so
  // X is the trailing block of L from there solved on E: for the newest keyframe, eliminated last, a
  // 15 x 15 solve however large the root.
  const int t = nf - first;
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(t, d);
  for (std::size_t i = 0, col = 0; i < nodes.size(); col += dim_[nodes[i]], ++i)
    X.block(at[i] - first, col, dim_[nodes[i]], dim_[nodes[i]]).setIdentity();
  c.L().bottomRightCorner(t, t).triangularView<Eigen::Lower>().solveInPlace(X);
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(d, d);
  out.selfadjointView<Eigen::Lower>().rankUpdate(X.transpose());
  return out.selfadjointView<Eigen::Lower>();
}

}  // namespace previo

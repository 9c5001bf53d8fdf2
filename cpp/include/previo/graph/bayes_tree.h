// Incremental elimination of a growing Gaussian factor graph into a Bayes tree (Kaess et al., "iSAM2",
// the incremental smoother of Forster et al. section VII; docs/incremental_smoothing.md). The graph's
// variables are nodes of small dimension (a keyframe's pose and its velocity and biases, a landmark's
// point); its factors are Hessian factors over a few nodes. The tree knows no measurement model: the
// nonlinear smoother (graph/incremental_smoother.h) linearizes its factors and hands them over.
//
// Each clique holds the Gaussian conditional of its frontal nodes given its separator, R d_f + S d_s = d,
// and caches the information it passed to its parent (the Schur complement U, u on its separator).
// After factors are added, replaced or removed, eliminate() removes the cliques that hold a node they
// touch and all their ancestors (the top of the tree), re-orders and re-eliminates those nodes with the
// cached information of the cliques left below them (the orphans), and hangs the orphans back in.
// Everything below the top is kept as it was: the cost of an update follows what it touches.
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <memory>
#include <vector>

#include "previo/graph/minimum_degree.h"

namespace previo {

// cost(d) = 1/2 d^T H d + g^T d + const, d the steps of `nodes` stacked in that order (distinct nodes);
// H is symmetric, and only its lower triangle is read (the upper one is never looked at). Or, with H
// empty, in low-rank form H = blockdiag(D) - W W^T: D one block per node (its lower triangle read), W
// (dimension x rank). A structureless landmark's Schur complement over n views is of this form with rank
// 3, and O(n) to hold instead of O(n^2).
struct HessianFactor {
  std::vector<int> nodes;
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  std::vector<Eigen::MatrixXd> D = {};
  Eigen::MatrixXd W = {};
};

struct EliminationStats {
  int cliques = 0;      // cliques (re-)eliminated
  int nodes = 0;        // nodes (re-)eliminated
  int factors = 0;      // factors assembled
  int max_dim = 0;      // largest frontal + separator dimension
  int regularized = 0;  // cliques whose frontal block was not positive definite (a small multiple of the
                        // identity was added: a direction no factor determines, see the docs)
};

class BayesTree {
 public:
  // A new node of dimension dim (>= 1); its step is zero until a factor on it has been eliminated.
  int addNode(int dim);
  int numNodes() const { return static_cast<int>(dim_.size()); }
  int dim(int node) const { return dim_.at(node); }

  // Handles stay valid until the factor is removed. Throws std::invalid_argument on an unknown or
  // repeated node, sizes that do not match the nodes, or non-finite values.
  int addFactor(HessianFactor f);
  void replaceFactor(int handle, HessianFactor f);
  void removeFactor(int handle);
  bool hasFactor(int handle) const;

  // Re-eliminates the top of the tree that the changes since the last call touch, with `last` (nodes)
  // eliminated last, in that order, so that they stay in the root (a new keyframe: the next update
  // touches it again, and its marginal is read off the root), and `recent` (nodes the next updates are
  // likely to touch, e.g. the points the new keyframe sees) just before them, as iSAM2 constrains the
  // keys of new factors to the end of its ordering.
  EliminationStats eliminate(const std::vector<int>& last = {}, const std::vector<int>& recent = {});
  // Back-substitution from the root. Re-eliminated cliques are always solved; below them a clique is
  // solved again only if a separator node's step changed by more than `wildfire` (any component), as
  // iSAM2's partial back-substitution; 0 solves the whole tree. Returns the number of nodes solved.
  int solve(double wildfire = 0.0);

  // The current step of a node (the solution of the linear system the factors define).
  const Eigen::VectorXd& step(int node) const { return step_.at(node); }
  // Sets a node's step to zero (after its linearization point moved by the step: its factors are then
  // replaced, which re-eliminates it).
  void clearStep(int node) { step_.at(node).setZero(); }

  // Marginal covariance of the given nodes (stacked in that order), all frontal nodes of one root
  // clique: the inverse of the information the tree holds on them. Throws std::logic_error otherwise,
  // or before eliminate().
  Eigen::MatrixXd rootMarginal(const std::vector<int>& nodes) const;
  // Whether the nodes are frontal nodes of one root clique.
  bool inRoot(const std::vector<int>& nodes) const;

  // Memory: a clique that no update has eliminated in the last `eliminations` calls of eliminate()
  // keeps no separator information (U, u); it is recomputed from its factors and subtrees
  // when an update re-eliminates its parent (a revisit or a relinearization of what no recent update
  // touched: rare, and then it costs the subtree). 0 (the default) keeps it all.
  void setCacheHorizon(int eliminations) { cache_horizon_ = eliminations; }

  int numCliques() const;
  // Values stored by the tree (conditionals, cached separator information and factors), for memory reports.
  std::size_t storedValues() const;

 private:
  // Memory for a clique's eliminated block: allocated uninitialized, and re-used within an update
  // (a block freed with the top of the tree or by a dropped U is taken by a clique eliminated after it).
  struct Block {
    std::unique_ptr<double[]> data;
    std::size_t capacity = 0;
    Block() = default;
    Block(std::unique_ptr<double[]> d, std::size_t n) : data(std::move(d)), capacity(n) {}
    Block(Block&&) = default;
    Block& operator=(Block&&) = default;
    Block(const Block& o) : data(o.capacity ? new double[o.capacity] : nullptr), capacity(o.capacity) {
      std::copy_n(o.data.get(), capacity, data.get());
    }
    Block& operator=(const Block& o) { return *this = Block(o); }
  };
  using BlockView = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
  struct Clique {
    std::vector<int> frontals, separator;  // nodes; frontals in elimination order
    int parent = -1;
    std::vector<int> children;
    // The clique's information after elimination, in place, column-major with leading dimension
    // nf + ns: the conditional R d_f + S d_s = d as L = R^T (the top-left nf x nf, lower triangle) and
    // S^T below it; the information U d_s = u passed to the parent as U (the bottom-right ns x ns, lower
    // triangle). Without U (a leaf, recomputed from its factors when the parent is eliminated again, or
    // beyond the cache horizon) the block holds the first nf columns only. b = (d, u).
    Block block;
    int nf = 0, ns = 0;
    bool has_U = false;
    Eigen::VectorXd b;
    BlockView L() const { return {block.data.get(), nf, nf, Eigen::OuterStride<>(nf + ns)}; }
    BlockView St() const { return {block.data.get() + nf, ns, nf, Eigen::OuterStride<>(nf + ns)}; }
    BlockView U() const {
      return {block.data.get() + static_cast<std::ptrdiff_t>(nf + ns) * nf + nf, ns, ns, Eigen::OuterStride<>(nf + ns)};
    }
    bool holdsU() const { return has_U && ns > 0; }
    std::vector<int> factors;  // handles assembled here
    bool fresh = true;         // re-eliminated since the last solve
    int stamp = 0;             // the eliminate() call that last eliminated it
    bool listed = false;       // in cached_
    bool alive = false;
  };
  struct Factor {
    HessianFactor f;
    int clique = -1;  // where it is assembled; -1: not yet
    bool alive = false;
    bool queued = false;  // in pending_
  };

  void touch(const std::vector<int>& nodes);
  void checkFactor(const HessianFactor& f) const;
  int newClique();
  void eliminateClique(Clique& c, EliminationStats* stats);
  // Recomputes the separator information of clique c whose U was dropped, and of its dropped subtree.
  void restoreSeparatorInformation(int c);
  // Drops U, u of a leaf or of a clique beyond the cache horizon.
  void dropIfNotKept(Clique& c);
  // Lists a clique that holds U, u in cached_ (once), where the horizon finds it.
  void listCached(int c);
  std::vector<int> cached_;  // cliques holding U, u (for the cache horizon)
  int cache_horizon_ = 0;
  int eliminations_ = 0;     // calls of eliminate()

  std::vector<int> dim_;
  std::vector<Eigen::VectorXd> step_;
  std::vector<int> clique_of_;  // clique holding the node as frontal, -1 if none yet
  std::vector<char> touched_;
  std::vector<int> touched_list_;
  std::vector<Factor> factors_;  // handles are not reused
  std::vector<int> pending_;     // factors added or replaced since the last eliminate()
  std::vector<Clique> cliques_;
  std::vector<int> free_cliques_;
  std::vector<int> roots_;
  std::vector<int> order_pos_;  // scratch: elimination position of a node during eliminate()
  std::vector<int> offset_;     // scratch: offset of a node in the clique being assembled
  MinimumDegree ordering_;      // scratch: the ordering of the top (eliminate)
  // Blocks freed during eliminate() for the cliques eliminated after them; at its end, up to twice
  // the size of its largest block stays for the next update (keepSpares).
  std::vector<Block> spare_;
  void keepSpares(std::size_t largest);
  Block takeBlock(std::size_t size);
  void releaseBlock(Block&& b);
  struct Run {
    int src, dst, len;  // scalar offsets in a factor and in the clique, and the length
  };
  std::vector<Run> runs_;  // scratch: runs of consecutive nodes of a factor (eliminateClique)
};

}  // namespace previo

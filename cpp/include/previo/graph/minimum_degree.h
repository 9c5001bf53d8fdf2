// Constrained minimum-degree ordering of the nodes that a Bayes tree update re-eliminates
// (graph/bayes_tree.h; docs/incremental_smoothing.md): exact minimum degree in scalar dimensions on the
// elimination graph, held as one bitset row per node, so that eliminating a node costs its neighbours
// times the row length in words. Nodes are ordered group by group (0 first), the `last` ones at the
// end in their given order, as iSAM2 constrains the keys of new factors to the end of its ordering.
#pragma once
#include <cstdint>
#include <vector>

namespace previo {

class MinimumDegree {
 public:
  // A graph of n nodes with these weights (dimensions) and no edges.
  void reset(const std::vector<int>& weight);
  void addEdge(int a, int b) {
    row(a)[b >> 6] |= std::uint64_t{1} << (b & 63);
    row(b)[a >> 6] |= std::uint64_t{1} << (a & 63);
  }
  // All pairs of the given nodes.
  void addClique(const std::vector<int>& nodes);
  // Eliminates every node: group[i] >= 0 orders node i by minimum degree after the nodes of lower
  // groups; group[i] < 0 marks the `last` nodes, eliminated at the end in the order of `last`. Fills
  // order (nodes by elimination position) and structure[i] (node i's neighbours when it is eliminated:
  // its separator, in no particular order).
  void eliminate(const std::vector<int>& group, const std::vector<int>& last, std::vector<int>* order,
                 std::vector<std::vector<int>>* structure);

 private:
  std::uint64_t* row(int i) { return bits_.data() + static_cast<std::size_t>(i) * words_; }
  long long degree(int i);
  int n_ = 0, words_ = 0;
  std::vector<std::uint64_t> bits_;   // n rows of words_ words
  std::vector<std::uint64_t> masks_;  // one row per distinct weight: the nodes of that weight
  std::vector<int> weights_;          // the distinct weights
};

}  // namespace previo

#include "previo/graph/minimum_degree.h"

#include <algorithm>

namespace previo {

void MinimumDegree::reset(const std::vector<int>& weight) {
  n_ = static_cast<int>(weight.size());
  words_ = (n_ + 63) / 64;
  bits_.assign(static_cast<std::size_t>(n_) * words_, 0);
  weights_.clear();
  for (int w : weight)
    if (std::find(weights_.begin(), weights_.end(), w) == weights_.end()) weights_.push_back(w);
  masks_.assign(weights_.size() * words_, 0);
  for (int i = 0; i < n_; ++i) {
    const std::size_t c = std::find(weights_.begin(), weights_.end(), weight[i]) - weights_.begin();
    masks_[c * words_ + (i >> 6)] |= std::uint64_t{1} << (i & 63);
  }
}

void MinimumDegree::addClique(const std::vector<int>& nodes) {
  for (std::size_t i = 0; i < nodes.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) addEdge(nodes[i], nodes[j]);
}

namespace {

// The bits that row r and mask m share. On x86-64 it is compiled a second time for the POPCNT
// instruction and picked by the CPU at load time (glibc's ifunc; the baseline's popcount is a library call).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__GLIBC__)
__attribute__((target_clones("popcnt", "default")))
#endif
long long sharedBits(const std::uint64_t* r, const std::uint64_t* m, int words) {
  long long k = 0;
  for (int w = 0; w < words; ++w) k += __builtin_popcountll(r[w] & m[w]);
  return k;
}

}  // namespace

long long MinimumDegree::degree(int i) {
  const std::uint64_t* r = row(i);
  long long d = 0;
  for (std::size_t c = 0; c < weights_.size(); ++c)
    d += sharedBits(r, masks_.data() + c * words_, words_) * weights_[c];
  return d;
}

void MinimumDegree::eliminate(const std::vector<int>& group, const std::vector<int>& last, std::vector<int>* order,
                              std::vector<std::vector<int>>* structure) {
  std::vector<long long> deg(n_);
  for (int i = 0; i < n_; ++i) deg[i] = degree(i);
  std::vector<char> done(n_, 0);
  const int groups = group.empty() ? 0 : *std::max_element(group.begin(), group.end()) + 1;
  order->clear();
  structure->assign(n_, {});
  std::size_t next_last = 0;
  std::vector<int> nbrs;
  for (int step = 0; step < n_; ++step) {
    int pick = -1;
    for (int level = 0; level < groups && pick < 0; ++level)
      for (int i = 0; i < n_; ++i)
        if (!done[i] && group[i] == level && (pick < 0 || deg[i] < deg[pick])) pick = i;
    if (pick < 0) pick = last[next_last++];
    done[pick] = 1;
    order->push_back(pick);
    nbrs.clear();
    std::uint64_t* rp = row(pick);
    for (int w = 0; w < words_; ++w)
      for (std::uint64_t x = rp[w]; x; x &= x - 1) nbrs.push_back(w * 64 + __builtin_ctzll(x));
    (*structure)[pick] = nbrs;
    // The neighbours become a clique: each takes the others, and loses the eliminated node.
    for (int u : nbrs) {
      std::uint64_t* ru = row(u);
      for (int w = 0; w < words_; ++w) ru[w] |= rp[w];
      ru[u >> 6] &= ~(std::uint64_t{1} << (u & 63));
      ru[pick >> 6] &= ~(std::uint64_t{1} << (pick & 63));
      deg[u] = degree(u);
    }
    std::fill(rp, rp + words_, 0);
  }
}

}  // namespace previo

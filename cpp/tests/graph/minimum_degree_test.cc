// The constrained minimum-degree ordering of a Bayes tree update (graph/minimum_degree.h).
#include "previo/graph/minimum_degree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace previo {
namespace {

std::vector<int> sorted(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  return v;
}

TEST(MinimumDegree, EliminatesTheLeavesOfAStarFirstUnlessTheyAreConstrained) {
  MinimumDegree md;
  std::vector<int> order;
  std::vector<std::vector<int>> structure;
  md.reset({1, 1, 1, 1, 1});
  for (int leaf = 1; leaf < 5; ++leaf) md.addEdge(0, leaf);
  md.eliminate({0, 0, 0, 0, 0}, {}, &order, &structure);
  // Leaves (degree 1) before the centre (degree 4, down to 1 with one leaf left): no fill.
  EXPECT_EQ((std::vector<int>(order.begin(), order.begin() + 3)), (std::vector<int>{1, 2, 3}));
  for (int i = 0; i < 5; ++i) EXPECT_LE(structure[i].size(), 1u);

  md.reset({1, 1, 1, 1, 1});
  md.addClique({0, 1});
  md.addClique({0, 2});
  md.addClique({0, 3});
  md.addClique({0, 4});
  md.eliminate({0, 1, 1, 1, 1}, {}, &order, &structure);
  EXPECT_EQ(order.front(), 0);  // group 0 first: the leaves become a clique
  EXPECT_EQ(sorted(structure[0]), (std::vector<int>{1, 2, 3, 4}));
  EXPECT_EQ(structure[order[1]].size(), 3u);
}

TEST(MinimumDegree, CountsDegreesInScalarDimensionsAndPutsTheLastNodesLastInTheirOrder) {
  MinimumDegree md;
  std::vector<int> order;
  std::vector<std::vector<int>> structure;
  md.reset({3, 9, 3});  // a path a - b - c: degrees 9, 6, 9
  md.addClique({0, 1});
  md.addClique({1, 2});
  md.eliminate({0, 0, 0}, {}, &order, &structure);
  EXPECT_EQ(order.front(), 1);
  EXPECT_EQ(sorted(structure[1]), (std::vector<int>{0, 2}));

  md.reset({3, 9, 3});
  md.addClique({0, 1});
  md.addClique({1, 2});
  md.eliminate({-1, 0, -1}, {2, 0}, &order, &structure);
  EXPECT_EQ(order, (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(structure[2], std::vector<int>{0});
  EXPECT_TRUE(structure[0].empty());
}

TEST(MinimumDegree, OrdersAChainLongerThanAWordWithoutFill) {
  const int n = 130;  // three words per row
  MinimumDegree md;
  md.reset(std::vector<int>(n, 6));
  for (int i = 0; i + 1 < n; ++i) md.addEdge(i, i + 1);
  std::vector<int> order;
  std::vector<std::vector<int>> structure;
  md.eliminate(std::vector<int>(n, 0), {}, &order, &structure);
  ASSERT_EQ(order.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(sorted(order), [&] {
    std::vector<int> all(n);
    for (int i = 0; i < n; ++i) all[i] = i;
    return all;
  }());
  for (int i = 0; i < n; ++i) EXPECT_LE(structure[i].size(), 1u);  // a chain eliminated from its ends
}

}  // namespace
}  // namespace previo

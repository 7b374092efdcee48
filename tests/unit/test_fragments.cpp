#include <gtest/gtest.h>

#include <stdexcept>

#include "powdem/analysis/fragments.hpp"

using namespace powdem::analysis;

TEST(Fragments, ChainsRingsAndIsolatedNodes) {
  // 0-1-2 chain, 3-4-5-3 ring (a redundant edge), 6 isolated, 7-8 pair, 9 isolated.
  const std::vector<Edge> e{{0, 1}, {1, 2}, {3, 4}, {4, 5}, {5, 3}, {8, 7}};
  const FragmentStats s = find_fragments(10, e, 2);
  EXPECT_EQ(s.count_all, 5u);
  EXPECT_EQ(s.count_significant, 3u);
  EXPECT_EQ(s.sizes, (std::vector<std::size_t>{3, 3, 2, 1, 1}));
  EXPECT_EQ(s.largest, 3u);
  EXPECT_DOUBLE_EQ(s.largest_fraction, 0.3);
  const FragmentStats s3 = find_fragments(10, e, 3);
  EXPECT_EQ(s3.count_significant, 2u);
}

TEST(Fragments, LabelsFollowLowestNode) {
  const auto l = component_labels(5, {{4, 2}, {0, 3}});
  EXPECT_EQ(l, (std::vector<std::size_t>{0, 1, 2, 0, 2}));
}

TEST(Fragments, FullyConnectedAndEmpty) {
  std::vector<Edge> e;
  for (std::size_t i = 1; i < 100; ++i) e.emplace_back(i - 1, i);
  const FragmentStats s = find_fragments(100, e, 10);
  EXPECT_EQ(s.count_all, 1u);
  EXPECT_EQ(s.largest_fraction, 1.0);
  const FragmentStats none = find_fragments(0, {});
  EXPECT_EQ(none.count_all, 0u);
  EXPECT_EQ(none.largest, 0u);
}

TEST(Fragments, OutOfRangeEdgeThrows) {
  EXPECT_THROW(find_fragments(3, {{0, 3}}), std::invalid_argument);
}

TEST(Fragments, UnionFindAgreesWithBruteForce) {
  // Random graph: compare the component count with a breadth-first search.
  const std::size_t n = 300;
  std::vector<Edge> e;
  std::uint64_t st = 12345;
  auto next = [&] { st = st * 6364136223846793005ULL + 1442695040888963407ULL; return st >> 33; };
  for (int k = 0; k < 250; ++k) e.emplace_back(next() % n, next() % n);
  std::vector<std::vector<std::size_t>> adj(n);
  for (auto [a, b] : e) { adj[a].push_back(b); adj[b].push_back(a); }
  std::vector<int> seen(n, 0);
  std::size_t comps = 0, biggest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (seen[i]) continue;
    ++comps;
    std::vector<std::size_t> stack{i};
    seen[i] = 1;
    std::size_t size = 0;
    while (!stack.empty()) {
      const std::size_t v = stack.back(); stack.pop_back(); ++size;
      for (auto w : adj[v]) if (!seen[w]) { seen[w] = 1; stack.push_back(w); }
    }
    biggest = std::max(biggest, size);
  }
  const FragmentStats s = find_fragments(n, e);
  EXPECT_EQ(s.count_all, comps);
  EXPECT_EQ(s.largest, biggest);
  std::size_t total = 0;
  for (auto k : s.sizes) total += k;
  EXPECT_EQ(total, n);
}

TEST(Fragments, CoordinationNumbers) {
  // A star around node 0 plus a self-edge that must not count.
  const auto z = coordination_numbers(5, {{0, 1}, {2, 0}, {0, 3}, {4, 4}});
  EXPECT_EQ(z, (std::vector<double>{3, 1, 1, 1, 0}));
  EXPECT_THROW(coordination_numbers(2, {{0, 2}}), std::invalid_argument);
}

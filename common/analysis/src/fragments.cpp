#include "powdem/analysis/fragments.hpp"

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <string>

namespace powdem::analysis {

UnionFind::UnionFind(std::size_t n) : parent_(n), size_(n, 1) {
  for (std::size_t i = 0; i < n; ++i) parent_[i] = i;
}

std::size_t UnionFind::find(std::size_t i) {
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];  // path halving
    i = parent_[i];
  }
  return i;
}

bool UnionFind::unite(std::size_t a, std::size_t b) {
  a = find(a);
  b = find(b);
  if (a == b) return false;
  if (size_[a] < size_[b]) std::swap(a, b);
  parent_[b] = a;
  size_[a] += size_[b];
  return true;
}

namespace {
UnionFind build(std::size_t n, const std::vector<Edge>& edges) {
  UnionFind uf(n);
  for (const auto& [a, b] : edges) {
    if (a >= n || b >= n) {
      throw std::invalid_argument("fragments: edge (" + std::to_string(a) + ", " + std::to_string(b) +
                                  ") names a node outside 0.." + std::to_string(n == 0 ? 0 : n - 1));
    }
    uf.unite(a, b);
  }
  return uf;
}
}  // namespace

std::vector<std::size_t> component_labels(std::size_t n, const std::vector<Edge>& edges) {
  UnionFind uf = build(n, edges);
  constexpr std::size_t unset = static_cast<std::size_t>(-1);
  std::vector<std::size_t> label_of_root(n, unset);
  std::vector<std::size_t> labels(n);
  std::size_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t root = uf.find(i);
    if (label_of_root[root] == unset) label_of_root[root] = next++;
    labels[i] = label_of_root[root];
  }
  return labels;
}

std::vector<double> coordination_numbers(std::size_t n, const std::vector<Edge>& edges) {
  std::vector<double> z(n, 0.0);
  for (const auto& [a, b] : edges) {
    if (a >= n || b >= n) {
      throw std::invalid_argument("coordination_numbers: edge (" + std::to_string(a) + ", " + std::to_string(b) +
                                  ") names a node outside the " + std::to_string(n) + " particles");
    }
    if (a == b) continue;
    z[a] += 1.0;
    z[b] += 1.0;
  }
  return z;
}

FragmentStats find_fragments(std::size_t n, const std::vector<Edge>& edges, std::size_t min_size) {
  UnionFind uf = build(n, edges);
  FragmentStats s;
  s.node_count = n;
  s.min_size = std::max<std::size_t>(min_size, 1);
  for (std::size_t i = 0; i < n; ++i) {
    if (uf.find(i) == i) s.sizes.push_back(uf.size_of(i));
  }
  std::sort(s.sizes.begin(), s.sizes.end(), std::greater<>());
  s.count_all = s.sizes.size();
  s.count_significant = static_cast<std::size_t>(
      std::count_if(s.sizes.begin(), s.sizes.end(), [&](std::size_t k) { return k >= s.min_size; }));
  s.largest = s.sizes.empty() ? 0 : s.sizes.front();
  s.largest_fraction = n == 0 ? 0.0 : static_cast<double>(s.largest) / static_cast<double>(n);
  return s;
}

}  // namespace powdem::analysis

#pragma once
// Fragments of a crushed sample: connected components of the particles, the edges being the
// pairs that still hold together (intact bridges, or touching contacts, as the caller
// chooses). Union-find with path halving and union by size: O(E alpha(N)).
#include <cstddef>
#include <utility>
#include <vector>

namespace powdem::analysis {

using Edge = std::pair<std::size_t, std::size_t>;

// Disjoint sets over 0..n-1.
class UnionFind {
 public:
  explicit UnionFind(std::size_t n);
  std::size_t find(std::size_t i);
  // Returns true if a and b were in different sets.
  bool unite(std::size_t a, std::size_t b);
  std::size_t size_of(std::size_t i) { return size_[find(i)]; }
  std::size_t node_count() const { return parent_.size(); }

 private:
  std::vector<std::size_t> parent_;
  std::vector<std::size_t> size_;
};

struct FragmentStats {
  std::size_t node_count = 0;
  std::vector<std::size_t> sizes;      // every component's size, descending (isolated nodes are size 1)
  std::size_t count_all = 0;           // number of components
  std::size_t min_size = 1;            // threshold used for "significant"
  std::size_t count_significant = 0;   // components with size >= min_size
  std::size_t largest = 0;             // size of the largest component (0 if n == 0)
  double largest_fraction = 0.0;       // largest / node_count (0 if n == 0)
};

// Component label per node: labels are 0..count-1 in order of each component's lowest node.
// Throws std::invalid_argument if an edge names a node >= n.
std::vector<std::size_t> component_labels(std::size_t n, const std::vector<Edge>& edges);

// Number of edges at each node (coordination number Z of each particle when the edges are
// the contacts or bridges); a repeated edge counts twice, a self-edge (i, i) not at all.
// Throws std::invalid_argument if an edge names a node >= n.
std::vector<double> coordination_numbers(std::size_t n, const std::vector<Edge>& edges);

// Component sizes and counts; components smaller than min_size particles are counted in
// count_all but not in count_significant (min_size = 0 or 1: every component is significant).
FragmentStats find_fragments(std::size_t n, const std::vector<Edge>& edges, std::size_t min_size = 1);

}  // namespace powdem::analysis

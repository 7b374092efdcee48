#pragma once
// Portable random numbers: the same seed gives the same stream on every platform and
// standard library (std::uniform_real_distribution is implementation-defined).
#include <cstdint>
#include <random>

namespace powdem::scene {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(splitmix64(seed)) {}
  double uniform() { return double(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
 private:
  std::mt19937_64 engine_;
};

}  // namespace powdem::scene

#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace powdem::dem {

using Vec3 = Eigen::Vector3d;
inline constexpr double pi = 3.14159265358979323846;

// A run that cannot go on: NaN/inf, a particle leaving the domain, an overlap beyond the
// guard. what() names the step, the particles and the quantity.
struct NumericalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Which guard stopped a run (guard_kind.cpp reads it off the engine's own messages): an
// overlap between two particles or with a platen beyond Guards::max_overlap, a non-finite
// position or velocity (a blow-up), a particle leaving the open domain (fast, or with
// freezing off), a periodic cell shorter than two cut-offs.
enum class GuardKind { PairOverlap, PlatenOverlap, NonFinite, LeftDomain, CellTooSmall, Other };
GuardKind guard_kind(const NumericalError& e);
// "pair_overlap", "platen_overlap", "non_finite", "left_domain", "cell_too_small", "other"
// (the names result.json's stopped_by.guard uses).
const char* guard_name(GuardKind kind);
// The step in the message ("step N: ..."), or -1.
long long guard_step(const NumericalError& e);

// Flush denormal numbers to zero in the calling thread (MXCSR FTZ and DAZ). Stress-free
// bridges far from a loaded platen see wave tails decaying into the denormal range, where
// arithmetic is ~100x slower; values below 1e-308 are physically zero. Deterministic: the
// same in every thread. Called at the start of every parallel region of the engine.
inline void flush_denormals() {
#if defined(__SSE__)
  _mm_setcsr(_mm_getcsr() | 0x8040);
#endif
}

// Stable pair key (lower id, higher id): contact history survives neighbour-list rebuilds.
inline std::uint64_t pair_key(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

}  // namespace powdem::dem

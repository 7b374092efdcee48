// The guard behind a NumericalError, from the messages the engine writes (forces.cpp,
// neighbour.cpp, system.cpp); Guards.* tests tie each message to its kind.
#include <cstdlib>
#include <cstring>
#include "powdem/dem/types.hpp"

namespace powdem::dem {

GuardKind guard_kind(const NumericalError& e) {
  const char* m = e.what();
  if (std::strstr(m, "exceeds the guard")) return std::strstr(m, "platen") ? GuardKind::PlatenOverlap : GuardKind::PairOverlap;
  if (std::strstr(m, "is not finite")) return GuardKind::NonFinite;
  if (std::strstr(m, "left the domain")) return GuardKind::LeftDomain;
  if (std::strstr(m, "periodic cell too small")) return GuardKind::CellTooSmall;
  return GuardKind::Other;
}

const char* guard_name(GuardKind kind) {
  switch (kind) {
    case GuardKind::PairOverlap: return "pair_overlap";
    case GuardKind::PlatenOverlap: return "platen_overlap";
    case GuardKind::NonFinite: return "non_finite";
    case GuardKind::LeftDomain: return "left_domain";
    case GuardKind::CellTooSmall: return "cell_too_small";
    case GuardKind::Other: break;
  }
  return "other";
}

long long guard_step(const NumericalError& e) {
  const char* m = e.what();
  if (std::strncmp(m, "step ", 5) != 0) return -1;
  char* end = nullptr;
  const long long s = std::strtoll(m + 5, &end, 10);
  return end != m + 5 && *end == ':' ? s : -1;
}

}  // namespace powdem::dem

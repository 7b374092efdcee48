#pragma once
// The simulation box: open space (with a bounding region a particle must not leave) or an
// orthogonal periodic cell, per axis, whose lengths may change with time (imposed
// homogeneous strain, for closed-die compaction).
#include <array>
#include "powdem/dem/types.hpp"

namespace powdem::dem {

struct Domain {
  Vec3 lo = Vec3::Constant(-1.0);     // lower corner (periodic cell, or open bounding region)
  Vec3 hi = Vec3::Constant(1.0);      // upper corner
  std::array<bool, 3> periodic{false, false, false};

  bool any_periodic() const { return periodic[0] || periodic[1] || periodic[2]; }
  Vec3 lengths() const { return hi - lo; }

  // Minimum-image separation b - a (positions stay within half a cell of it between
  // wraps, so one conditional correction per axis is enough).
  Vec3 separation(const Vec3& a, const Vec3& b) const {
    Vec3 d = b - a;
    for (int k = 0; k < 3; ++k) {
      if (!periodic[k]) continue;
      const double L = hi[k] - lo[k];
      if (d[k] > 0.5 * L) d[k] -= L;
      else if (d[k] < -0.5 * L) d[k] += L;
    }
    return d;
  }

  // Wrap a position into the periodic cell (no-op on open axes).
  void wrap(Vec3& x) const {
    for (int k = 0; k < 3; ++k) {
      if (!periodic[k]) continue;
      const double L = hi[k] - lo[k];
      while (x[k] >= hi[k]) x[k] -= L;
      while (x[k] < lo[k]) x[k] += L;
    }
  }

  bool inside(const Vec3& x) const {
    for (int k = 0; k < 3; ++k)
      if (!periodic[k] && (x[k] < lo[k] || x[k] > hi[k])) return false;
    return true;
  }
};

}  // namespace powdem::dem

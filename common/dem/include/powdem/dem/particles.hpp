#pragma once
// Particles as a structure of arrays (SI units). Indices are stable ids: the engine never
// reorders particles, so index == id for the lifetime of a System.
#include <vector>
#include "powdem/dem/types.hpp"

namespace powdem::dem {

struct Particles {
  std::vector<Vec3> x;      // position, m
  std::vector<Vec3> v;      // velocity, m/s
  std::vector<Vec3> w;      // angular velocity, rad/s
  std::vector<Vec3> f;      // force, N
  std::vector<Vec3> t;      // torque, N m
  std::vector<double> r;    // radius, m
  std::vector<double> m;    // (scaled) mass, kg
  std::vector<double> inv_m;
  std::vector<double> inv_I;  // 1 / (2/5 m r^2), scaled like the mass

  std::size_t size() const { return x.size(); }

  void add(const Vec3& pos, double radius, double mass) {
    x.push_back(pos);
    v.push_back(Vec3::Zero());
    w.push_back(Vec3::Zero());
    f.push_back(Vec3::Zero());
    t.push_back(Vec3::Zero());
    r.push_back(radius);
    m.push_back(mass);
    inv_m.push_back(1.0 / mass);
    inv_I.push_back(1.0 / (0.4 * mass * radius * radius));
  }

  // Spheres of density rho; masses and inertias multiplied by mass_scaling.
  static Particles spheres(const std::vector<Vec3>& pos, const std::vector<double>& radius,
                           double rho, double mass_scaling) {
    Particles p;
    p.x.reserve(pos.size());
    for (std::size_t k = 0; k < pos.size(); ++k) {
      const double R = radius[k];
      p.add(pos[k], R, mass_scaling * rho * 4.0 / 3.0 * pi * R * R * R);
    }
    return p;
  }
};

}  // namespace powdem::dem

#include "powdem/scene/compact_measure.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace powdem::scene {

using dem::Vec3;

LocalDensity local_density(const std::vector<Vec3>& x, const std::vector<double>& r, const Vec3& box, int subcells,
                           double voxel) {
  LocalDensity out;
  out.subcells = subcells;
  if (subcells < 1 || !(voxel > 0.0) || x.empty()) return out;
  std::array<long, 3> nv{};
  Vec3 h;
  for (int a = 0; a < 3; ++a) {
    const long per_sub = std::max(1L, long(std::ceil(box[a] / (subcells * voxel))));
    nv[a] = per_sub * subcells;
    h[a] = box[a] / double(nv[a]);
  }
  std::vector<std::uint8_t> solid(static_cast<std::size_t>(nv[0] * nv[1] * nv[2]), 0);
  auto wrapi = [](long i, long n) { return ((i % n) + n) % n; };
  for (std::size_t p = 0; p < x.size(); ++p) {
    const double R = r[p], R2 = R * R;
    std::array<long, 3> lo{}, hi{};
    for (int a = 0; a < 3; ++a) {
      // voxel centres (i + 0.5) h within [x - R, x + R]
      lo[a] = long(std::ceil((x[p][a] - R) / h[a] - 0.5));
      hi[a] = long(std::floor((x[p][a] + R) / h[a] - 0.5));
    }
    for (long k = lo[2]; k <= hi[2]; ++k) {
      const double dz = (k + 0.5) * h[2] - x[p][2];
      const double rz = R2 - dz * dz;
      if (rz < 0.0) continue;
      const std::size_t kk = std::size_t(wrapi(k, nv[2]));
      for (long j = lo[1]; j <= hi[1]; ++j) {
        const double dy = (j + 0.5) * h[1] - x[p][1];
        const double ry = rz - dy * dy;
        if (ry < 0.0) continue;
        const std::size_t jj = std::size_t(wrapi(j, nv[1]));
        // the x range of voxel centres inside the sphere on this row
        const double half = std::sqrt(ry);
        const long i0 = long(std::ceil((x[p][0] - half) / h[0] - 0.5));
        const long i1 = long(std::floor((x[p][0] + half) / h[0] - 0.5));
        for (long i = i0; i <= i1; ++i) solid[(kk * nv[1] + jj) * nv[0] + std::size_t(wrapi(i, nv[0]))] = 1;
      }
    }
  }
  const int S = subcells;
  std::vector<double> count(std::size_t(S) * S * S, 0.0);
  const long per_x = nv[0] / S, per_y = nv[1] / S, per_z = nv[2] / S;
  for (long k = 0; k < nv[2]; ++k)
    for (long j = 0; j < nv[1]; ++j) {
      const std::size_t row = (std::size_t(k) * nv[1] + j) * nv[0];
      const std::size_t base = (std::size_t(k / per_z) * S + std::size_t(j / per_y)) * S;
      for (long i = 0; i < nv[0]; ++i)
        if (solid[row + i]) count[base + std::size_t(i / per_x)] += 1.0;
    }
  const double per_cell = double(per_x) * per_y * per_z;
  double sum = 0.0, sum2 = 0.0;
  out.min = 1.0;
  out.max = 0.0;
  for (double c : count) {
    const double phi = c / per_cell;
    sum += phi;
    sum2 += phi * phi;
    out.min = std::min(out.min, phi);
    out.max = std::max(out.max, phi);
  }
  const double m = sum / double(count.size());
  out.mean = m;
  out.cv = m > 0.0 ? std::sqrt(std::max(0.0, sum2 / double(count.size()) - m * m)) / m : 0.0;
  return out;
}

void axial_force_profile(const std::vector<Vec3>& x, const std::vector<Vec3>& f, double Lz, int planes,
                         std::vector<double>& G) {
  G.assign(std::size_t(std::max(planes, 1)), 0.0);
  if (planes < 1) return;
  std::vector<double> bin(std::size_t(planes), 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    double z = x[i].z() - Lz * std::floor(x[i].z() / Lz);
    long m = long(z / Lz * planes);
    m = std::clamp(m, 0L, long(planes) - 1);
    bin[std::size_t(m)] += f[i].z();
  }
  for (int m = 1; m < planes; ++m) G[std::size_t(m)] = G[std::size_t(m) - 1] + bin[std::size_t(m) - 1];
}

}  // namespace powdem::scene

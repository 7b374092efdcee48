#include "powdem/scene/packing.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include "powdem/dem/system.hpp"
#include "powdem/scene/geometry.hpp"
#include "powdem/scene/random.hpp"

namespace powdem::scene {

using dem::Vec3;

std::string packing_key(const PackingSpec& s) {
  std::ostringstream os;
  os.precision(6);
  // Bump the version whenever the algorithm or the engine changes the packing it makes:
  // cached packings of an older version are then not reused. (v3: the engine computes
  // its 3-vector arithmetic in scalar code since issue 12, which changes the last bits;
  // v4: particles sum their pair terms in descending pair order, issue 12, docs/BENCHMARKS.md.)
  os << "packing-v4-n" << s.particles << "-s" << s.spread << "-seed" << s.seed << "-mu" << s.friction
     << "-p" << s.pressure << "-phi0" << s.initial_fraction;
  return os.str();
}

namespace {

// Random sequential addition in a periodic cube, with a cell grid for overlap checks.
void random_gas(const PackingSpec& spec, Rng& rng, double L, std::vector<Vec3>& x, std::vector<double>& r) {
  const int N = spec.particles;
  const double d_max = 1.0 + spec.spread;
  const int nc = std::max(1, int(L / d_max));
  const double cs = L / nc;
  std::vector<std::vector<int>> cells(std::size_t(nc) * nc * nc);
  auto cell = [&](double v) { return std::min(nc - 1, int(v / cs)); };
  x.clear();
  x.reserve(N);
  for (int i = 0; i < N; ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const Vec3 p(rng.uniform() * L, rng.uniform() * L, rng.uniform() * L);
      const int cx = cell(p.x()), cy = cell(p.y()), cz = cell(p.z());
      bool ok = true;
      for (int dz = -1; dz <= 1 && ok; ++dz)
        for (int dy = -1; dy <= 1 && ok; ++dy)
          for (int dx = -1; dx <= 1 && ok; ++dx) {
            const int qx = (cx + dx + nc) % nc, qy = (cy + dy + nc) % nc, qz = (cz + dz + nc) % nc;
            for (int j : cells[(std::size_t(qz) * nc + qy) * nc + qx]) {
              Vec3 d = x[j] - p;
              for (int k = 0; k < 3; ++k) d[k] -= L * std::round(d[k] / L);
              const double rr = r[j] + r[i];
              if (d.squaredNorm() < rr * rr) { ok = false; break; }
            }
          }
      if (!ok) continue;
      x.push_back(p);
      cells[(std::size_t(cz) * nc + cy) * nc + cx].push_back(i);
      placed = true;
    }
    if (!placed) throw std::runtime_error("random gas: could not place particle " + std::to_string(i));
  }
}

double solid_volume(const std::vector<double>& r) {
  double v = 0.0;
  for (double ri : r) v += 4.0 / 3.0 * dem::pi * ri * ri * ri;
  return v;
}

}  // namespace

Packing make_packing(const PackingSpec& spec, const PackingProgress& progress) {
  if (spec.particles < 2) throw std::invalid_argument("packing: particles must be >= 2");
  const auto t0 = std::chrono::steady_clock::now();
  Rng rng(spec.seed);
  const int N = spec.particles;
  std::vector<double> r(N);
  for (auto& ri : r) ri = 0.5 * (1.0 + spec.spread * (2.0 * rng.uniform() - 1.0));
  const double Vs = solid_volume(r);
  double L = std::cbrt(Vs / spec.initial_fraction);
  std::vector<Vec3> x;
  random_gas(spec, rng, L, x, r);

  // Dimensionless material: E = 1, unit density; damping removes the kinetic energy of
  // the gas without touching the static contact forces.
  dem::Material mat;
  mat.E = 1.0;
  mat.nu = 0.3;
  mat.w = 0.0;
  mat.mu = spec.friction;
  mat.damping = 0.3;
  dem::Domain dom;
  dom.lo = Vec3::Zero();
  dom.hi = Vec3::Constant(L);
  dom.periodic = {true, true, true};
  auto parts = dem::Particles::spheres(x, r, 1.0, 1.0);
  dem::System sys(std::move(parts), dom, mat, dem::Physics{false, spec.friction > 0, false, true}, 0.1);
  const double t_c = sys.contact_time(dem::PlatenContact::Excluded, 1e-3);
  const double dt = 0.2 * t_c;
  sys.set_time_step(dt);

  // Compression at a constant strain rate (fast while a dilute gas, fraction < 0.45)
  // until the virial pressure first reaches the target: the frictional network has then
  // jammed. The cell is then held and the packing relaxes (2000 steps).
  const double p_target = spec.pressure * mat.E;
  const double rate_fast = 1e-3 / t_c, rate_slow = 1e-4 / t_c, phi_switch = 0.5;
  // Jamming overshoots the target (overlaps of a few % of d); the cell then expands
  // slowly until the pressure is back at the target, and the packing relaxes 1000 steps.
  enum class Phase { Compress, Expand, Hold } phase = Phase::Compress;
  long long held = 0;
  double p = 0.0;
  // The steps in one System::run_while (one parallel region for all of them): the cell's
  // size is set before each step, the phase decided after it.
  long long step = 0;
  double fraction = 0.0;
  const auto before_step = [&] {
    fraction = Vs / (L * L * L);
    double rate = 0.0;
    if (phase == Phase::Compress) rate = fraction < phi_switch ? rate_fast : rate_slow;
    else if (phase == Phase::Expand) rate = -rate_slow;
    else ++held;
    if (rate != 0.0) {
      L *= 1.0 - rate * dt;
      sys.set_box(Vec3::Zero(), Vec3::Constant(L));
    }
  };
  const auto after_step = [&]() -> bool {
    if (progress && step % 5000 == 0) progress(fraction, step);
    if (!(phase == Phase::Hold || fraction < phi_switch || step % 10 != 0)) {
      p = sys.virial_stress(L * L * L).trace() / 3.0;
      if (phase == Phase::Compress && p >= p_target) {
        const auto e = sys.energies();  // a static network, not a colliding gas
        if (e.kinetic < 0.01 * e.elastic) phase = Phase::Expand;
      } else if (phase == Phase::Expand && p <= p_target) {
        phase = Phase::Hold;
      }
    }
    ++step;
    if (!(step < 2'000'000 && held < 1000)) return false;
    before_step();
    return true;
  };
  before_step();
  sys.run_while(after_step);

  Packing out;
  out.L = L;
  out.x = sys.particles().x;
  out.r = r;
  // The jammed network carries small elastic overlaps: turned into point contacts (gaps of
  // 1e-7 d) until no overlap exceeds 1e-6 of a diameter.
  limit_overlaps(out.x, out.r, OverlapLimit{0.0, 1e-7, 1e-6, 2000}, L);
  out.fraction = Vs / (L * L * L);
  out.steps = sys.step_count();
  // Overlaps and contacts over every pair of the final positions.
  double max_ov = 0.0;
  long long contacts = 0;
  for (const auto& gp : near_pairs(out.x, out.r, 1e-4, L)) {
    max_ov = std::max(max_ov, -gp.gap);
    ++contacts;
  }
  out.max_overlap = max_ov;
  out.coordination = 2.0 * double(contacts) / N;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace powdem::scene

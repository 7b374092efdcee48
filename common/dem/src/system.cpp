// Velocity Verlet (kick-drift-kick) for translation and rotation of spheres, the numerical
// guards, and the System's observers.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <omp.h>
#include "impl.hpp"

namespace powdem::dem {

namespace {
ThreadPolicy default_thread_policy;
}  // namespace

void set_default_thread_policy(const ThreadPolicy& policy) { default_thread_policy = policy; }

System::System(Particles particles, Domain domain, Material material, Physics physics, double skin,
               Guards guards)
    : impl_(std::make_unique<Impl>()) {
  auto& s = *impl_;
  s.tuner.adaptive = default_thread_policy.adaptive;
  s.particles = std::move(particles);
  s.domain = domain;
  s.material = material;
  s.model = ContactModel(material);
  s.physics = physics;
  s.skin = skin;
  s.guards = guards;
  if (skin <= 0.0) throw std::invalid_argument("neighbour skin must be > 0");
  s.history.bonds = physics.bonds;
  s.frozen.assign(s.particles.size(), 0);
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    if (!(s.particles.r[i] > 0.0) || !(s.particles.m[i] > 0.0))
      throw std::invalid_argument("particle " + std::to_string(i) + " has a non-positive radius or mass");
}
System::~System() = default;
System::System(System&&) noexcept = default;
System& System::operator=(System&&) noexcept = default;

double System::contact_time(PlatenContact platen_contact, double h_ref_over_R) const {
  const auto& s = *impl_;
  double m_min = std::numeric_limits<double>::max(), r_max = 0.0, r_min = m_min;
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    m_min = std::min(m_min, s.particles.m[i]);
    r_max = std::max(r_max, s.particles.r[i]);
    r_min = std::min(r_min, s.particles.r[i]);
  }
  const ContactModel& c = s.model;
  // Effective stiffness per unit of the lightest mass: pair contacts see the reduced mass
  // (factor 2), tangential springs the rotational coupling 1/m + R^2/I = 3.5/m.
  const double R_pair = 0.5 * r_max;
  const double h = h_ref_over_R * r_max;
  const double a_pair = std::sqrt(R_pair * h);
  double k_eff = 2.0 * c.pair_normal.stiffness(a_pair);
  if (s.physics.friction) k_eff = std::max(k_eff, 2.0 * 3.5 * c.pair_tangential.stiffness(a_pair));
  if (platen_contact == PlatenContact::Included) {
    const double a = std::sqrt(r_max * h);
    k_eff = std::max(k_eff, c.platen_normal.stiffness(a));
    if (s.physics.friction) k_eff = std::max(k_eff, c.platen_tangential_coupled * a);
  }
  if (s.physics.bonds) {
    const SolidBridge& b = c.bridge;
    k_eff = std::max(k_eff, 2.0 * b.k_N(R_pair));
    k_eff = std::max(k_eff, 2.0 * 3.5 * b.k_T(R_pair));
    // rotational: k / I with I = 0.4 m r^2
    k_eff = std::max(k_eff, 2.0 * b.k_bend(R_pair) / (0.4 * r_min * r_min));
    k_eff = std::max(k_eff, 2.0 * b.k_twist(R_pair) / (0.4 * r_min * r_min));
  }
  return std::sqrt(m_min / k_eff);
}

void System::set_time_step(double dt) {
  impl_->drift_bound_valid = false;  // (Impl::drift_bound_d2)
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("time step must be finite and > 0");
  impl_->dt = dt;
}
double System::time_step() const { return impl_->dt; }

int System::add_platen(const Platen& pl) {
  auto& s = *impl_;
  s.platens.push_back(pl);
  s.platens.back().normal.normalize();
  const std::size_t N = s.particles.size();
  PlatenContacts c;
  c.tangential.assign(N, Vec3::Zero());
  c.force.assign(N, Vec3::Zero());
  c.torque.assign(N, Vec3::Zero());
  c.touching.assign(N, 0);
  s.platen_contacts.push_back(std::move(c));
  return int(s.platens.size()) - 1;
}
const std::vector<Platen>& System::platens() const { return impl_->platens; }
void System::set_platen_velocity(int q, const Vec3& velocity) {
  auto& s = *impl_;
  if (q < 0 || std::size_t(q) >= s.platens.size()) throw std::out_of_range("no platen " + std::to_string(q));
  s.platens[std::size_t(q)].velocity = velocity;
}

std::size_t System::bond_touching_pairs(double gap_tol) {
  auto& s = *impl_;
  if (!s.physics.bonds) throw std::logic_error("bond_touching_pairs needs Physics::bonds");
  s.build();
  std::size_t count = 0;
  for (std::size_t k = 0; k < s.pairs.size(); ++k) {
    const auto i = s.pairs.i[k], j = s.pairs.j[k];
    const double d = std::sqrt(s.domain.separation(s.particles.x[i], s.particles.x[j]).squaredNorm());
    if (d - (s.particles.r[i] + s.particles.r[j]) < gap_tol) {
      s.history.form_bridge(k, d);
      ++count;
    }
  }
  return count;
}

namespace {
void check_not_in_after_each(const System::Impl& s, const char* what) {
  if (s.in_after_each) throw std::logic_error(std::string(what) + " called from inside run_while's after_each");
}
}  // namespace

bool StepLoop::next(System::Impl& s, int threads, bool rebuilt) {
  s.tuner.record(threads, steady_seconds() - step_start, rebuilt);
  s.last_threads = threads;
  ++steps;
  s.in_after_each = true;  // (run_while clears it if after_each throws)
  const bool go = after_each();
  s.in_after_each = false;
  if (const int m = omp_get_max_threads(); m != omp_max) omp_wanted = m;
  if (!go) {
    stopped = true;
    return false;
  }
  if (omp_wanted != 0) return false;
  if (s.need_build || s.tuner.choose(max_threads) != threads) return false;
  step_start = steady_seconds();
  return true;
}

int System::Impl::prepare_steps() {
  flush_denormals();
  if (!(dt > 0.0)) throw std::logic_error("time step not set");
  const int max_threads = engine_threads();
  if (need_build) {  // forces at the initial state; histories do not advance
    build();
    history_dt = 0.0;
    pass(PassMode::Evaluate, max_threads);
  }
  history_dt = dt;
  return max_threads;
}

void System::step() {
  auto& s = *impl_;
  check_not_in_after_each(s, "step()");
  const int max_threads = s.prepare_steps();
  // One parallel region: first kick, drift, rebuild if needed, forces, second kick. The
  // thread count may be below the allowed maximum when that is measured faster (results
  // are bitwise the same for every count; threads.hpp).
  const int threads = s.tuner.choose(max_threads);
  const double t0 = steady_seconds();
  const bool rebuilt = s.pass(PassMode::Step, threads);
  s.tuner.record(threads, steady_seconds() - t0, rebuilt);
  s.last_threads = threads;
}

long long System::run_while(const std::function<bool()>& after_each) {
  auto& s = *impl_;
  check_not_in_after_each(s, "run_while()");
  long long steps = 0;
  for (;;) {
    const int max_threads = s.prepare_steps();
    StepLoop loop{after_each, max_threads};
    loop.omp_max = omp_get_max_threads();
    const auto keep_omp_threads = [&] {
      if (loop.omp_wanted != 0 && omp_get_max_threads() != loop.omp_wanted) omp_set_num_threads(loop.omp_wanted);
    };
    const int threads = s.tuner.choose(max_threads);
    loop.step_start = steady_seconds();
    try {
      s.pass(PassMode::Step, threads, &loop);
    } catch (...) {
      s.in_after_each = false;
      keep_omp_threads();
      throw;
    }
    keep_omp_threads();
    steps += loop.steps;
    if (loop.stopped) return steps;
  }
}

namespace {
double probe_of(const Particles& p, std::size_t i) { return p.x[i].sum() + p.v[i].sum() + p.w[i].sum(); }
}  // namespace

// After the force pass: freeze the particles that left the domain slowly, or stop the run
// on the first (lowest index) particle with a non-finite state or a fast escape.
void System::Impl::finish_particles(std::size_t first_bad, int leaving) {
  auto& s = *this;
  Particles& p = particles;
  const std::size_t N = p.size();
  const bool freeze = s.guards.freeze_escaped;
  if (leaving > 0 && first_bad == std::numeric_limits<std::size_t>::max()) {
    // Serial and in index order: deterministic whatever the thread count.
    for (std::size_t i = 0; i < N; ++i) {
      if (s.frozen[i] || s.domain.inside(p.x[i])) continue;
      s.frozen[i] = 1;
      s.escaped.push_back(std::uint32_t(i));
      p.v[i].setZero();
      p.w[i].setZero();
      p.f[i].setZero();
      p.t[i].setZero();
      p.inv_m[i] = 0.0;
      p.inv_I[i] = 0.0;
    }
  }
  if (first_bad != std::numeric_limits<std::size_t>::max()) {
    const std::size_t i = first_bad;
    std::ostringstream os;
    os << "step " << s.step_count << ": particle " << i;
    if (!std::isfinite(p.x[i].sum())) os << " position is not finite";
    else if (!std::isfinite(p.v[i].sum())) os << " velocity is not finite";
    else if (!std::isfinite(p.w[i].sum())) os << " angular velocity is not finite";
    else {
      os << " left the domain at (" << p.x[i].transpose() << ") at speed " << p.v[i].norm() << " m/s";
      os << (freeze ? " (faster than the escape limit: a numerical blow-up)" : " (ejected, or a numerical blow-up)");
    }
    if (!std::isfinite(probe_of(p, i))) os << " (numerical blow-up: time step too large for the contact stiffness?)";
    throw NumericalError(os.str());
  }
}

void System::evaluate() {
  auto& s = *impl_;
  check_not_in_after_each(s, "evaluate()");
  if (s.need_build) s.build();
  s.history_dt = s.dt;
  s.pass(PassMode::Evaluate, engine_threads());
}

void System::run(long long steps) {
  if (steps <= 0) return;
  long long k = 0;
  run_while([&] { return ++k < steps; });
}

const Particles& System::particles() const { return impl_->particles; }

namespace {
void check_settable(const System::Impl& s, std::size_t i) {
  if (i >= s.particles.size()) throw std::out_of_range("no particle " + std::to_string(i));
  if (s.frozen[i]) throw std::logic_error("particle " + std::to_string(i) + " is frozen (escaped the domain)");
}
}  // namespace

void System::set_position(std::size_t i, const Vec3& x) {
  impl_->drift_bound_valid = false;  // (Impl::drift_bound_d2)
  auto& s = *impl_;
  check_settable(s, i);
  s.particles.x[i] = x;
  if (!s.need_build && (x - s.x_at_build[i]).squaredNorm() > s.rebuild_d2()) s.need_build = true;
}
void System::set_velocity(std::size_t i, const Vec3& v) {
  impl_->drift_bound_valid = false;  // (Impl::drift_bound_d2)
  check_settable(*impl_, i);
  impl_->particles.v[i] = v;
}
void System::set_angular_velocity(std::size_t i, const Vec3& w) {
  check_settable(*impl_, i);
  impl_->particles.w[i] = w;
}
const Domain& System::domain() const { return impl_->domain; }
const Physics& System::physics() const { return impl_->physics; }
const Material& System::material() const { return impl_->material; }
void System::set_material(const Material& m) {
  impl_->drift_bound_valid = false;  // (Impl::drift_bound_d2)
  impl_->material = m;
  impl_->model = ContactModel(m);
  impl_->pair_constants();  // bridge damping depends on the material
}
Guards& System::guards() { return impl_->guards; }
void System::set_thread_policy(const ThreadPolicy& policy) { impl_->tuner.adaptive = policy.adaptive; }
int System::threads_last_step() const { return impl_->last_threads; }

void System::set_box(const Vec3& lo, const Vec3& hi) {
  auto& s = *impl_;
  const Vec3 L0 = s.domain.lengths(), L1 = hi - lo;
  // With a strain rate set, the build positions follow the map and the rebuild check adds
  // the strain separately (rebuild_d2). Without, set_box users (packing) keep the plain
  // displacement test, conservative under strain, and their results bit for bit.
  const bool mapped_build = s.strain_rate != Vec3::Zero() && s.x_at_build.size() == s.particles.size();
  // The drift bound (Impl::drift_bound_d2): mapped with the build positions, each drift's
  // component k scales by f_k, so the bound by the largest stretch squared (compression
  // leaves it); otherwise the positions move against the build's: dropped.
  if (!mapped_build) s.drift_bound_valid = false;
  for (int k = 0; k < 3; ++k) {
    if (!s.domain.periodic[k]) continue;
    const double f = L1[k] / L0[k];
    if (mapped_build && f > 1.0) s.drift_bound_d2 *= f * f;
    for (auto& x : s.particles.x) x[k] = lo[k] + (x[k] - s.domain.lo[k]) * f;
    if (mapped_build) {
      for (auto& x : s.x_at_build) x[k] = lo[k] + (x[k] - s.domain.lo[k]) * f;
      s.scale_since_build[k] *= f;
    }
  }
  for (int k = 0; k < 3; ++k) {
    s.domain.lo[k] = lo[k];
    s.domain.hi[k] = hi[k];
  }
}

void System::set_strain_rate(const Vec3& rate) {
  impl_->drift_bound_valid = false;  // (Impl::drift_bound_d2)
  auto& s = *impl_;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(rate[k])) throw std::invalid_argument("strain rate must be finite");
    if (rate[k] != 0.0 && !s.domain.periodic[k])
      throw std::invalid_argument("strain rate on a non-periodic axis " + std::to_string(k));
  }
  s.strain_rate = rate;
}
const Vec3& System::strain_rate() const { return impl_->strain_rate; }

// A pair left out of the list at the build was farther than r_i + r_j + skin apart. Since
// then the cell map has scaled its separation by at least a = min(1, stretch per axis) and
// each particle has moved by at most m relative to the map, so it is still apart while
// a (2 r_max + skin) - 2 m > 2 r_max, i.e. m < (skin - (1 - a)(2 r_max + skin)) / 2. Without
// strain (a = 1) that is the usual half skin, bit for bit.
double System::Impl::rebuild_d2() const {
  double a = 1.0;
  for (int k = 0; k < 3; ++k)
    if (domain.periodic[k]) a = std::min(a, scale_since_build[k]);
  if (a == 1.0) return 0.25 * skin * skin;
  const double margin = skin - (1.0 - a) * (2.0 * r_max_at_build + skin);
  return margin > 0.0 ? 0.25 * margin * margin : -1.0;  // -1: rebuild at the next step
}

long long System::step_count() const { return impl_->step_count; }
double System::time() const { return impl_->time; }
std::size_t System::pair_count() const { return impl_->pairs.size(); }
long long System::rebuild_count() const { return impl_->rebuilds; }
double System::max_overlap_ratio() const { return impl_->max_overlap; }
const std::vector<std::uint32_t>& System::escaped() const { return impl_->escaped; }
const std::vector<BreakEvent>& System::break_log() const { return impl_->breaks; }

std::vector<int> System::coordination() const {
  const auto& s = *impl_;
  std::vector<int> z(s.particles.size(), 0);
  for (std::size_t k = 0; k < s.pairs.size(); ++k)
    if (s.pairs.touching[k]) { ++z[s.pairs.i[k]]; ++z[s.pairs.j[k]]; }
  return z;
}

std::vector<PairView> System::interacting_pairs() const {
  const auto& s = *impl_;
  std::vector<PairView> out;
  for (std::size_t k = 0; k < s.pairs.size(); ++k) {
    const BridgeState st = s.physics.bonds ? s.history.bridge[k] : BridgeState::None;
    if (s.pairs.touching[k] || st != BridgeState::None) out.push_back({s.pairs.i[k], s.pairs.j[k], st, bool(s.pairs.touching[k])});
  }
  return out;
}

const char* pass_phase_name(PassPhase phase) {
  static constexpr const char* names[kPassPhases] = {"fork", "kick", "barrier", "rebuild", "walk",
                                                     "particles", "wait_walks", "receivers", "join"};
  return names[int(phase)];
}

void System::set_phase_timing(bool on) {
  impl_->time_phases = on;
  if (on) impl_->phase_sums = {};
}

PhaseTimes System::phase_times() const { return impl_->phase_sums; }

void System::set_record_pair_forces(bool on) {
  impl_->record_pair_forces = on;
  if (!on) impl_->pair_forces_current = false;
}

Eigen::Matrix3d System::virial_stress(double volume) const {
  const auto& s = *impl_;
  if (!s.pair_forces_current)
    throw std::logic_error("virial_stress: the pair forces of the last step were not recorded "
                           "(set_record_pair_forces(false), or no force pass since it was turned on)");
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < s.pairs.size(); ++k) {
    if (!s.pairs.touching[k]) continue;
    const Vec3 r = s.domain.separation(s.particles.x[s.pairs.i[k]], s.particles.x[s.pairs.j[k]]);
    sum -= r * s.pairs.force_on_i[k].transpose();
  }
  return sum / volume;
}

Energies System::energies() const {
  const auto& s = *impl_;
  Energies e;
  const auto& p = s.particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    e.kinetic += 0.5 * p.m[i] * p.v[i].squaredNorm();
    if (s.physics.rotation && p.inv_I[i] > 0.0) e.kinetic += 0.5 / p.inv_I[i] * p.w[i].squaredNorm();
  }
  const HertzDMT& hz = s.model.pair_normal;
  const Mindlin& mind = s.model.pair_tangential;
  const SolidBridge& b = s.model.bridge;
  for (std::size_t k = 0; k < s.pairs.size(); ++k) {
    if (!s.pairs.touching[k]) continue;
    const auto i = s.pairs.i[k], j = s.pairs.j[k];
    const double d = std::sqrt(s.domain.separation(p.x[i], p.x[j]).squaredNorm());
    const double R = p.r[i] * p.r[j] / (p.r[i] + p.r[j]);
    const BridgeState st = s.physics.bonds ? s.history.bridge[k] : BridgeState::None;
    if (st == BridgeState::None) {
      const double h = p.r[i] + p.r[j] - d;
      if (h <= 0.0) continue;
      e.elastic += hz.energy(h, R);
      const double kt = mind.stiffness(std::sqrt(R * h));
      if (s.physics.friction && kt > 0.0) e.elastic += 0.5 * s.history.tangential[k].squaredNorm() / kt;
    } else if (st == BridgeState::Intact) {
      const double uN = s.history.ref_distance[k] - d;
      e.elastic += 0.5 * b.k_N(R) * uN * uN + 0.5 * b.k_T(R) * s.history.tangential[k].squaredNorm() +
                   0.5 * b.k_twist(R) * s.history.twisting[k] * s.history.twisting[k] + 0.5 * b.k_bend(R) * s.history.bending[k].squaredNorm();
    } else if (st == BridgeState::Resumed) {
      const double uN = s.history.ref_distance[k] - d;
      e.elastic += 0.5 * b.k_N(R) * uN * uN + 0.5 * b.k_bend(R) * s.history.bending[k].squaredNorm();
      const double kt = mind.stiffness(b.radius(R));
      if (s.physics.friction) e.elastic += 0.5 * s.history.tangential[k].squaredNorm() / kt;
    }
  }
  const HertzDMT& hp = s.model.platen_normal;
  for (std::size_t q = 0; q < s.platens.size(); ++q) {
    const auto& pl = s.platens[q];
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double h = p.r[i] - (p.x[i] - pl.point).dot(pl.normal);
      if (h > 0.0) e.elastic += hp.energy(h, p.r[i]);
    }
  }
  return e;
}

}  // namespace powdem::dem

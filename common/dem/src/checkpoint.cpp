// System::save_state / restore_state: the engine's checkpoint, a versioned binary image of
// everything step() reads that is not rebuilt from the set-up (docs/FORMATS.md,
// "Checkpoints"). Layout, in order (ByteWriter, host byte order):
//   header   "PDMSYS01", format version, byte-order mark
//   identity particle count, physics bits, periodic bits, skin, platen count, and FNV-1a
//            hashes of the radii and of the masses: what must match the System restored into
//   scalars  dt, history_dt, step count, time, rebuild count, max overlap, need_build,
//            r_max_at_build, scale_since_build, strain rate, domain lo/hi, material, guards
//   particles x, v, w, f, t (the forces of the last step feed the first kick of the next)
//   frozen   the escaped particles in order (their inverse masses are zero)
//   build    positions at the last neighbour build
//   pairs    i, j (the list order is the summation order), touching flags, force on i of the
//            touching pairs (virial_stress between steps), the history fields
//   platens  point, normal, velocity, force, contacts; per platen the touching particles
//            with their tangential spring, force and torque (zero for the others)
//   breaks   the break log
//   checksum FNV-1a of all the above
// Not stored, because they are rebuilt and do not change results: the per-pair constants
// (R*, m*, bridge damping: pair_constants() recomputes them bit for bit), the thread
// partition and the thread tuner (results are identical for every thread count), the
// neighbour scratch.
#include <algorithm>
#include "impl.hpp"
#include "powdem/dem/bytes.hpp"

namespace powdem::dem {

namespace {

constexpr char kMagic[9] = "PDMSYS01";
constexpr std::uint32_t kVersion = 1;

std::uint8_t physics_bits(const Physics& p) {
  return std::uint8_t(int(p.adhesion) | int(p.friction) << 1 | int(p.bonds) << 2 | int(p.rotation) << 3);
}
std::uint8_t periodic_bits(const Domain& d) {
  return std::uint8_t(int(d.periodic[0]) | int(d.periodic[1]) << 1 | int(d.periodic[2]) << 2);
}
template <class T>
std::uint64_t hash_of(const std::vector<T>& v) {
  return fnv1a({reinterpret_cast<const std::uint8_t*>(v.data()), v.size() * sizeof(T)});
}
std::string bits_text(std::uint8_t b, const char* const names[], int n) {
  std::string s;
  for (int k = 0; k < n; ++k)
    if (b & (1 << k)) {
      if (!s.empty()) s += '+';
      s += names[k];
    }
  return s.empty() ? "none" : s;
}

// Field by field (no struct padding in the bytes: equal states give equal bytes).
void put_material(ByteWriter& w, const Material& m) {
  for (double v : {m.E, m.nu, m.w, m.mu, m.sigma_b, m.a_star, m.f_N, m.f_T, m.damping}) w.put(v);
  w.put<std::uint8_t>(m.platen_adhesion);
  w.put<std::uint8_t>(m.platen_friction);
}
void get_material(ByteReader& r, Material& m) {
  for (double* v : {&m.E, &m.nu, &m.w, &m.mu, &m.sigma_b, &m.a_star, &m.f_N, &m.f_T, &m.damping}) r.get(*v);
  m.platen_adhesion = r.get<std::uint8_t>() != 0;
  m.platen_friction = r.get<std::uint8_t>() != 0;
}
void put_guards(ByteWriter& w, const Guards& g) {
  w.put(g.max_overlap);
  w.put<std::uint8_t>(g.check_domain);
  w.put<std::uint8_t>(g.freeze_escaped);
  w.put(g.escape_speed_limit);
}
void get_guards(ByteReader& r, Guards& g) {
  r.get(g.max_overlap);
  g.check_domain = r.get<std::uint8_t>() != 0;
  g.freeze_escaped = r.get<std::uint8_t>() != 0;
  r.get(g.escape_speed_limit);
}

}  // namespace

std::vector<std::uint8_t> System::save_state() const {
  const Impl& s = *impl_;
  const Particles& p = s.particles;
  ByteWriter w;
  w.header(kMagic, kVersion);
  w.put<std::uint64_t>(p.size());
  w.put(physics_bits(s.physics));
  w.put(periodic_bits(s.domain));
  w.put(s.skin);
  w.put<std::uint64_t>(s.platens.size());
  w.put(hash_of(p.r));
  w.put(hash_of(p.m));

  w.put(s.dt);
  w.put(s.history_dt);
  w.put(s.step_count);
  w.put(s.time);
  w.put(s.rebuilds);
  w.put(s.max_overlap);
  w.put<std::uint8_t>(s.need_build);
  w.put(s.r_max_at_build);
  w.put(s.scale_since_build);
  w.put(s.strain_rate);
  w.put(s.domain.lo);
  w.put(s.domain.hi);
  put_material(w, s.material);
  put_guards(w, s.guards);

  w.put_vector(p.x);
  w.put_vector(p.v);
  w.put_vector(p.w);
  w.put_vector(p.f);
  w.put_vector(p.t);
  w.put_vector(s.escaped);
  w.put_vector(s.x_at_build);

  w.put_vector(s.pairs.i);
  w.put_vector(s.pairs.j);
  w.put_vector(s.pairs.touching);
  std::vector<Vec3> touching_force;
  for (std::size_t k = 0; k < s.pairs.size(); ++k)
    if (s.pairs.touching[k]) touching_force.push_back(s.pairs.force_on_i[k]);
  w.put_vector(touching_force);
  w.put<std::uint8_t>(s.history.bonds);
  s.history.for_each_field([&](auto field) { w.put_vector(s.history.*field); });

  for (std::size_t q = 0; q < s.platens.size(); ++q) {
    const Platen& pl = s.platens[q];
    w.put(pl.point);
    w.put(pl.normal);
    w.put(pl.velocity);
    w.put(pl.force);
    w.put(pl.contacts);
    const PlatenContacts& c = s.platen_contacts[q];
    std::vector<std::uint32_t> idx;
    std::vector<Vec3> tang, force, torque;
    for (std::size_t i = 0; i < c.touching.size(); ++i) {
      if (!c.touching[i]) continue;
      idx.push_back(std::uint32_t(i));
      tang.push_back(c.tangential[i]);
      force.push_back(c.force[i]);
      torque.push_back(c.torque[i]);
    }
    w.put_vector(idx);
    w.put_vector(tang);
    w.put_vector(force);
    w.put_vector(torque);
  }

  w.put<std::uint64_t>(s.breaks.size());
  for (const BreakEvent& b : s.breaks) {
    w.put(b.a);
    w.put(b.b);
    w.put(b.step);
    w.put(b.mode);
    w.put(b.position);
  }
  return w.finish();
}

void System::restore_state(std::span<const std::uint8_t> bytes) {
  impl_->drift_bound_valid = false;  // (Impl::drift_bound_d2)
  ByteReader r(bytes, "engine state");
  r.header(kMagic, kVersion);
  Impl s = *impl_;  // decoded into a copy: on any error the System stays as it was
  Particles& p = s.particles;
  const std::size_t N = p.size();

  // Identity: the System must have been built as the saved one.
  const auto n = r.get<std::uint64_t>();
  if (n != N) r.fail("saved with " + std::to_string(n) + " particles, restored into " + std::to_string(N));
  static const char* const phys_names[] = {"adhesion", "friction", "bonds", "rotation"};
  static const char* const axis_names[] = {"x", "y", "z"};
  const auto ph = r.get<std::uint8_t>();
  if (ph != physics_bits(s.physics))
    r.fail("saved with physics " + bits_text(ph, phys_names, 4) + ", restored into a System with " +
           bits_text(physics_bits(s.physics), phys_names, 4));
  const auto per = r.get<std::uint8_t>();
  if (per != periodic_bits(s.domain))
    r.fail("saved with periodic axes " + bits_text(per, axis_names, 3) + ", restored into " +
           bits_text(periodic_bits(s.domain), axis_names, 3));
  if (r.get<double>() != s.skin) r.fail("saved with another neighbour skin");
  const auto np = r.get<std::uint64_t>();
  if (np != s.platens.size())
    r.fail("saved with " + std::to_string(np) + " platens, restored into " + std::to_string(s.platens.size()));
  if (r.get<std::uint64_t>() != hash_of(p.r)) r.fail("saved with other particle radii (another sample?)");
  if (r.get<std::uint64_t>() != hash_of(p.m)) r.fail("saved with other particle masses (another material or mass scaling?)");

  r.get(s.dt);
  r.get(s.history_dt);
  r.get(s.step_count);
  r.get(s.time);
  r.get(s.rebuilds);
  r.get(s.max_overlap);
  s.need_build = r.get<std::uint8_t>() != 0;
  r.get(s.r_max_at_build);
  r.get(s.scale_since_build);
  r.get(s.strain_rate);
  r.get(s.domain.lo);
  r.get(s.domain.hi);
  get_material(r, s.material);
  get_guards(r, s.guards);
  s.model = ContactModel(s.material);

  auto sized = [&](auto& v, std::size_t size, const char* name) {
    r.get_vector(v);
    if (v.size() != size) r.fail(std::string(name) + ": " + std::to_string(v.size()) + " entries, expected " + std::to_string(size));
  };
  sized(p.x, N, "positions");
  sized(p.v, N, "velocities");
  sized(p.w, N, "angular velocities");
  sized(p.f, N, "forces");
  sized(p.t, N, "torques");
  r.get_vector(s.escaped);
  for (std::size_t i = 0; i < N; ++i) {  // the constructor's values, then the frozen ones
    p.inv_m[i] = 1.0 / p.m[i];
    p.inv_I[i] = 1.0 / (0.4 * p.m[i] * p.r[i] * p.r[i]);
  }
  s.frozen.assign(N, 0);
  for (std::uint32_t i : s.escaped) {
    if (i >= N) r.fail("escaped particle " + std::to_string(i) + " out of range");
    s.frozen[i] = 1;
    p.inv_m[i] = 0.0;
    p.inv_I[i] = 0.0;
  }
  r.get_vector(s.x_at_build);
  if (!s.x_at_build.empty() && s.x_at_build.size() != N) r.fail("build positions of another particle count");

  r.get_vector(s.pairs.i);
  const std::size_t npairs = s.pairs.i.size();
  sized(s.pairs.j, npairs, "pair list j");
  sized(s.pairs.touching, npairs, "touching flags");
  for (std::size_t k = 0; k < npairs; ++k)
    if (s.pairs.i[k] >= s.pairs.j[k] || s.pairs.j[k] >= N || (k > 0 && s.pairs.key(k - 1) >= s.pairs.key(k)))
      r.fail("pair list not sorted or out of range at entry " + std::to_string(k));
  std::vector<Vec3> touching_force;
  r.get_vector(touching_force);
  s.pairs.force_on_i.assign(npairs, Vec3::Zero());
  {
    std::size_t t = 0;
    for (std::size_t k = 0; k < npairs; ++k)
      if (s.pairs.touching[k]) {
        if (t >= touching_force.size()) r.fail("fewer pair forces than touching pairs");
        s.pairs.force_on_i[k] = touching_force[t++];
      }
    if (t != touching_force.size()) r.fail("more pair forces than touching pairs");
  }
  // (the saved forces are the saving System's: current if it recorded them, as a System
  // built the same way does)
  s.pair_forces_current = s.record_pair_forces;
  if ((r.get<std::uint8_t>() != 0) != s.history.bonds) r.fail("pair history saved with another bond setting");
  s.history.for_each_field([&](auto field) { sized(s.history.*field, npairs, "pair history"); });

  for (std::size_t q = 0; q < np; ++q) {
    Platen& pl = s.platens[q];
    r.get(pl.point);
    r.get(pl.normal);
    r.get(pl.velocity);
    r.get(pl.force);
    r.get(pl.contacts);
    PlatenContacts& c = s.platen_contacts[q];
    std::vector<std::uint32_t> idx;
    std::vector<Vec3> tang, force, torque;
    r.get_vector(idx);
    sized(tang, idx.size(), "platen springs");
    sized(force, idx.size(), "platen forces");
    sized(torque, idx.size(), "platen torques");
    c.tangential.assign(N, Vec3::Zero());
    c.force.assign(N, Vec3::Zero());
    c.torque.assign(N, Vec3::Zero());
    c.touching.assign(N, 0);
    for (std::size_t e = 0; e < idx.size(); ++e) {
      if (idx[e] >= N) r.fail("platen contact of particle " + std::to_string(idx[e]) + " out of range");
      c.touching[idx[e]] = 1;
      c.tangential[idx[e]] = tang[e];
      c.force[idx[e]] = force[e];
      c.torque[idx[e]] = torque[e];
    }
  }

  const auto nb = r.get<std::uint64_t>();
  s.breaks.clear();
  for (std::uint64_t k = 0; k < nb; ++k) {
    BreakEvent b{};
    r.get(b.a);
    r.get(b.b);
    r.get(b.step);
    r.get(b.mode);
    r.get(b.position);
    s.breaks.push_back(b);
  }
  r.expect_end();

  s.pair_constants();          // R*, 1/R*, m*, bridge damping: functions of the particles and the model
  s.partition.valid = false;   // re-partitioned at the next pass (any thread count)
  *impl_ = std::move(s);
}

}  // namespace powdem::dem
